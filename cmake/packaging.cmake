# Debian packages from the install tree: `cpack -G DEB` in the build folder writes
#   rgbdvo_<version>_<arch>.deb      the executable, shared libraries (if built shared), share/rgbdvo,
#                                    the manual page
#   rgbdvo-dev_<version>_<arch>.deb  headers, static libraries / namelinks, CMake and pkg-config files
#   rgbdvo-mpi_<version>_<arch>.deb  rgbdvo-mpi (`mpirun -n R rgbdvo-mpi tune ...`), when built
#                                    with MPI; the only package that depends on libopenmpi
#   rgbdvo{,-mpi}-dbgsym_<version>_<arch>.ddeb  the split debug information, for a build with -g
#                                    (CMAKE_BUILD_TYPE RelWithDebInfo or Debug)
# Binaries are stripped (CPACK_STRIP_FILES). Every package carries /usr/share/doc/<package>/
# copyright (machine-readable, from LICENSE) and changelog.gz (Debian format: a native package's
# one entry per version, pointing at the upstream CHANGELOG.md), which lintian requires.
# Runtime dependencies come from dpkg-shlibdeps on the installed ELF files (exact sonames of the
# build machine's OpenCV, yaml-cpp, LCM, OpenNI2, libstdc++); the -dev package depends on the
# Debian -dev packages a consumer's find_package / pkg-config needs.
# lintian's remaining tags and why they stay: docs/packaging.md.
set(CPACK_PACKAGE_NAME rgbdvo)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "rgbdvo maintainers")
set(CPACK_PACKAGE_CONTACT "rgbdvo maintainers <maintainers@users.noreply.rgbdvo.example>")
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_GENERATOR DEB)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime dev)
if(TARGET rgbdvo-mpi)
  list(APPEND CPACK_COMPONENTS_ALL mpi)
endif()
# A build with -g: CPack moves the debug information into <package>-dbgsym .ddeb files and strips
# the ELF files of the packages itself (it needs them unstripped for that). Otherwise the
# install step strips them.
if(CMAKE_BUILD_TYPE MATCHES "^(RelWithDebInfo|Debug)$")
  set(CPACK_DEBIAN_DEBUGINFO_PACKAGE ON)
  set(CPACK_STRIP_FILES OFF)
else()
  set(CPACK_STRIP_FILES ON)
endif()
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://rgbdvo.example/rgbdvo")

