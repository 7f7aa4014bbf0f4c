/// `rgbdvo tune` as one job of several processes: the job's start and end, and the byte
/// transport the tuner's DistributedScorer uses (tuner/shard.hpp), over MPI.
///
/// Built with Open MPI when RGBDVO_WITH_MPI is on and MPI is found; otherwise available() is
/// false and start() throws, so that a binary without MPI never runs as R independent copies.
/// The MPI calls are made from the thread that called start() only (MPI_THREAD_FUNNELED);
/// the evaluation threads never touch MPI.
#pragma once

#include "rgbdvo/tuner/shard.hpp"

#include <memory>
#include <string>

namespace rgbdvo::cluster {

/// True when this binary was built with MPI.
bool available();

/// "NAME=VALUE" of the environment variable by which mpirun / srun marks a job process
/// (OMPI_COMM_WORLD_SIZE, PMIX_RANK, PMI_SIZE), or "" when started on its own.
std::string launcherVariable();

class Job : public Transport {
 public:
  /// MPI_Init_thread. Throws std::runtime_error when built without MPI or MPI fails to start.
  static std::unique_ptr<Job> start();
  ~Job() override = default;
  /// Ends every process of the job (MPI_Abort) with exit code `code`. Does not return.
  [[noreturn]] virtual void abort(int code) = 0;
  /// This process's host name (for messages).
  virtual std::string host() const = 0;
};

}  // namespace rgbdvo::cluster
