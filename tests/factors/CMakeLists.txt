# factor tests: one Catch2 executable per tests/factors/test_*.cc (found by glob, so new factor
# tests are picked up without editing this list). benchmarks/ is on the include path so that a
# test can include the AutoDiff reference functors (autodiff_references.h) that the benchmarks
# time, and prove both sides compute the same thing.
file(GLOB RAILLOMER_FACTORS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cc)
foreach(src ${RAILLOMER_FACTORS_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  raillomer_add_test(factors_${name} SOURCES ${src} DEPS raillomer::graph raillomer::factors LABELS factors)
  # factors/src too: the internal headers shared by several factors (anchored_point.h) are tested
  # on their own.
  target_include_directories(factors_${name} PRIVATE ${PROJECT_SOURCE_DIR}/benchmarks ${PROJECT_SOURCE_DIR}/factors/src)
endforeach()
