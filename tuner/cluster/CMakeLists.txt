# rgbdvo_cluster: `rgbdvo tune` as one job of several processes (Open MPI, Debian libopenmpi-dev).
# With RGBDVO_WITH_MPI off or MPI absent the library still builds: it reports that MPI is not
# available, and a tune started by mpirun/srun stops with a message instead of running R copies.
if(RGBDVO_WITH_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
  if(NOT MPI_CXX_FOUND)
    message(WARNING "MPI not found (apt-get install libopenmpi-dev openmpi-bin): building `rgbdvo tune` without MPI")
    set(RGBDVO_WITH_MPI OFF)
    set(RGBDVO_WITH_MPI OFF PARENT_SCOPE)
  endif()
endif()
if(RGBDVO_WITH_MPI)
  add_library(rgbdvo_cluster STATIC cluster_mpi.cpp cluster_env.cpp)
  target_link_libraries(rgbdvo_cluster PUBLIC rgbdvo_tuner PRIVATE MPI::MPI_CXX)
  message(STATUS "rgbdvo tune: with MPI ${MPI_CXX_VERSION}")
else()
  add_library(rgbdvo_cluster STATIC cluster_none.cpp cluster_env.cpp)
  target_link_libraries(rgbdvo_cluster PUBLIC rgbdvo_tuner)
endif()
