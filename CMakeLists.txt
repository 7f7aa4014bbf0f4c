cmake_minimum_required(VERSION 3.16)
project(rgbdvo VERSION 0.1.0 LANGUAGES CXX
  DESCRIPTION "RGB-D visual odometry (AKAZE + two-loop RANSAC/Kabsch) that tunes itself, publishing over LCM")

# rgbdvo: RGB-D visual odometry that tunes itself. One library per folder:
#   core/    VO + trajectory metrics (Eigen, OpenCV only; no threads, no I/O beyond metrics)
#   config/  YAML loading of camera and parameters (yaml-cpp)
#   drivers/ frame sources (TUM replay, synthetic bench, OpenNI2)
#   tuner/   off-line and on-line parameter search
#   tuner/cluster/ `rgbdvo tune` as an MPI job (optional)
#   lcm/     the .lcm types (lcm-gen at build time) and the publishing side
#   tools/   the runtime loop, CLI commands and the `rgbdvo` executable, benchmarks
#   tests/   Catch2 v2 through ctest
#
# Consumers: `cmake --install` + find_package(rgbdvo) (targets rgbdvo::core, ::config, ::drivers,
# ::tuner, ::lcm, ::app), pkg-config rgbdvo-core ... (or rgbdvo, all), or add_subdirectory(rgbdvo) (same rgbdvo:: names as
# aliases). `cpack -G DEB` packages the install tree (cmake/packaging.cmake).

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Built as the top project (not through add_subdirectory): tests and benchmarks default on.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(RGBDVO_TOP_LEVEL ON)
else()
  set(RGBDVO_TOP_LEVEL OFF)
endif()

option(BUILD_SHARED_LIBS "Build the rgbdvo libraries as shared objects (default: static)" OFF)
option(RGBDVO_NATIVE "Compile with -march=native (the binary then runs only on CPUs like this one)" OFF)
option(RGBDVO_WITH_LCM "Build LCM publishing, the runtime sinks and `rgbdvo listen`" ON)
option(RGBDVO_WITH_OPENNI2 "Build the OpenNI2 frame source" ON)
option(RGBDVO_BUILD_TESTS "Build the Catch2 test suite" ${RGBDVO_TOP_LEVEL})
option(RGBDVO_BUILD_BENCH "Build benchmarks (needs opencv contrib rgbd)" ${RGBDVO_TOP_LEVEL})
option(RGBDVO_INSTALL "Generate install rules (and the CPack package)" ${RGBDVO_TOP_LEVEL})
option(RGBDVO_PYTHON "Build the Python bindings, import rgbdvo (when pybind11-dev and python3-dev are found)" ON)
option(RGBDVO_WITH_MPI "Build `rgbdvo tune` with MPI (mpirun -n R shards the sequences; off when MPI is absent)" ON)

if(RGBDVO_NATIVE)
  add_compile_options(-march=native)
endif()
add_compile_options(-Wall -Wextra)
# GCC's -fsanitize=vptr (part of -fsanitize=undefined) miscompiles a call through a pointer to
# member function made on a member of a polymorphic object, which is how every lcm-cpp
# subscription callback reaches its handler (lcm-cpp-impl.hpp, cb_func): the check reads a wrong
# address and crashes or hands the handler a wrong `this`. Clang's is fine. A GCC sanitizer
# build keeps every other UBSan check (tests/fuzz/README.md, "LCM dispatch under sanitizers").
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND "${CMAKE_CXX_FLAGS}" MATCHES "-fsanitize=[^ ]*(undefined|vptr)"
   AND NOT "${CMAKE_CXX_FLAGS}" MATCHES "-fno-sanitize=[^ ]*vptr")
  message(STATUS "rgbdvo: GCC UBSan build: adding -fno-sanitize=vptr (its vptr check breaks lcm-cpp's callbacks)")
  add_compile_options(-fno-sanitize=vptr)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
# Position-independent even when static, so the libraries can go into a downstream shared
# library or plugin (and tests/openni2_fake's driver module).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Debian multiarch by default: libraries, CMake and pkg-config files in lib/<triplet> under any
# prefix (GNUInstallDirs picks lib/<triplet> only for the prefix /usr, so a configure with the
# default /usr/local, as the README's, packaged into /usr by cpack would use /usr/lib).
# -DCMAKE_INSTALL_LIBDIR=lib overrides.
if(NOT DEFINED CMAKE_INSTALL_LIBDIR AND CMAKE_LIBRARY_ARCHITECTURE AND EXISTS /etc/debian_version)
  set(CMAKE_INSTALL_LIBDIR "lib/${CMAKE_LIBRARY_ARCHITECTURE}" CACHE PATH "Object code libraries (lib/<multiarch triplet>)")
endif()
include(GNUInstallDirs)
# Installed executables find the installed shared libraries beside them, wherever the prefix is
# (also a .deb unpacked with dpkg -x into a scratch root).
if(NOT DEFINED CMAKE_INSTALL_RPATH)
  set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d video)
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)

if(RGBDVO_WITH_LCM)
  pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
  find_program(LCM_GEN lcm-gen REQUIRED)
endif()
if(RGBDVO_WITH_OPENNI2)
  find_path(OPENNI2_INCLUDE_DIR OpenNI.h PATH_SUFFIXES openni2)
  find_library(OPENNI2_LIBRARY OpenNI2)
  if(NOT OPENNI2_INCLUDE_DIR OR NOT OPENNI2_LIBRARY)
    message(WARNING "OpenNI2 not found: building without the openni2 source")
    set(RGBDVO_WITH_OPENNI2 OFF)
  endif()
endif()

# Public headers are included as "rgbdvo/core/x.hpp", "rgbdvo/drivers/x.hpp", ... (installed:
# <prefix>/include/rgbdvo/core/x.hpp); in the build tree include_tree/rgbdvo links to the top of
# the source tree. Each library target carries those include paths (cmake/rgbdvo_library.cmake),
# and "rgbdvo/version.hpp" (generated: RGBDVO_VERSION, from project(VERSION)).
configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/generated/rgbdvo/version.hpp @ONLY)
file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/include_tree)
file(CREATE_LINK ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/include_tree/rgbdvo SYMBOLIC)
include(cmake/rgbdvo_library.cmake)

add_subdirectory(core)
add_subdirectory(config)
add_subdirectory(drivers)
add_subdirectory(tuner)
add_subdirectory(tuner/cluster)
if(RGBDVO_WITH_LCM)
  add_subdirectory(lcm)
endif()
add_subdirectory(tools)
if(RGBDVO_INSTALL)
  include(cmake/install.cmake)
  include(cmake/packaging.cmake)
endif()
if(RGBDVO_BUILD_TESTS)
  find_package(Catch2 REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RGBDVO_PYTHON)
  add_subdirectory(python)
endif()
