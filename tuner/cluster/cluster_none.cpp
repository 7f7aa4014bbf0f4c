// Built without MPI: no job can be started.
#include "tuner/cluster/cluster.hpp"

#include <cstdlib>
#include <stdexcept>

namespace rgbdvo::cluster {

bool available() { return false; }

std::unique_ptr<Job> Job::start() {
  throw std::runtime_error("this rgbdvo was built without MPI (cmake -DRGBDVO_WITH_MPI=ON with libopenmpi-dev installed)");
}

}  // namespace rgbdvo::cluster
