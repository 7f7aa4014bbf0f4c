# rgbdvo_drivers: frame sources. TUM replay and the synthetic bench always; OpenNI2 optionally.
file(GLOB RGBDVO_DRIVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
rgbdvo_library(rgbdvo_drivers drivers ${RGBDVO_DRIVER_SOURCES})
# libpng directly (OpenCV decodes with it too): image_file.cpp sets libpng's error and warning
# handlers, so a corrupt PNG gives a message instead of a raw line on stderr.
find_package(PNG REQUIRED)
target_link_libraries(rgbdvo_drivers PUBLIC rgbdvo_core rgbdvo_config opencv_imgcodecs Threads::Threads PRIVATE PNG::PNG)
if(RGBDVO_WITH_OPENNI2)
  file(GLOB RGBDVO_OPENNI2_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/openni2/*.cpp)
  target_sources(rgbdvo_drivers PRIVATE ${RGBDVO_OPENNI2_SOURCES})
  target_include_directories(rgbdvo_drivers PRIVATE ${OPENNI2_INCLUDE_DIR})
  target_link_libraries(rgbdvo_drivers PUBLIC ${OPENNI2_LIBRARY})
  target_compile_definitions(rgbdvo_drivers PUBLIC RGBDVO_HAVE_OPENNI2=1)
endif()
