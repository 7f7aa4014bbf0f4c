// No MPI (the `rgbdvo` executable; `rgbdvo-mpi` links cluster_mpi.cpp): no job can be started.
#include "tuner/cluster/cluster.hpp"

#include <cstdlib>
#include <stdexcept>

namespace rgbdvo::cluster {

bool available() { return false; }

std::unique_ptr<Job> Job::start() {
  throw std::runtime_error("this rgbdvo has no MPI: run the job with rgbdvo-mpi (package rgbdvo-mpi; built by -DRGBDVO_WITH_MPI=ON with libopenmpi-dev)");
}

}  // namespace rgbdvo::cluster
