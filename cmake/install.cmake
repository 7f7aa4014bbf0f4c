# Install rules, the exported CMake package and the pkg-config file.
#
#   bin/rgbdvo
#   lib/librgbdvo_{core,config,drivers,tuner,lcm,app}.a (or .so.X.Y with -DBUILD_SHARED_LIBS=ON)
#   include/rgbdvo/{core,config,drivers,tuner,lcm,tools/app}/*.hpp  (included as "core/x.hpp")
#   include/rgbdvo/version.hpp, include/rgbdvo/{pose_t,odometry_t,tuning_event_t}.hpp (lcm-gen)
#   lib/cmake/rgbdvo/rgbdvo{Config,ConfigVersion,Targets}.cmake, lib/pkgconfig/rgbdvo.pc
#   share/rgbdvo/config/*.yaml       parameter sets and the run configuration
#   share/rgbdvo/lcm/*.lcm           message types, for lcm-gen in a subscriber's project
#   share/rgbdvo/python/rgbdvo/*.py  the same types generated for Python
#   share/rgbdvo/tools/*.py          listen.py, plot_trajectory.py (rgbdvo eval --plot), plot_tuning.py,
#                                    lcm2mcap.py, mcap_listen.py, live_view.py (tools/README.md)
#   share/doc/rgbdvo/                README.md, CHANGELOG.md, LICENSE, lcm/README.md
#
# Components: `runtime` (executable, shared libraries, share/) and `dev` (headers, static
# libraries and namelinks, CMake and pkg-config files); the .deb packages are split the same way.
include(CMakePackageConfigHelpers)

set(RGBDVO_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/rgbdvo)
set(RGBDVO_DATA_DIR ${CMAKE_INSTALL_DATADIR}/rgbdvo)
get_property(rgbdvo_libs GLOBAL PROPERTY RGBDVO_LIBRARY_TARGETS)
get_property(rgbdvo_headers GLOBAL PROPERTY RGBDVO_PUBLIC_HEADERS)

install(TARGETS ${rgbdvo_libs} EXPORT rgbdvoTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT dev
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
install(TARGETS rgbdvo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# config/config.hpp includes the header-only lcm/body_frame.hpp, also in a build without LCM.
if(NOT TARGET rgbdvo_lcm)
  list(APPEND rgbdvo_headers lcm/body_frame.hpp)
endif()
foreach(h ${rgbdvo_headers})
  get_filename_component(d ${h} DIRECTORY)
  install(FILES ${PROJECT_SOURCE_DIR}/${h} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/rgbdvo/${d} COMPONENT dev)
endforeach()
install(FILES ${PROJECT_BINARY_DIR}/generated/rgbdvo/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/rgbdvo COMPONENT dev)

set(RGBDVO_PC_REQUIRES "opencv4 eigen3 yaml-cpp")
set(RGBDVO_PC_LIBS "-lrgbdvo_app")
set(RGBDVO_PC_CFLAGS "")
if(TARGET rgbdvo_lcm)
  install(FILES ${RGBDVO_LCM_GEN_CPP} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/rgbdvo COMPONENT dev)
  install(FILES ${RGBDVO_LCM_TYPES} DESTINATION ${RGBDVO_DATA_DIR}/lcm COMPONENT runtime)
  install(DIRECTORY ${RGBDVO_LCM_GEN_DIR}/python/rgbdvo DESTINATION ${RGBDVO_DATA_DIR}/python COMPONENT runtime
    FILES_MATCHING PATTERN "*.py")
  string(APPEND RGBDVO_PC_REQUIRES " lcm")
  string(APPEND RGBDVO_PC_LIBS " -lrgbdvo_lcm")
  string(APPEND RGBDVO_PC_CFLAGS " -DRGBDVO_HAVE_LCM=1")
endif()
string(APPEND RGBDVO_PC_LIBS " -lrgbdvo_tuner -lrgbdvo_drivers -lrgbdvo_config -lrgbdvo_core")
if(RGBDVO_WITH_OPENNI2)
  string(APPEND RGBDVO_PC_LIBS " ${OPENNI2_LIBRARY}")
  string(APPEND RGBDVO_PC_CFLAGS " -DRGBDVO_HAVE_OPENNI2=1")
endif()
string(APPEND RGBDVO_PC_LIBS " -pthread")

install(FILES ${PROJECT_SOURCE_DIR}/config/manual.yaml ${PROJECT_SOURCE_DIR}/config/op1.yaml
  ${PROJECT_SOURCE_DIR}/config/op2.yaml ${PROJECT_SOURCE_DIR}/config/rgbdvo.yaml
  DESTINATION ${RGBDVO_DATA_DIR}/config COMPONENT runtime)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/listen.py ${PROJECT_SOURCE_DIR}/tools/plot_trajectory.py
  ${PROJECT_SOURCE_DIR}/tools/plot_tuning.py ${PROJECT_SOURCE_DIR}/tools/lcm2mcap.py
  ${PROJECT_SOURCE_DIR}/tools/mcap_listen.py ${PROJECT_SOURCE_DIR}/tools/live_view.py DESTINATION ${RGBDVO_DATA_DIR}/tools COMPONENT runtime)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/CHANGELOG.md ${PROJECT_SOURCE_DIR}/LICENSE
  DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(FILES ${PROJECT_SOURCE_DIR}/lcm/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} RENAME README_lcm.md COMPONENT runtime)

install(EXPORT rgbdvoTargets NAMESPACE rgbdvo:: DESTINATION ${RGBDVO_CMAKE_DIR} COMPONENT dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/rgbdvoConfig.cmake.in
  ${PROJECT_BINARY_DIR}/rgbdvoConfig.cmake
  INSTALL_DESTINATION ${RGBDVO_CMAKE_DIR}
  PATH_VARS RGBDVO_DATA_DIR)
# 0.x: a minor release may break the API, so only the same major.minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/rgbdvoConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/rgbdvoConfig.cmake ${PROJECT_BINARY_DIR}/rgbdvoConfigVersion.cmake
  DESTINATION ${RGBDVO_CMAKE_DIR} COMPONENT dev)

configure_file(${PROJECT_SOURCE_DIR}/cmake/rgbdvo.pc.in ${PROJECT_BINARY_DIR}/rgbdvo.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/rgbdvo.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)
