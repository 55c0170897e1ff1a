add_library(raillomer_test_main OBJECT support/test_main.cc)
target_link_libraries(raillomer_test_main PUBLIC Catch2::Catch2)
target_include_directories(raillomer_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)

add_library(raillomer_data_test_main OBJECT support/data_test_main.cc)
target_link_libraries(raillomer_data_test_main PUBLIC Catch2::Catch2)
target_include_directories(raillomer_data_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)

# Each module's tests: tests/<module>/CMakeLists.txt, added when it exists.
foreach(module graph factors io sim frontends pipeline install cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

# Test sources include raillomer_catch.h, never Catch itself (support/check_catch_includes.cmake).
add_test(NAME test_sources_include_raillomer_catch
         COMMAND ${CMAKE_COMMAND} -DTESTS_DIR=${CMAKE_CURRENT_SOURCE_DIR} -P
                 ${CMAKE_CURRENT_SOURCE_DIR}/support/check_catch_includes.cmake)
