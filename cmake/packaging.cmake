# Debian packages from the install tree: `cpack -G DEB` in the build folder writes
#   rgbdvo_<version>_<arch>.deb      the executable, shared libraries (if built shared), share/rgbdvo
#   rgbdvo-dev_<version>_<arch>.deb  headers, static libraries / namelinks, CMake and pkg-config files
# Runtime dependencies come from dpkg-shlibdeps on the installed ELF files (exact sonames of the
# build machine's OpenCV, yaml-cpp, LCM, OpenNI2, libstdc++); the -dev package depends on the
# Debian -dev packages a consumer's find_package / pkg-config needs.
set(CPACK_PACKAGE_NAME rgbdvo)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_DESCRIPTION "rgbdvo estimates the motion of an RGB-D camera frame to frame (Kostusiak &
Skrzypczynski, JAMRIS 2019), tunes its parameters off-line (PSO, ecological EA) and on-line,
and publishes bot_core-compatible poses over LCM.")
set(CPACK_PACKAGE_VENDOR "rgbdvo maintainers")
set(CPACK_PACKAGE_CONTACT "rgbdvo maintainers <maintainers@users.noreply.rgbdvo.example>")
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_GENERATOR DEB)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME rgbdvo)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
# listen.py and the plots run on python3 (matplotlib, numpy); LCM's tools record and replay logs.
set(CPACK_DEBIAN_RUNTIME_PACKAGE_RECOMMENDS "python3, python3-matplotlib, python3-numpy, liblcm-bin")
set(CPACK_DEBIAN_DEV_PACKAGE_NAME rgbdvo-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(rgbdvo_dev_depends "rgbdvo (= ${PROJECT_VERSION}), libopencv-dev (>= 4.2), libeigen3-dev (>= 3.3), libyaml-cpp-dev, pkg-config")
if(RGBDVO_WITH_LCM)
  string(APPEND rgbdvo_dev_depends ", liblcm-dev, liblcm-bin, libglib2.0-dev")
endif()
if(RGBDVO_WITH_OPENNI2)
  string(APPEND rgbdvo_dev_depends ", libopenni2-dev")
endif()
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS "${rgbdvo_dev_depends}")
set(CPACK_DEBIAN_DEV_PACKAGE_SHLIBDEPS OFF)
include(CPack)
