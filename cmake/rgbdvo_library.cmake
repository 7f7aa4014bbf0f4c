# rgbdvo_library(NAME EXPORT_NAME SOURCES...): one library per folder, the same way for all:
#  - static by default, shared with -DBUILD_SHARED_LIBS=ON (VERSION/SOVERSION set either way);
#  - public headers include each other as "rgbdvo/<folder>/x.hpp", the name a consumer uses with
#    -I<prefix>/include only (headers under include/rgbdvo/<folder>/; "rgbdvo/version.hpp" and
#    the LCM types "rgbdvo/pose_t.hpp" beside them), so no generic folder name (core/, config/)
#    is on anyone's include path. While building, <build>/include_tree/rgbdvo is a link to the
#    top of the source tree (made in CMakeLists.txt), and the top itself stays on the build
#    interface so that the .cpp files' "core/x.hpp" resolve (the same files: #pragma once);
#  - an alias rgbdvo::EXPORT_NAME, the name find_package(rgbdvo) consumers see too;
#  - the folder's headers are recorded for installation (cmake/install.cmake).
#
# SOVERSION: while the major version is 0 every minor release may break the ABI, so the soname
# carries major.minor (librgbdvo_core.so.0.1).
set(RGBDVO_SOVERSION "${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}")
if(PROJECT_VERSION_MAJOR GREATER 0)
  set(RGBDVO_SOVERSION "${PROJECT_VERSION_MAJOR}")
endif()
set_property(GLOBAL PROPERTY RGBDVO_LIBRARY_TARGETS "")

function(rgbdvo_library name export_name)
  add_library(${name} ${ARGN})
  add_library(rgbdvo::${export_name} ALIAS ${name})
  set_target_properties(${name} PROPERTIES
    EXPORT_NAME ${export_name}
    VERSION ${PROJECT_VERSION}
    SOVERSION ${RGBDVO_SOVERSION})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include_tree>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${name} PUBLIC cxx_std_17)
  set_property(GLOBAL APPEND PROPERTY RGBDVO_LIBRARY_TARGETS ${name})
  # Headers of this folder (sub-folders included), relative to the top of the tree.
  file(GLOB_RECURSE headers RELATIVE ${PROJECT_SOURCE_DIR} CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.hpp)
  set_property(GLOBAL APPEND PROPERTY RGBDVO_PUBLIC_HEADERS ${headers})
endfunction()
