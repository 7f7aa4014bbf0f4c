# `import rgbdvo`: pybind11 bindings over rgbdvo_core, rgbdvo_config and rgbdvo_drivers.
#   build/python/rgbdvo/  the importable package in the build tree (PYTHONPATH=build/python):
#                         _rgbdvo*.so plus __init__.py and __init__.pyi linked from python/rgbdvo/
#   install               <libdir>/python3/dist-packages/rgbdvo (component python), or the wheel's
#                         root under scikit-build-core (`pip install .`, pyproject.toml)
#   tests                 python/tests/*.py through pytest, by the interpreter the module was built for
#
# The interpreter: -DPython_EXECUTABLE=..., else python3 on PATH when it imports numpy, else
# /usr/bin/python3 when that does (a pyenv or conda python3 ahead of Debian's on PATH often has
# no numpy, and Debian's pybind11 is built against Debian's python3).
if(NOT Python_EXECUTABLE AND NOT SKBUILD)
  find_program(RGBDVO_PATH_PYTHON3 python3)
  foreach(cand ${RGBDVO_PATH_PYTHON3} /usr/bin/python3)
    if(EXISTS "${cand}")
      execute_process(COMMAND "${cand}" -c "import numpy" RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
      if(rc EQUAL 0)
        set(Python_EXECUTABLE "${cand}" CACHE FILEPATH "Python interpreter of the rgbdvo bindings")
        break()
      endif()
    endif()
  endforeach()
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module QUIET)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "rgbdvo Python bindings: off (need python3-dev and pybind11-dev: apt-get install pybind11-dev python3-pybind11)")
  return()
endif()
message(STATUS "rgbdvo Python bindings: pybind11 ${pybind11_VERSION}, ${Python_EXECUTABLE} (${Python_VERSION})")

pybind11_add_module(rgbdvo_python MODULE rgbdvo_py.cpp)
set_target_properties(rgbdvo_python PROPERTIES OUTPUT_NAME _rgbdvo
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/rgbdvo)
target_link_libraries(rgbdvo_python PRIVATE rgbdvo_drivers rgbdvo_config rgbdvo_core opencv_imgproc)
foreach(f __init__.py __init__.pyi py.typed)
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/rgbdvo/${f} ${PROJECT_BINARY_DIR}/python/rgbdvo/${f} COPY_ON_ERROR SYMBOLIC)
endforeach()

if(SKBUILD)
  # The wheel: the package at its root; the libraries are static (BUILD_SHARED_LIBS off), so the
  # module carries them.
  set(RGBDVO_PYTHON_DIR .)
else()
  # Debian's python3 path: lib/python3/dist-packages, not the multiarch library folder.
  set(RGBDVO_PYTHON_DIR lib/python3/dist-packages)
endif()
if(RGBDVO_INSTALL OR SKBUILD)
  install(TARGETS rgbdvo_python LIBRARY DESTINATION ${RGBDVO_PYTHON_DIR}/rgbdvo COMPONENT python)
  install(FILES rgbdvo/__init__.py rgbdvo/__init__.pyi rgbdvo/py.typed DESTINATION ${RGBDVO_PYTHON_DIR}/rgbdvo COMPONENT python)
endif()

if(RGBDVO_BUILD_TESTS)
  if(POLICY CMP0110)
    cmake_policy(SET CMP0110 NEW)
  endif()
  execute_process(COMMAND "${Python_EXECUTABLE}" -c "import pytest, numpy" RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
  if(rc EQUAL 0)
    add_test(NAME "python: import rgbdvo gives rgbdvo run's trajectory bit for bit, numpy in and out, metrics"
      COMMAND "${Python_EXECUTABLE}" -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
    set_tests_properties("python: import rgbdvo gives rgbdvo run's trajectory bit for bit, numpy in and out, metrics" PROPERTIES
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;RGBDVO_BIN=${PROJECT_BINARY_DIR}/bin/rgbdvo"
      TIMEOUT 900)
  else()
    message(STATUS "rgbdvo Python tests: off (${Python_EXECUTABLE} lacks pytest or numpy: apt-get install python3-pytest python3-numpy)")
  endif()
endif()
