# Included by the project of each interface package (CMAKE_PROJECT_INCLUDE).  The ROS wheels'
# exported CMake targets name the Python and numpy headers of the machine that built them
# (/opt/python/<tag>/...); once the project's directory has been read, every imported target
# names this environment's instead (MULTILEG_PYTHON_INCLUDE, MULTILEG_NUMPY_INCLUDE, set by
# `multileg interfaces build`).  Nothing is written outside the build and install trees.
function(multileg_map_wheel_include_directories)
  get_property(targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(directories ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT directories)
      continue()
    endif()
    set(mapped "")
    foreach(directory IN LISTS directories)
      if(directory MATCHES "^/opt/python/[^/]+/include/python")
        set(directory "${MULTILEG_PYTHON_INCLUDE}")
      elseif(directory MATCHES "^/opt/python/.*/numpy/_?core/include$")
        set(directory "${MULTILEG_NUMPY_INCLUDE}")
      endif()
      list(APPEND mapped "${directory}")
    endforeach()
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${mapped}")
  endforeach()
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}"
               CALL multileg_map_wheel_include_directories)
