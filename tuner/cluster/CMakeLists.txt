# `rgbdvo tune` as one job of several processes (Open MPI, Debian libopenmpi-dev), two variants:
#   rgbdvo_cluster_none  always; a tune started by mpirun/srun stops with a message naming
#                        rgbdvo-mpi instead of running R copies. Linked into `rgbdvo`, so the
#                        executable (and its package) does not depend on MPI.
#   rgbdvo_cluster_mpi   when RGBDVO_WITH_MPI and MPI is found; linked into `rgbdvo-mpi`, the same
#                        commands plus the MPI job (package rgbdvo-mpi, component mpi).
if(RGBDVO_WITH_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
  if(NOT MPI_CXX_FOUND)
    message(WARNING "MPI not found (apt-get install libopenmpi-dev openmpi-bin): building without rgbdvo-mpi")
    set(RGBDVO_WITH_MPI OFF)
    set(RGBDVO_WITH_MPI OFF PARENT_SCOPE)
  endif()
endif()
add_library(rgbdvo_cluster_none STATIC cluster_none.cpp cluster_env.cpp)
target_link_libraries(rgbdvo_cluster_none PUBLIC rgbdvo_tuner)
if(RGBDVO_WITH_MPI)
  add_library(rgbdvo_cluster_mpi STATIC cluster_mpi.cpp cluster_env.cpp)
  target_link_libraries(rgbdvo_cluster_mpi PUBLIC rgbdvo_tuner PRIVATE MPI::MPI_CXX)
  message(STATUS "rgbdvo-mpi (rgbdvo tune as an MPI job): MPI ${MPI_CXX_VERSION}")
endif()
