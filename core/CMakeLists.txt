# rgbdvo_core: the odometry and the trajectory metrics. Eigen and OpenCV only.
file(GLOB RGBDVO_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
rgbdvo_library(rgbdvo_core core ${RGBDVO_CORE_SOURCES})
# opencv_imgcodecs: not used by core itself, but anyone feeding it images reads them with it.
target_link_libraries(rgbdvo_core PUBLIC Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs opencv_features2d opencv_calib3d opencv_video)
