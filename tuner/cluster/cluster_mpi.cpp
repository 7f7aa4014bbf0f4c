// The job over MPI: broadcast and gather of byte strings on MPI_COMM_WORLD.
#include "tuner/cluster/cluster.hpp"

#include <mpi.h>

#include <climits>
#include <cstdlib>
#include <stdexcept>

namespace rgbdvo::cluster {

namespace {

void check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char msg[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, msg, &len);
  throw std::runtime_error(std::string("MPI ") + what + ": " + std::string(msg, len));
}

class MpiJob : public Job {
 public:
  MpiJob() {
    int provided = 0;
    check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "init");
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    char name[MPI_MAX_PROCESSOR_NAME];
    int len = 0;
    MPI_Get_processor_name(name, &len);
    host_.assign(name, len);
  }
  ~MpiJob() override { MPI_Finalize(); }

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  std::string host() const override { return host_; }

  void broadcast(std::string& bytes) override {
    unsigned long long n = bytes.size();
    check(MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD), "broadcast");
    if (n > static_cast<unsigned long long>(INT_MAX)) throw std::runtime_error("MPI broadcast: message over 2 GB");
    bytes.resize(n);
    if (n) check(MPI_Bcast(bytes.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD), "broadcast");
  }

  std::vector<std::string> gather(const std::string& bytes) override {
    if (bytes.size() > static_cast<size_t>(INT_MAX)) throw std::runtime_error("MPI gather: message over 2 GB");
    int n = static_cast<int>(bytes.size());
    std::vector<int> sizes(rank_ == 0 ? size_ : 0), displs(sizes.size());
    check(MPI_Gather(&n, 1, MPI_INT, sizes.data(), 1, MPI_INT, 0, MPI_COMM_WORLD), "gather");
    std::string all;
    if (rank_ == 0) {
      long long total = 0;
      for (int r = 0; r < size_; ++r) {
        displs[r] = static_cast<int>(total);
        total += sizes[r];
        if (total > INT_MAX) throw std::runtime_error("MPI gather: messages over 2 GB");
      }
      all.resize(static_cast<size_t>(total));
    }
    check(MPI_Gatherv(bytes.data(), n, MPI_CHAR, all.data(), sizes.data(), displs.data(), MPI_CHAR, 0, MPI_COMM_WORLD),
          "gather");
    std::vector<std::string> out;
    for (int r = 0; rank_ == 0 && r < size_; ++r) out.push_back(all.substr(displs[r], sizes[r]));
    return out;
  }

  [[noreturn]] void abort(int code) override {
    MPI_Abort(MPI_COMM_WORLD, code);
    std::_Exit(code);
  }

 private:
  int rank_ = 0, size_ = 1;
  std::string host_;
};

}  // namespace

bool available() { return true; }

std::unique_ptr<Job> Job::start() { return std::make_unique<MpiJob>(); }

}  // namespace rgbdvo::cluster
