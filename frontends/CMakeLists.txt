# Front ends: each subfolder (lidar, rail, vision, gnss) is one library, added when it exists.
foreach(frontend lidar rail vision gnss)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${frontend}/CMakeLists.txt)
    add_subdirectory(${frontend})
  endif()
endforeach()
