# CMAKE_PROJECT_INCLUDE hook of the Makefile's build of interfaces/ (included after project()).
#
# The ROS 2 PyPI wheels export imported targets <pkg>::<pkg>__rosidl_generator_py whose
# INTERFACE_INCLUDE_DIRECTORIES are the wheel builder's Python and NumPy headers
# (/opt/python/cp311-cp311/include/python3.11, .../site-packages/numpy/_core/include). CMake
# refuses to generate with a non-existent include directory, so at the end of the top-level
# CMakeLists (after every find_package) each such directory that does not exist here is
# replaced by this machine's: the Python headers and the NumPy headers of the Python found
# by FindPython3. Directories that exist are left alone (a no-op on a regular ROS install).
include_guard(GLOBAL)
if(CMAKE_VERSION VERSION_LESS 3.21)  # DEFER (3.19), the IMPORTED_TARGETS property (3.21)
  message(FATAL_ERROR "${CMAKE_CURRENT_LIST_FILE} needs CMake >= 3.21, found ${CMAKE_VERSION}")
endif()

function(_wheel_python_includes_fix)
  get_directory_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" IMPORTED_TARGETS)
  list(FILTER _targets INCLUDE REGEX "__rosidl_generator_py$")
  if(NOT _targets)
    return()
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_fixed "")
    foreach(_dir IN LISTS _dirs)
      if(IS_DIRECTORY "${_dir}" OR _dir MATCHES "^\\$<")
        list(APPEND _fixed "${_dir}")
      elseif(_dir MATCHES "/numpy/(_core/|core/)?include$")
        list(APPEND _fixed ${Python3_NumPy_INCLUDE_DIRS})
      elseif(_dir MATCHES "/include/python3[.0-9]*$")
        list(APPEND _fixed ${Python3_INCLUDE_DIRS})
      else()
        list(APPEND _fixed "${_dir}")  # not ours to guess: CMake reports it
      endif()
    endforeach()
    list(REMOVE_DUPLICATES _fixed)
    if(NOT _fixed STREQUAL _dirs)
      message(STATUS "${_target}: include directories of the wheel builder -> ${_fixed}")
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_fixed}")
    endif()
  endforeach()
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _wheel_python_includes_fix)
