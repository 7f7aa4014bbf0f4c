# Python tests of the tools that read rgbdvo's LCM output (tools/lcm2mcap.py, tools/mcap_listen.py,
# tools/live_view.py, tools/foxglove_bridge.py). They run in the build's venv (build/pyenv, made by
# `bash tools/dev.sh test` with PyPI's lcm, mcap, mcap-ros2-support, matplotlib, foxglove-sdk,
# websockets and protobuf). Without the venv or one of its modules
# they skip (exit 77), except under CI (the CI environment variable set), where they fail.
if(NOT TARGET rgbdvo_lcm)
  return()
endif()
# Test names with spaces (policy NEW; under OLD "python: x.py" splits into a name and a command).
if(POLICY CMP0110)
  cmake_policy(SET CMP0110 NEW)
endif()
set(RGBDVO_PYENV_PYTHON ${PROJECT_BINARY_DIR}/pyenv/bin/python)
set(run_py ${CMAKE_CURRENT_SOURCE_DIR}/run_in_venv.sh)
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(t ${tests})
  get_filename_component(name ${t} NAME)
  add_test(NAME "python: ${name}"
    COMMAND bash ${run_py} ${RGBDVO_PYENV_PYTHON} ${t} --rgbdvo $<TARGET_FILE:rgbdvo> --types ${RGBDVO_LCM_GEN_DIR}/python
            --data ${RGBDVO_DEFAULT_DATA})
  # MPLBACKEND: no display in ctest; RGBDVO_DATA passes through (tests on the shared TUM subsets).
  set_tests_properties("python: ${name}" PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "MPLBACKEND=Agg")
endforeach()
