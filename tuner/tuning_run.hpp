/// One off-line tuning run (`rgbdvo tune`) on this process: the orchestration around the
/// optimizer. The steps, in order:
///   lockOutput      the root takes OUT/.lock (flock) before any work
///   chooseImages    whether the sequences keep their images (full re-runs, frame-time model)
///   loadSequences   each process loads and caches the sequences it owns (shardByCost)
///   modelFrameCosts the frame-time model's costs: measured once, or read back on --resume
///   serve           ranks > 0: answer the root's score requests until it stops them
///   ownOutputs      the root: args.txt, objective.txt, frame_costs.txt (or the resume check)
///   scoreBaselines  the --base set on every search sequence
///   readJournal     --resume: what the earlier run evaluated answers the same candidates now
///   search          the optimizer, evaluations.csv and iterations.csv written per iteration
///   report          summary.txt (winner against the base and the paper's sets), best.yaml
/// Errors: without a job, every error propagates (TuningUsageError for a usage error). In a job
/// of several processes an error on any process ends the whole job (the others would wait
/// forever): exit 2 for a usage error, 1 otherwise.
#pragma once

#include "rgbdvo/core/params.hpp"
#include "rgbdvo/drivers/frame_source.hpp"
#include "rgbdvo/tuner/dataset.hpp"
#include "rgbdvo/tuner/objective.hpp"
#include "rgbdvo/tuner/optimizer.hpp"
#include "rgbdvo/tuner/search_space.hpp"
#include "rgbdvo/tuner/tuning.hpp"

#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace rgbdvo {

namespace cluster {
class Job;
}
class DistributedScorer;
class LocalScorer;

/// Everything a tuning run is given (what `rgbdvo tune` parsed from its options).
struct TuningSetup {
  std::vector<DatasetEntry> entries;
  std::vector<int> search, holdout;  // entry indices
  std::filesystem::path out;
  std::string method, strategy, base_name;
  ObjectiveOptions oo;
  Aggregate agg = Aggregate::kMean;
  int threads = 2, n_seeds = 1, particles = 40, iterations = 20, report_seeds = 8;
  long long seed = 1;
  double tau_lo = kTuneTauLo, tau_hi = kTuneTauHi;
  SourceOptions so;
  bool quiet = false, resume = false, plot = true;
  CommonOptions common;
  bool budget_given = false;
  VoParams base;
  std::shared_ptr<SearchSpace> space;
  std::vector<std::string> saved_args;  // OUT/args.txt, one token a line (--resume reads it back)
};

/// What the fitness of a candidate depends on (OUT/objective.txt); a resumed run must match it
/// line for line.
std::string tuningFingerprint(const TuningSetup& s);

/// A usage error found by the run itself (the output folder held by another tune, a --resume
/// whose objective changed): exit 2.
struct TuningUsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Test seam, the only one of a tuning run: kill this process with SIGKILL just before its K-th
/// score request (1 = the baselines, then one per batch the journal could not answer, then the
/// report; on ranks > 0, the K-th request served). 0 = never. The tests set it through the
/// environment, RGBDVO_TUNE_DIE=RANK:K (tuningFaultFromEnvironment), to check --resume after a
/// kill at any point and that a dead rank ends an MPI job.
struct TuningFault {
  int kill_before_request = 0;
  void atRequest(int k) const;  ///< raises SIGKILL when k == kill_before_request
};
/// RGBDVO_TUNE_DIE=RANK:K for process `rank`; no fault when unset, malformed or for another rank.
TuningFault tuningFaultFromEnvironment(int rank);

class TuningRun {
 public:
  /// `job`: the job of several processes this one is part of, or null (one process).
  /// `on_outputs_owned(message)`: called on the root once it writes into OUT, with the message
  /// for a stop signal from then on (where the journal is, how to resume).
  TuningRun(TuningSetup setup, cluster::Job* job, TuningFault fault,
            std::function<void(const std::string& signal_message)> on_outputs_owned = {});
  ~TuningRun();
  TuningRun(const TuningRun&) = delete;
  TuningRun& operator=(const TuningRun&) = delete;

  /// Every step for this process. 0 when done; 1 when an error ended the job (the error was
  /// printed). Without a job, errors are thrown.
  int run();
  /// Rank 0: the process that owns the output folder (always true without a job).
  bool root() const { return root_; }

 private:
  class FolderLock;
  class HookedBackend;

  void lockOutput();
  void chooseImages();
  void loadSequences();
  void modelFrameCosts();
  int serve();
  void ownOutputs();
  void scoreBaselines();
  std::vector<Evaluation> readJournal();
  OptimResult search(const std::vector<Evaluation>& known, int* replayed);
  void report(const OptimResult& r, int replayed);
  std::string reportSets(const OptimResult& r);
  void writeBest(const OptimResult& r, const std::vector<std::string>& on_bound);
  /// Runs one step; in a job an error ends every process (returns 1, or exits 2 on a usage
  /// error); without one it propagates. Returns 0 when the step succeeded.
  template <class Step>
  int guarded(Step&& step);
  int fail(const std::string& msg);

  TuningSetup s_;
  cluster::Job* job_;
  TuningFault fault_;
  std::function<void(const std::string&)> on_outputs_owned_;
  int rank_ = 0, ranks_ = 1;
  bool root_ = true;
  std::string who_;  // the prefix of this process's messages
  std::unique_ptr<FolderLock> lock_;
  bool replay_ = false, keep_images_ = false;
  std::unique_ptr<ThreadPool> pool_;
  std::chrono::steady_clock::time_point t_start_;
  std::vector<int> owner_;  // the rank that loads each entry
  std::map<int, std::shared_ptr<const SequenceCache>> caches_;
  ObjectiveOptions oo_;  // the setup's, with the frame-time model's costs
  std::string costs_text_;
  std::unique_ptr<LocalScorer> local_;
  std::unique_ptr<DistributedScorer> dist_;
  std::unique_ptr<HookedBackend> backend_;
  std::filesystem::path journal_, journal_prev_;
  std::vector<double> baselines_, weights_;
  std::vector<std::string> part_names_;
  std::vector<std::string> verdict_;  // why the winner is not better than the base, if it is not
};

}  // namespace rgbdvo
