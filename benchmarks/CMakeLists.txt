# Google Benchmark programs: every benchmarks/bench_*.cc is one executable linked against every
# RailLoMer library that exists. Run them from a Release build (see benchmarks/RESULTS.md).
file(GLOB RAILLOMER_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cc)
foreach(src ${RAILLOMER_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE benchmark::benchmark raillomer_warnings)
  foreach(lib graph factors io eval sim lidar rail vision pipeline)
    if(TARGET raillomer_${lib})
      target_link_libraries(${name} PRIVATE raillomer::${lib})
    endif()
  endforeach()
endforeach()
# Baselines from other libraries, linked only where a benchmark compares against them.
if(TARGET bench_local_map)
  target_link_libraries(bench_local_map PRIVATE raillomer::pcl)  # pcl::KdTreeFLANN baseline
endif()
