# A project that uses rgbdvo the way a robot team would, built by tests/downstream/check.sh:
#   -DRGBDVO_SOURCE=DIR   add_subdirectory(DIR): rgbdvo built inside this project (core only)
#   otherwise             find_package(rgbdvo) from CMAKE_PREFIX_PATH (an installed prefix)
# Targets:
#   two_frames      rgbdvo::core on the first two frames of a TUM folder; prints the motion
#   lcm_subscriber  (installed rgbdvo with LCM) lcm-gen over the installed .lcm files, then
#                   decodes an LCM log of `rgbdvo run`
cmake_minimum_required(VERSION 3.16)
project(rgbdvo_downstream LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

set(RGBDVO_SOURCE "" CACHE PATH "rgbdvo source tree to add_subdirectory (empty: find_package)")
if(RGBDVO_SOURCE)
  # Only the library is needed: no tests, benchmarks, LCM, OpenNI2 or install rules.
  set(RGBDVO_BUILD_TESTS OFF)
  set(RGBDVO_BUILD_BENCH OFF)
  set(RGBDVO_WITH_LCM OFF)
  set(RGBDVO_WITH_OPENNI2 OFF)
  set(RGBDVO_INSTALL OFF)
  add_subdirectory(${RGBDVO_SOURCE} rgbdvo EXCLUDE_FROM_ALL)
else()
  find_package(rgbdvo 0.1 REQUIRED)
  message(STATUS "rgbdvo ${rgbdvo_VERSION} from ${rgbdvo_DIR}; LCM types: ${rgbdvo_LCM_TYPES}")
endif()

add_executable(two_frames two_frames.cpp)
# Only rgbdvo::core is named: it brings Eigen, OpenCV (imgcodecs too) and its include path.
target_link_libraries(two_frames PRIVATE rgbdvo::core)

if(NOT RGBDVO_SOURCE AND rgbdvo_HAVE_LCM)
  find_program(LCM_GEN lcm-gen REQUIRED)
  set(gen ${CMAKE_CURRENT_BINARY_DIR}/lcmtypes)
  add_custom_command(OUTPUT ${gen}/rgbdvo/pose_t.hpp ${gen}/rgbdvo/odometry_t.hpp ${gen}/rgbdvo/info_t.hpp
    COMMAND ${LCM_GEN} --cpp --cpp-std=c++11 --cpp-hpath ${gen} ${rgbdvo_LCM_TYPES}
    DEPENDS ${rgbdvo_LCM_TYPES} VERBATIM)
  add_executable(lcm_subscriber lcm_subscriber.cpp ${gen}/rgbdvo/pose_t.hpp ${gen}/rgbdvo/odometry_t.hpp ${gen}/rgbdvo/info_t.hpp)
  # Its own generated headers first (not the installed copies), and LCM itself through pkg-config.
  target_include_directories(lcm_subscriber BEFORE PRIVATE ${gen})
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(DOWNSTREAM_LCM REQUIRED IMPORTED_TARGET lcm)
  find_package(Eigen3 REQUIRED NO_MODULE)
  target_link_libraries(lcm_subscriber PRIVATE PkgConfig::DOWNSTREAM_LCM Eigen3::Eigen)
endif()
