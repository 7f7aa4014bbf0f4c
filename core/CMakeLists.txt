# rgbdvo_core: the odometry and the trajectory metrics. Eigen and OpenCV only.
file(GLOB RGBDVO_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(rgbdvo_core STATIC ${RGBDVO_CORE_SOURCES})
target_link_libraries(rgbdvo_core PUBLIC Eigen3::Eigen opencv_core opencv_imgproc opencv_features2d opencv_calib3d)
target_include_directories(rgbdvo_core PUBLIC ${CMAKE_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
