# rgbdvo_tuner: parameter search (PSO, EA), the evaluation cache, the thread pool, on-line tuning.
file(GLOB RGBDVO_TUNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
rgbdvo_library(rgbdvo_tuner tuner ${RGBDVO_TUNER_SOURCES})
target_link_libraries(rgbdvo_tuner PUBLIC rgbdvo_drivers rgbdvo_core Threads::Threads)
