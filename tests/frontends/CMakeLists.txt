# Tests of the front ends, one folder per front end (tests/frontends/<name>/CMakeLists.txt).
foreach(frontend lidar rail vision gnss)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${frontend}/CMakeLists.txt)
    add_subdirectory(${frontend})
  endif()
endforeach()
