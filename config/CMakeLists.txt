# rgbdvo_config: YAML loading of the camera, the VO parameters and the run settings (yaml-cpp:
# it reports line numbers and parses plain YAML; OpenCV's FileStorage wants a %YAML:1.0 header).
file(GLOB RGBDVO_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
rgbdvo_library(rgbdvo_config config ${RGBDVO_CONFIG_SOURCES})
target_link_libraries(rgbdvo_config PUBLIC rgbdvo_core PRIVATE yaml-cpp)
# configDir(): $RGBDVO_CONFIG_DIR, else <exe>/../share/rgbdvo/config (an install), else the source
# tree's config/ (a build tree), else the install prefix's.
target_compile_definitions(rgbdvo_config PRIVATE RGBDVO_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  RGBDVO_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/rgbdvo/config")
