// How a process learns it was started as part of a job (with or without MPI built in).
#include "tuner/cluster/cluster.hpp"

#include <cstdlib>

namespace rgbdvo::cluster {

std::string launcherVariable() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
    if (const char* e = std::getenv(v)) return std::string(v) + "=" + e;
  return {};
}

}  // namespace rgbdvo::cluster
