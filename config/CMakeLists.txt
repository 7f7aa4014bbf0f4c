# rgbdvo_config: YAML loading of the camera, the VO parameters and the run settings (yaml-cpp:
# it reports line numbers and parses plain YAML; OpenCV's FileStorage wants a %YAML:1.0 header).
file(GLOB RGBDVO_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(rgbdvo_config STATIC ${RGBDVO_CONFIG_SOURCES})
target_link_libraries(rgbdvo_config PUBLIC rgbdvo_core PRIVATE yaml-cpp)
target_compile_definitions(rgbdvo_config PUBLIC RGBDVO_CONFIG_DIR="${CMAKE_SOURCE_DIR}/config")
