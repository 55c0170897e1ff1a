# graph core tests: one Catch2 executable per tests/graph/test_*.cc (found by glob, so new test
# files from other helpers are picked up without editing this list).
file(GLOB RAILLOMER_GRAPH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cc)
foreach(src ${RAILLOMER_GRAPH_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  raillomer_add_test(graph_${name} SOURCES ${src} DEPS raillomer::graph raillomer::factors LABELS graph)
endforeach()
