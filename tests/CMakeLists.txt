# One Catch2 executable per test_*.cpp; every TEST_CASE becomes a ctest test.
# Real data: RGBDVO_DATA (env, at test time) or ../shared/data beside the source tree; tests that
# need it skip (with a message) when it is absent.
include(Catch)
add_library(rgbdvo_test_main STATIC test_main.cpp)
target_link_libraries(rgbdvo_test_main PUBLIC Catch2::Catch2)
get_filename_component(RGBDVO_DEFAULT_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
target_compile_definitions(rgbdvo_test_main PUBLIC
  RGBDVO_DEFAULT_DATA="${RGBDVO_DEFAULT_DATA}"
  RGBDVO_BIN_DIR="${PROJECT_BINARY_DIR}/bin"
  RGBDVO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The MPI tests of `rgbdvo tune` run only when it was built with MPI.
if(RGBDVO_WITH_MPI AND MPIEXEC_EXECUTABLE)
  target_compile_definitions(rgbdvo_test_main PUBLIC RGBDVO_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()

file(GLOB RGBDVO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(REMOVE_ITEM RGBDVO_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_main.cpp)
# --warn NoTests: a test whose name reached Catch mangled (it matches nothing) fails instead of
# passing with nothing run; test_names_unsplit refuses the ';' that would mangle it.
# Per-test timeout: a guard against hangs. The ASan build (tools/sanitize.sh) raises it: there
# `rgbdvo tune` in test_tuner_cli took 403 s alone and over 600 s beside the other long tests.
set(RGBDVO_TEST_TIMEOUT 600 CACHE STRING "ctest timeout of each Catch2 test case, seconds")
# COST: ctest -j starts the tests of these executables first (the longest cases, above all under
# ASan, where `rgbdvo tune` in test_tuner_cli takes ~400 s: started last, it ran alone while the
# other job slot stood idle). Once ctest has timed a run, its own measurements take over.
set(RGBDVO_LONG_TESTS test_tuner_cli test_tuner_cache test_tuner_mpi test_keyframe test_synth)
set(RGBDVO_TEST_EXES "")
foreach(src ${RGBDVO_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE rgbdvo_test_main rgbdvo_app)
  add_dependencies(${name} rgbdvo)
  set(cost 1)
  if(name IN_LIST RGBDVO_LONG_TESTS)
    set(cost 100)
  endif()
  catch_discover_tests(${name} TEST_PREFIX "${name}: " EXTRA_ARGS --warn NoTests PROPERTIES TIMEOUT ${RGBDVO_TEST_TIMEOUT} COST ${cost})
  string(APPEND RGBDVO_TEST_EXES "$<TARGET_FILE:${name}>|")
endforeach()
add_test(NAME test_names_unsplit
  COMMAND ${CMAKE_COMMAND} "-DEXES=${RGBDVO_TEST_EXES}" -P ${CMAKE_CURRENT_SOURCE_DIR}/check_test_names.cmake)
# README.md's architecture diagram must have every #include "folder/..." and target_link_libraries
# edge between the parts, and no arrow the code has dropped (tools/check_arch.py).
find_program(RGBDVO_PYTHON3 python3)
if(RGBDVO_PYTHON3)
  add_test(NAME architecture_diagram COMMAND ${RGBDVO_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/check_arch.py ${PROJECT_SOURCE_DIR})
  # The size limits of the libraries and CLIs: no function over 120 lines, at most 6 over 80, no
  # core/ file over 600 lines (tools/check_size.py; --list 80 names the long ones).
  add_test(NAME code_size_limits COMMAND ${RGBDVO_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/check_size.py ${PROJECT_SOURCE_DIR})
endif()

# Covariance consistency on a short render of the scenario the renderer's cov_scale (0.16) was
# not fitted on (docs/measurements/2026-12-20-covariance.md): bench_cov exits 1 when the mean
# NEES of the tracked frames leaves [2, 18] (expected 6).
if(TARGET bench_cov)
  add_test(NAME "bench_cov: synth:robot, 120 frames, cov_scale 0.16: mean NEES in [2, 18]"
    COMMAND bench_cov --synth robot --frames 120 --cov-scale 0.16 --band-lo 2 --band-hi 18)
  set_tests_properties("bench_cov: synth:robot, 120 frames, cov_scale 0.16: mean NEES in [2, 18]" PROPERTIES TIMEOUT 300)
endif()

# Extra test assets (e.g. the synthetic OpenNI2 driver) add themselves here; downstream/ is a
# separate project, configured by its check script.
file(GLOB RGBDVO_TEST_SUBDIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(REMOVE_ITEM RGBDVO_TEST_SUBDIRS ${CMAKE_CURRENT_SOURCE_DIR}/downstream/CMakeLists.txt)
foreach(f ${RGBDVO_TEST_SUBDIRS})
  get_filename_component(d ${f} DIRECTORY)
  add_subdirectory(${d})
endforeach()

# Consumers: an installed prefix (find_package, pkg-config, lcm-gen from the installed types),
# add_subdirectory, and the Debian packages (tests/downstream/check.sh).
if(RGBDVO_INSTALL)
  if(POLICY CMP0110)
    cmake_policy(SET CMP0110 NEW)
  endif()
  set(check ${CMAKE_CURRENT_SOURCE_DIR}/downstream/check.sh)
  add_test(NAME "downstream: cmake --install, then find_package(rgbdvo) + pkg-config builds and an lcm-gen subscriber decodes rgbdvo's log"
    COMMAND bash ${check} install ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  add_test(NAME "downstream: add_subdirectory(rgbdvo) builds and runs the odometry on two frames"
    COMMAND bash ${check} subdir ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  add_test(NAME "package: cpack -G DEB control fields, file lists, lintian, rgbdvo demo and eval --plot from a fresh root"
    COMMAND bash ${check} deb ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  add_test(NAME "downstream: the installed rgbdvo eval --plot finds its script with the source and build trees hidden"
    COMMAND bash ${check} plot ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties("downstream: the installed rgbdvo eval --plot finds its script with the source and build trees hidden"
    PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  set_tests_properties(
    "downstream: cmake --install, then find_package(rgbdvo) + pkg-config builds and an lcm-gen subscriber decodes rgbdvo's log"
    "downstream: add_subdirectory(rgbdvo) builds and runs the odometry on two frames"
    "package: cpack -G DEB control fields, file lists, lintian, rgbdvo demo and eval --plot from a fresh root"
    PROPERTIES TIMEOUT 900)
endif()
