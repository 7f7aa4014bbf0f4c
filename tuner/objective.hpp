/// The tuner's fitness: trajectory error of a VO run against ground truth (the paper's eq. 6, 7).
///
///  - kAte: ATE RMSE in metres after rigid SE(3) alignment (core/metrics.hpp computeAte,
///    nearest-stamp association within max_dt_s).
///  - kRpe: translational RPE RMSE in metres over a 1 s delta (computeRpeSeconds, the paper's
///    choice and TUM's default), or over `rpe_delta_frames` frames when that is > 0
///    (computeRpeFrames with every pair (k, k + N)).
/// Over several sequences the fitness is the mean of the per-sequence values.
///
/// Noise. The RANSAC draws depend on VoParams::seed, and the seed alone moves ATE on fr1_xyz
/// about as much as switching parameter sets. Candidates are therefore compared under common
/// random numbers: every candidate runs with the same VO seeds (`vo_seeds`), and the fitness
/// is the mean over those seeds (S = vo_seeds.size(); one seed by default). seedSpread() gives
/// the per-seed values of one parameter set for reporting a winner against the baselines.
///
/// Failure. A VO run that throws, or whose trajectory cannot be scored (computeAte/Rpe throw
/// when fewer than 3 poses associate with the ground truth, or no RPE pair fits), makes the
/// candidate's fitness +inf, with the reason in the result: such a candidate can never become
/// a best, and one failed (sequence, seed) run fails the candidate (a mean with +inf). Nothing
/// escapes evaluate(). Finite-penalty alternatives were rejected because any finite value
/// becomes a scale the optimizers compare against.
#pragma once

#include "rgbdvo/tuner/eval_cache.hpp"
#include "rgbdvo/tuner/optimizer.hpp"
#include "rgbdvo/tuner/search_space.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace rgbdvo {

enum class Metric { kAte, kRpe };
const char* toString(Metric m);
/// "ate" | "rpe"; throws std::invalid_argument otherwise.
Metric parseMetric(const std::string& s);

struct ObjectiveOptions {
  Metric metric = Metric::kAte;
  double rpe_delta_s = 1.0;       ///< RPE time delta, seconds (when rpe_delta_frames == 0)
  int rpe_delta_frames = 0;       ///< > 0: RPE over this many frames instead
  double max_dt_s = 0.02;         ///< ground-truth association tolerance, seconds
  std::vector<uint64_t> vo_seeds{1};  ///< common random numbers: the same for every candidate
  bool use_cache = true;          ///< false: every candidate is a full re-run (slow; for checking)
  /// Keyframe method: a candidate is a plain run replayed from the frames in memory (replayRun,
  /// bit-identical to `rgbdvo run` with its parameters) whenever the sequence kept its images.
  bool replay_keyframe = true;
  /// The frame budget (frame_model.hpp): infeasible or penalised above it.
  FrameBudget budget;
};

/// Outcome of one VO run (one sequence, one VO seed).
struct RunScore {
  double value = kInf;      ///< metric in metres; +inf when the run failed or could not be scored
  double seconds = 0;       ///< wall time of the run and its scoring
  int tracked = 0, failed = 0;
  bool evaluated = false;   ///< false: not run (deadline passed first, or not this process's sequence)
  bool cached = false;      ///< from the cache or a replay from memory (else a full re-run)
  double error_m = kInf;    ///< the metric itself (value before the frame budget's penalty)
  double frame_ms = 0;      ///< modelled frame time (frame_model.hpp); 0 = not modelled
  std::string error;        ///< "NAME (VO seed S): why" when value is +inf
};

/// Error of one VO trajectory against a ground truth under `opt`'s metric. Throws
/// std::invalid_argument (from core/metrics) when it cannot be computed.
double scoreTrajectory(const Trajectory& gt, const Trajectory& est, const ObjectiveOptions& opt);

/// Runs `p` with VO seed `seed` on one cached sequence (from the cache when compatible() and
/// opt.use_cache, else a full re-run) and scores it. Never throws: a failure gives +inf and
/// the reason. Deterministic.
RunScore scoreRun(const SequenceCache& cache, const VoParams& p, uint64_t seed, const ObjectiveOptions& opt);

/// Outcome of one candidate.
struct ObjectiveResult {
  double fitness = kInf;             ///< mean over sequences x seeds, metres; +inf on failure
  std::vector<double> per_run;       ///< [sequence * seeds + seed], metres (+inf for a failed run)
  std::string error;                 ///< first failure, naming sequence and seed
  int tracked = 0, failed = 0;       ///< frames over all runs
  bool cached = false;               ///< evaluated from the cache (else full re-run)
};

/// Scores VO parameter sets on one or more cached sequences. Thread-safe (const evaluate).
class VoObjective {
 public:
  VoObjective(std::vector<std::shared_ptr<const SequenceCache>> caches, ObjectiveOptions opt);
  ObjectiveResult evaluate(const VoParams& p) const;
  /// Error of one VO trajectory against a ground truth under this objective's metric. Throws
  /// std::invalid_argument (from core/metrics) when it cannot be computed.
  double score(const Trajectory& gt, const Trajectory& est) const;
  /// Fitness of `p` for each of `seeds` (mean over sequences), in seed order.
  std::vector<double> seedSpread(const VoParams& p, const std::vector<uint64_t>& seeds) const;
  const ObjectiveOptions& options() const { return opt_; }
  const std::vector<std::shared_ptr<const SequenceCache>>& caches() const { return caches_; }

 private:
  std::vector<std::shared_ptr<const SequenceCache>> caches_;
  ObjectiveOptions opt_;
};

/// The VO objective as a function of normalised coordinates: x -> space.apply(base, x) ->
/// evaluate. Throws std::runtime_error with the failure reason for a failed candidate (so that
/// PoolObjective records it and scores +inf).
PoolObjective::Fn makeVoFitness(const VoObjective& objective, const SearchSpace& space, const VoParams& base);

/// Mean, standard deviation (n - 1), min, max of finite values; n counts them.
struct Spread {
  double mean = 0, sd = 0, min = 0, max = 0;
  int n = 0, failed = 0;
};
Spread spreadOf(const std::vector<double>& v);

}  // namespace rgbdvo
