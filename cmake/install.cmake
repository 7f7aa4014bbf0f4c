# Install rules, the exported CMake package and the pkg-config file.
#
#   bin/rgbdvo, bin/rgbdvo-mpi (with MPI), share/man/man1/rgbdvo{,-mpi}.1.gz (help2man, if found)
#   LIB/librgbdvo_{core,config,drivers,tuner,lcm,app}.a (or .so.X.Y with -DBUILD_SHARED_LIBS=ON)
#       LIB = CMAKE_INSTALL_LIBDIR, lib/<multiarch triplet> on Debian (CMakeLists.txt)
#   include/rgbdvo/{core,config,drivers,tuner,lcm,tools/app}/*.hpp  (included as <rgbdvo/core/x.hpp>)
#   include/rgbdvo/version.hpp, include/rgbdvo/{pose_t,odometry_t,tuning_event_t}.hpp (lcm-gen)
#   LIB/cmake/rgbdvo/rgbdvo{Config,ConfigVersion,Targets}.cmake
#   LIB/pkgconfig/rgbdvo-{core,config,drivers,tuner,lcm,app}.pc, one per library, and rgbdvo.pc
#       (= rgbdvo-app, everything)
#   share/rgbdvo/config/*.yaml       parameter sets and the run configuration
#   share/rgbdvo/lcm/*.lcm           message types, for lcm-gen in a subscriber's project
#   share/rgbdvo/python/rgbdvo/*.py  the same types generated for Python
#   share/rgbdvo/tools/*.py          listen.py, plot_trajectory.py (rgbdvo eval --plot), plot_tuning.py,
#                                    lcm2mcap.py, mcap_listen.py, live_view.py (tools/README.md)
#   share/doc/rgbdvo/                README.md, CHANGELOG.md, LICENSE, lcm/README.md, and for
#                                    each package copyright, changelog.gz (cmake/packaging.cmake)
#
# Components: `runtime` (executable, shared libraries, share/), `dev` (headers, static
# libraries and namelinks, CMake and pkg-config files) and `mpi` (rgbdvo-mpi); the .deb
# packages are split the same way.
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
if(TARGET rgbdvo-mpi)
  install(TARGETS rgbdvo-mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT mpi)
endif()

# Manual pages from --help and --version (help2man, Debian package help2man), compressed as
# Debian wants them (gzip -n: no time stamp, the same bytes on every build).
find_program(HELP2MAN help2man)
find_program(GZIP gzip)
if(HELP2MAN AND GZIP)
  set(rgbdvo_man_rgbdvo "RGB-D visual odometry that tunes itself")
  set(rgbdvo_man_rgbdvo-mpi "RGB-D visual odometry; rgbdvo tune as an MPI job")
  foreach(exe rgbdvo rgbdvo-mpi)
    if(NOT TARGET ${exe})
      continue()
    endif()
    set(man ${PROJECT_BINARY_DIR}/man/${exe}.1)
    add_custom_command(OUTPUT ${man}.gz
      COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/man
      COMMAND ${HELP2MAN} --no-info --no-discard-stderr --section 1 "--name=${rgbdvo_man_${exe}}"
              --output ${man} $<TARGET_FILE:${exe}>
      COMMAND ${GZIP} -n -9 -f ${man}
      DEPENDS ${exe} VERBATIM)
    add_custom_target(${exe}_man ALL DEPENDS ${man}.gz)
    if(exe STREQUAL "rgbdvo")
      set(comp runtime)
    else()
      set(comp mpi)
    endif()
    install(FILES ${man}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT ${comp})
  endforeach()
else()
  message(STATUS "rgbdvo: no manual page (help2man not found: apt-get install help2man)")
endif()

foreach(h ${rgbdvo_headers})
  get_filename_component(d ${h} DIRECTORY)
  install(FILES ${PROJECT_SOURCE_DIR}/${h} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/rgbdvo/${d} COMPONENT dev)
endforeach()
install(FILES ${PROJECT_BINARY_DIR}/generated/rgbdvo/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/rgbdvo COMPONENT dev)

if(TARGET rgbdvo_lcm)
  install(FILES ${RGBDVO_LCM_GEN_CPP} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/rgbdvo COMPONENT dev)
  install(FILES ${RGBDVO_LCM_TYPES} DESTINATION ${RGBDVO_DATA_DIR}/lcm COMPONENT runtime)
  install(DIRECTORY ${RGBDVO_LCM_GEN_DIR}/python/rgbdvo DESTINATION ${RGBDVO_DATA_DIR}/python COMPONENT runtime
    FILES_MATCHING PATTERN "*.py")
endif()

# pkg-config: one file per library, rgbdvo-<name>.pc, each naming only what that library needs,
# so a core-only user (pkg-config --cflags --libs rgbdvo-core) gets Eigen's and OpenCV's
# include paths and the six OpenCV modules core links, not every OpenCV module, LCM or OpenNI2.
# OpenCV enters as -l flags, not as Requires: opencv4 (Debian's opencv4.pc lists all its ~70
# modules). Static libraries (the default) need their dependencies on the link line, so those
# are Requires/Libs; shared ones carry them (DT_NEEDED), so there they are Requires.private/
# Libs.private (pkg-config --static adds them). Headers are included as <rgbdvo/core/x.hpp>:
# Cflags has -I${includedir} only.
file(RELATIVE_PATH RGBDVO_PC_UP "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" RGBDVO_PC_UP "${RGBDVO_PC_UP}")
set(RGBDVO_PC_SYSTEM_DIRS ${CMAKE_CXX_IMPLICIT_LINK_DIRECTORIES} ${CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES})
# -L/-I for a dependency's folder unless the compiler searches it anyway.
function(rgbdvo_pc_dir_flag out flag dir)
  set(r "")
  if(dir AND NOT dir IN_LIST RGBDVO_PC_SYSTEM_DIRS)
    set(r "${flag}${dir}")
  endif()
  set(${out} "${r}" PARENT_SCOPE)
