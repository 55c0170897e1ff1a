# The `raillomer` command line: every examples/cli/*.cc is one sub-command (plus main.cc).
file(GLOB RAILLOMER_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
add_executable(raillomer ${RAILLOMER_CLI_SOURCES})
target_link_libraries(raillomer PRIVATE raillomer_warnings)
foreach(lib graph factors io eval sim frontends pipeline)
  if(TARGET raillomer_${lib})
    target_link_libraries(raillomer PRIVATE raillomer::${lib})
  endif()
endforeach()
install(TARGETS raillomer RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Small programs that compose graphs by hand: examples/*.cc, one executable each.
file(GLOB RAILLOMER_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
foreach(src ${RAILLOMER_EXAMPLE_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE raillomer::graph raillomer::factors raillomer_warnings)
endforeach()
