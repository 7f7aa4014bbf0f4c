# The synthetic OpenNI2 device driver and a private OpenNI2 folder that loads it, so the tests
# run the real libOpenNI2 (Debian's) without hardware and without root:
#
#   ${RGBDVO_OPENNI2_FAKE_ROOT}/libOpenNI2.so.0                          copy of the system library
#   ${RGBDVO_OPENNI2_FAKE_ROOT}/OpenNI2/Drivers/libRgbdvoFakeDevice.so.0 the synthetic device
#   ${RGBDVO_OPENNI2_FAKE_ROOT}/OpenNI2/Drivers/libOniFile.so.0          -> system .oni player
#
# libOpenNI2 loads every lib*.so.0 in OpenNI2/Drivers/ beside itself (Repository= in
# /etc/openni2/OpenNI.ini is commented out on Debian). tests/test_openni2*.cpp get a build
# RUNPATH to the folder, so they load the private copy; each checks that at run time.
if(NOT RGBDVO_WITH_OPENNI2)
  return()
endif()

set(RGBDVO_OPENNI2_FAKE_ROOT ${CMAKE_CURRENT_BINARY_DIR}/root)
set(fake_drivers ${RGBDVO_OPENNI2_FAKE_ROOT}/OpenNI2/Drivers)
file(MAKE_DIRECTORY ${fake_drivers})

get_filename_component(openni2_real ${OPENNI2_LIBRARY} REALPATH)
get_filename_component(openni2_libdir ${openni2_real} DIRECTORY)
configure_file(${openni2_real} ${RGBDVO_OPENNI2_FAKE_ROOT}/libOpenNI2.so.0 COPYONLY)
set(onifile ${openni2_libdir}/OpenNI2/Drivers/libOniFile.so.0)
if(EXISTS ${onifile})
  file(CREATE_LINK ${onifile} ${fake_drivers}/libOniFile.so.0 SYMBOLIC)
else()
  message(WARNING "${onifile} not found: .oni playback tests will fail")
endif()

# The scene is shared by the driver and the tests (they render what the device should serve).
add_library(rgbdvo_fake_scene STATIC fake_scene.cpp)
set_target_properties(rgbdvo_fake_scene PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(rgbdvo_fake_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rgbdvo_fake_scene PUBLIC Eigen3::Eigen)

add_library(RgbdvoFakeDevice MODULE fake_driver.cpp)
target_include_directories(RgbdvoFakeDevice PRIVATE ${OPENNI2_INCLUDE_DIR})
target_link_libraries(RgbdvoFakeDevice PRIVATE rgbdvo_fake_scene Threads::Threads)
set_target_properties(RgbdvoFakeDevice PROPERTIES PREFIX "lib" SUFFIX ".so.0"
  LIBRARY_OUTPUT_DIRECTORY ${fake_drivers})
# A symbol left undefined would only show as OpenNI2 silently skipping the driver. (Not in a
# sanitizer build: the module then takes the sanitizer runtime from the test executable.)
if(NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize=")
  target_link_options(RgbdvoFakeDevice PRIVATE -Wl,--no-undefined)
endif()

# With the synthetic bench in the tree (drivers/synth_*), the device can serve its scenarios
# (RGBDVO_FAKE_SCENARIO). Its sources are compiled into the module again, position-independent,
# rather than linking the static rgbdvo_drivers (not built with -fPIC).
set(synth_sources ${PROJECT_SOURCE_DIR}/drivers/synth_scene.cpp ${PROJECT_SOURCE_DIR}/drivers/synth_scenario.cpp
  ${PROJECT_SOURCE_DIR}/drivers/synth_render.cpp ${PROJECT_SOURCE_DIR}/drivers/synth_sequence.cpp)
set(have_synth ON)
foreach(f ${synth_sources})
  if(NOT EXISTS ${f})
    set(have_synth OFF)
  endif()
endforeach()
if(have_synth)
  target_sources(RgbdvoFakeDevice PRIVATE ${synth_sources} ${PROJECT_SOURCE_DIR}/core/camera.cpp
    ${PROJECT_SOURCE_DIR}/core/trajectory.cpp ${PROJECT_SOURCE_DIR}/core/text.cpp ${PROJECT_SOURCE_DIR}/core/frame.cpp)
  target_compile_definitions(RgbdvoFakeDevice PRIVATE RGBDVO_FAKE_HAVE_SYNTH=1)
  target_include_directories(RgbdvoFakeDevice PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/include_tree ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(RgbdvoFakeDevice PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
  set(fake_scenario textured)  # the ATE check records the bench's scenario
else()
  set(fake_scenario "")
endif()
# The driver API header has unused parameters and old-style casts we do not own.
target_compile_options(RgbdvoFakeDevice PRIVATE -Wno-unused-parameter)

file(GLOB openni2_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/test_openni2*.cpp)
foreach(src ${openni2_tests})
  get_filename_component(name ${src} NAME_WE)
  if(TARGET ${name})
    add_dependencies(${name} RgbdvoFakeDevice)
    target_link_libraries(${name} PRIVATE rgbdvo_fake_scene)
    target_compile_definitions(${name} PRIVATE RGBDVO_OPENNI2_FAKE_ROOT="${RGBDVO_OPENNI2_FAKE_ROOT}")
    set_target_properties(${name} PROPERTIES BUILD_RPATH ${RGBDVO_OPENNI2_FAKE_ROOT})
  endif()
endforeach()

# Helpers for the ATE check: .oni -> TUM folder, and ATE of a trajectory against ground truth.
add_executable(rgbdvo_fake_tool fake_tool.cpp)
target_link_libraries(rgbdvo_fake_tool PRIVATE rgbdvo_drivers rgbdvo_core rgbdvo_fake_scene)
add_dependencies(rgbdvo_fake_tool RgbdvoFakeDevice)

if(POLICY CMP0110)
  cmake_policy(SET CMP0110 NEW)  # test names with spaces, like the Catch2 ones
endif()
# `rgbdvo run` on openni2:REC.oni vs the same frames from a TUM folder (skipped, exit 77, until
# this build has `rgbdvo run` and the tum: source).
add_test(NAME "openni2: rgbdvo run on an .oni of the synthetic device matches its TUM replay (ATE within 10 %)"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_ate_oni_vs_tum.sh ${PROJECT_BINARY_DIR}/bin ${RGBDVO_OPENNI2_FAKE_ROOT} 90 "" ${fake_scenario})
set_tests_properties("openni2: rgbdvo run on an .oni of the synthetic device matches its TUM replay (ATE within 10 %)"
  PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
