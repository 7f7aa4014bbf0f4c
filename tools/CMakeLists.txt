# tools/app: the runtime loop, sinks and CLI helpers (rgbdvo_app); tools/cmd_*.cpp: one file per
# `rgbdvo` subcommand, each registering itself; tools/bench/*.cpp: one benchmark executable each.
file(GLOB RGBDVO_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/app/*.cpp)
rgbdvo_library(rgbdvo_app app ${RGBDVO_APP_SOURCES})
target_link_libraries(rgbdvo_app PUBLIC rgbdvo_drivers rgbdvo_tuner rgbdvo_config rgbdvo_core Threads::Threads)
if(TARGET rgbdvo_lcm)
  target_link_libraries(rgbdvo_app PUBLIC rgbdvo_lcm)
endif()

file(GLOB RGBDVO_CMD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
# The commands once, as objects (each registers itself, so they are linked as objects rather
# than from an archive that would drop them), for two executables:
#   rgbdvo      without MPI (tuner/cluster/cluster_none.cpp): the runtime package pulls no MPI
#   rgbdvo-mpi  the same commands with `rgbdvo tune` as an MPI job (mpirun -n R rgbdvo-mpi tune ...),
#               built when MPI is found; its own package (component mpi)
add_library(rgbdvo_commands OBJECT ${RGBDVO_CMD_SOURCES})
target_link_libraries(rgbdvo_commands PUBLIC rgbdvo_app)
add_executable(rgbdvo main.cpp)
target_link_libraries(rgbdvo PRIVATE rgbdvo_commands rgbdvo_app rgbdvo_cluster_none)
if(TARGET rgbdvo_cluster_mpi)
  add_executable(rgbdvo-mpi main.cpp)
  target_link_libraries(rgbdvo-mpi PRIVATE rgbdvo_commands rgbdvo_app rgbdvo_cluster_mpi)
endif()
# `rgbdvo eval --plot` finds its script at <exe>/../share/rgbdvo/tools/, where the install puts it
# (cmake/install.cmake); the build tree gets the same layout, linked to the source's scripts (edits
# take effect without a rebuild; copied where links are not supported).
foreach(script listen.py plot_trajectory.py plot_tuning.py)
  file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/share/rgbdvo/tools)
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${script} ${PROJECT_BINARY_DIR}/share/rgbdvo/tools/${script} COPY_ON_ERROR SYMBOLIC)
endforeach()

if(RGBDVO_BUILD_BENCH)
  file(GLOB RGBDVO_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  foreach(src ${RGBDVO_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE rgbdvo_app)
  endforeach()
  # OpenCV contrib's RgbdOdometry: a benchmark-only peer for bench_vo.
  find_package(OpenCV QUIET COMPONENTS rgbd)
  if(TARGET bench_vo AND TARGET opencv_rgbd)
    target_link_libraries(bench_vo PRIVATE opencv_rgbd)
    target_compile_definitions(bench_vo PRIVATE RGBDVO_HAVE_CV_RGBD=1)
  endif()
  # pagmo (Debian libpagmo-dev): a benchmark-only library optimizer for bench_tuner compare.
  # Without it bench_tuner builds and runs, minus the pagmo rows.
  find_package(pagmo CONFIG QUIET)
  if(TARGET bench_tuner AND TARGET Pagmo::pagmo)
    target_link_libraries(bench_tuner PRIVATE Pagmo::pagmo)
    target_compile_definitions(bench_tuner PRIVATE RGBDVO_HAVE_PAGMO=1)
    message(STATUS "bench_tuner: with pagmo ${pagmo_VERSION}")
  endif()
endif()