endfunction()
get_target_property(rgbdvo_cv_loc opencv_core LOCATION)
get_filename_component(rgbdvo_cv_libdir "${rgbdvo_cv_loc}" DIRECTORY)
rgbdvo_pc_dir_flag(rgbdvo_cv_L "-L" "${rgbdvo_cv_libdir}")
set(rgbdvo_cv_I "")
foreach(d ${OpenCV_INCLUDE_DIRS})
  string(APPEND rgbdvo_cv_I " -I${d}")
endforeach()
# rgbdvo_pc(NAME DESCRIPTION REQUIRES(rgbdvo-* and other .pc, for the headers) DEPS(.pc the
#           library links) LIBS(-l flags it links) CFLAGS)
function(rgbdvo_pc name desc requires deps libs cflags)
  set(pc_name rgbdvo-${name})
  set(pc_desc "${desc}")
  set(pc_lib rgbdvo_${name})
  set(pc_cflags "${cflags}")
  if(BUILD_SHARED_LIBS)
    set(pc_requires "${requires}")
    set(pc_requires_private "${deps}")
    set(pc_libs "")
    set(pc_libs_private "${libs}")
  else()
    string(STRIP "${requires} ${deps}" pc_requires)
    set(pc_requires_private "")
    set(pc_libs "${libs}")
    set(pc_libs_private "")
  endif()
  configure_file(${PROJECT_SOURCE_DIR}/cmake/rgbdvo-component.pc.in ${PROJECT_BINARY_DIR}/pkgconfig/rgbdvo-${name}.pc @ONLY)
  install(FILES ${PROJECT_BINARY_DIR}/pkgconfig/rgbdvo-${name}.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)
endfunction()
rgbdvo_pc(core "rgbdvo odometry and trajectory metrics (Eigen, OpenCV)" "eigen3" ""
  "${rgbdvo_cv_L} -lopencv_video -lopencv_calib3d -lopencv_features2d -lopencv_imgcodecs -lopencv_imgproc -lopencv_core"
  "-std=c++17${rgbdvo_cv_I}")
rgbdvo_pc(config "rgbdvo YAML loading of camera, parameters and run settings" "rgbdvo-core" "yaml-cpp" "" "")
set(rgbdvo_drv_libs "-pthread")
set(rgbdvo_drv_cflags "")
if(RGBDVO_WITH_OPENNI2)
  get_filename_component(rgbdvo_ni_dir "${OPENNI2_LIBRARY}" DIRECTORY)
  rgbdvo_pc_dir_flag(rgbdvo_ni_L "-L" "${rgbdvo_ni_dir}")
  string(STRIP "${rgbdvo_ni_L} -lOpenNI2 -pthread" rgbdvo_drv_libs)
  set(rgbdvo_drv_cflags "-DRGBDVO_HAVE_OPENNI2=1")
endif()
rgbdvo_pc(drivers "rgbdvo frame sources (TUM replay, synthetic, OpenNI2)" "rgbdvo-config rgbdvo-core" "libpng"
  "${rgbdvo_drv_libs}" "${rgbdvo_drv_cflags}")
rgbdvo_pc(tuner "rgbdvo off-line and on-line parameter search" "rgbdvo-drivers rgbdvo-core" "" "-pthread" "")
set(rgbdvo_app_requires "rgbdvo-drivers rgbdvo-tuner rgbdvo-config rgbdvo-core")
if(TARGET rgbdvo_lcm)
  rgbdvo_pc(lcm "rgbdvo LCM publishing" "rgbdvo-core lcm" "" "-pthread" "-DRGBDVO_HAVE_LCM=1")
  set(rgbdvo_app_requires "rgbdvo-lcm ${rgbdvo_app_requires}")
endif()
rgbdvo_pc(app "rgbdvo real-time runtime and its sinks" "${rgbdvo_app_requires}" "" "-pthread" "")

install(FILES ${PROJECT_SOURCE_DIR}/config/manual.yaml ${PROJECT_SOURCE_DIR}/config/op1.yaml
  ${PROJECT_SOURCE_DIR}/config/op2.yaml ${PROJECT_SOURCE_DIR}/config/rgbdvo.yaml
  DESTINATION ${RGBDVO_DATA_DIR}/config COMPONENT runtime)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/listen.py ${PROJECT_SOURCE_DIR}/tools/plot_trajectory.py
  ${PROJECT_SOURCE_DIR}/tools/plot_tuning.py ${PROJECT_SOURCE_DIR}/tools/lcm2mcap.py
  ${PROJECT_SOURCE_DIR}/tools/mcap_listen.py ${PROJECT_SOURCE_DIR}/tools/live_view.py ${PROJECT_SOURCE_DIR}/tools/foxglove_bridge.py
  DESTINATION ${RGBDVO_DATA_DIR}/tools COMPONENT runtime)
install(FILES ${PROJECT_SOURCE_DIR}/tools/foxglove_layout.json DESTINATION ${RGBDVO_DATA_DIR}/tools COMPONENT runtime)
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

# rgbdvo.pc: everything (rgbdvo-app), and where the data and the LCM types are.
configure_file(${PROJECT_SOURCE_DIR}/cmake/rgbdvo.pc.in ${PROJECT_BINARY_DIR}/pkgconfig/rgbdvo.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/pkgconfig/rgbdvo.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)