# Synopses (at most 80 characters) and extended descriptions, one per package: the first line
# of each component's description is its synopsis; CPack indents the other lines by one space
# and turns the empty ones into " ." (so lines here stay under 80 characters). CPack would put
# CPACK_PACKAGE_DESCRIPTION_SUMMARY (by default project(DESCRIPTION), 95 characters) in front of
# each unless it is CPack's own placeholder, which is what it is set to here.
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_NAME} built using CMake")
set(rgbdvo_deb_about "rgbdvo estimates the motion of an RGB-D camera frame to frame
(AKAZE keypoints, two-loop RANSAC and Kabsch fits after Kostusiak and
Skrzypczynski, JAMRIS 2019), tunes its parameters off-line (PSO, ecological EA)
and on-line, and publishes bot_core-compatible poses over LCM.")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME rgbdvo)
set(CPACK_COMPONENT_RUNTIME_DESCRIPTION "RGB-D visual odometry that tunes itself
${rgbdvo_deb_about}

This package holds the rgbdvo command (run, eval, tune, synth, demo, listen),
its parameter sets and the LCM message types.")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
# listen.py and the plots run on python3 (matplotlib, numpy); LCM's tools record and replay logs.
set(CPACK_DEBIAN_RUNTIME_PACKAGE_RECOMMENDS "python3, python3-matplotlib, python3-numpy, liblcm-bin")

set(CPACK_DEBIAN_DEV_PACKAGE_NAME rgbdvo-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_COMPONENT_DEV_DESCRIPTION "RGB-D visual odometry that tunes itself - development files
${rgbdvo_deb_about}

This package holds the headers (<rgbdvo/core/odometry.hpp>, ...), the libraries
rgbdvo_core, _config, _drivers, _tuner, _lcm and _app, their CMake package
(find_package(rgbdvo), targets rgbdvo::core ...) and one pkg-config file per
library (rgbdvo-core.pc ...).")
set(rgbdvo_dev_depends "rgbdvo (= ${PROJECT_VERSION}), libopencv-dev (>= 4.2), libeigen3-dev (>= 3.3), libyaml-cpp-dev, libpng-dev, pkg-config")
if(RGBDVO_WITH_LCM)
  string(APPEND rgbdvo_dev_depends ", liblcm-dev, liblcm-bin, libglib2.0-dev")
endif()
if(RGBDVO_WITH_OPENNI2)
  string(APPEND rgbdvo_dev_depends ", libopenni2-dev")
endif()
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS "${rgbdvo_dev_depends}")
set(CPACK_DEBIAN_DEV_PACKAGE_SHLIBDEPS OFF)

set(CPACK_DEBIAN_MPI_PACKAGE_NAME rgbdvo-mpi)
set(CPACK_COMPONENT_MPI_DESCRIPTION "RGB-D visual odometry that tunes itself - MPI tuner
${rgbdvo_deb_about}

This package holds rgbdvo-mpi, the rgbdvo command built with Open MPI: started
as mpirun -n R rgbdvo-mpi tune ..., the R processes share the sequences of one
parameter search.")
set(CPACK_DEBIAN_MPI_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_MPI_PACKAGE_DEPENDS "rgbdvo (= ${PROJECT_VERSION})")
set(CPACK_DEBIAN_MPI_PACKAGE_RECOMMENDS "openmpi-bin")

# copyright and changelog.gz for each package's /usr/share/doc/<package>/.
file(READ ${PROJECT_SOURCE_DIR}/LICENSE rgbdvo_license)
string(REGEX REPLACE "\n$" "" rgbdvo_license "${rgbdvo_license}")
string(REGEX MATCH "Copyright \\(c\\) ([^\n]*)" rgbdvo_copyright_line "${rgbdvo_license}")
string(REGEX REPLACE "\n\n" "\n.\n" rgbdvo_license_body "${rgbdvo_license}")
string(REGEX REPLACE "\n" "\n " rgbdvo_license_body "${rgbdvo_license_body}")
file(WRITE ${PROJECT_BINARY_DIR}/debian/copyright
"Format: https://www.debian.org/doc/packaging-manuals/copyright-format/1.0/
Upstream-Name: rgbdvo

Files: *
Copyright: ${CMAKE_MATCH_1}
License: BSD-3-Clause

License: BSD-3-Clause
 ${rgbdvo_license_body}
")
# The entry's date: SOURCE_DATE_EPOCH when set (reproducible builds), else now.
string(TIMESTAMP rgbdvo_deb_date "%a, %d %b %Y %H:%M:%S +0000" UTC)
file(WRITE ${PROJECT_BINARY_DIR}/debian/changelog
"rgbdvo (${PROJECT_VERSION}) unstable; urgency=medium

  * Upstream release ${PROJECT_VERSION}: see /usr/share/doc/rgbdvo/CHANGELOG.md.

 -- ${CPACK_PACKAGE_CONTACT}  ${rgbdvo_deb_date}
")
find_program(GZIP gzip REQUIRED)
execute_process(COMMAND ${GZIP} -n -9 -c ${PROJECT_BINARY_DIR}/debian/changelog
  OUTPUT_FILE ${PROJECT_BINARY_DIR}/debian/changelog.gz RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "gzip of ${PROJECT_BINARY_DIR}/debian/changelog failed")
endif()
foreach(comp ${CPACK_COMPONENTS_ALL})
  string(TOUPPER ${comp} COMP)
  install(FILES ${PROJECT_BINARY_DIR}/debian/copyright ${PROJECT_BINARY_DIR}/debian/changelog.gz
    DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/${CPACK_DEBIAN_${COMP}_PACKAGE_NAME} COMPONENT ${comp})
endforeach()
include(CPack)
