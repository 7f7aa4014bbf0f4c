/// What the tuner's optimizers (PSO, ecological EA, random search) share: the batch objective,
/// budgets, seeding, the per-iteration callback and the result.
///
/// Every optimizer works in normalised coordinates x in [0, 1]^n (tuner/search_space.hpp maps
/// them to parameter values). All random numbers are drawn on the calling thread from one
/// seeded std::mt19937_64, and a batch's results are indexed by candidate, so the result does
/// not depend on the thread count or on the order in which candidates complete, provided the
/// objective itself is deterministic (the VO objective is: fixed VO seeds, common random
/// numbers). A time budget is the one exception: where it cuts a run depends on the machine.
#pragma once

#include "rgbdvo/tuner/thread_pool.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <functional>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace rgbdvo {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// One evaluated (or skipped) candidate.
struct Evaluation {
  Eigen::VectorXd x;       ///< normalised coordinates
  double fitness = kInf;   ///< lower is better; +inf for a failed or skipped candidate
  double seconds = 0;      ///< wall time of the evaluation
  bool evaluated = false;  ///< false: skipped (deadline passed before it started) or reused (see Seed)
  bool reused = false;     ///< fitness given by the caller (Seed::fitness), not computed
  std::string error;       ///< why it failed ("" when fitness is finite or it was skipped)
  std::vector<double> parts;  ///< components of the fitness when the objective has them (dataset: per sequence)
  int iteration = 0;       ///< 0 = initial population
  int index = 0;           ///< particle / individual id within the run
};

/// When an optimization must stop at the latest. 0 = no limit.
struct Budget {
  int max_evaluations = 0;  ///< candidates evaluated (reused seeds do not count)
  double max_seconds = 0;   ///< wall time from the start of optimize(); candidates not started by then are skipped
};

/// A clock point after which no new candidate is started.
struct Deadline {
  std::optional<std::chrono::steady_clock::time_point> at;
  bool passed() const { return at && std::chrono::steady_clock::now() >= *at; }
};

/// Evaluates a batch of candidates. Implementations must not throw: a candidate that fails
/// gets fitness +inf and an error text. Results are in the order of `xs`.
class BatchObjective {
 public:
  virtual ~BatchObjective() = default;
  virtual std::vector<Evaluation> evaluate(const std::vector<Eigen::VectorXd>& xs, const Deadline& deadline) = 0;
};

/// A thread-safe scalar objective f(x) (may throw: the candidate then scores +inf and the
/// message is kept), run over a batch in parallel on a ThreadPool (or inline when pool is null).
/// evaluate() blocks until the batch is done: do not call it from a task of the same pool.
class PoolObjective : public BatchObjective {
 public:
  using Fn = std::function<double(const Eigen::VectorXd& x)>;
  PoolObjective(Fn fn, ThreadPool* pool) : fn_(std::move(fn)), pool_(pool) {}
  std::vector<Evaluation> evaluate(const std::vector<Eigen::VectorXd>& xs, const Deadline& deadline) override;

 private:
  Fn fn_;
  ThreadPool* pool_;
};

/// A starting point given by the caller (on-line tuning: particle 0 = the off-line best, the next ones
/// the bests of earlier jobs). With `fitness` set, the point is not evaluated again: that value is used.
struct Seed {
  Eigen::VectorXd x;
  std::optional<double> fitness;
};

enum class StopReason {
  kTarget,       ///< best fitness <= target
  kStall,        ///< no improvement for `stall_iterations` iterations
  kIterations,   ///< iteration limit reached
  kEvaluations,  ///< evaluation budget used up
  kTime,         ///< time budget used up
  kCallback,     ///< the per-iteration callback asked to stop
  kNoProgress,   ///< the optimizer could not produce a new candidate (e.g. EA population died out)
};
const char* toString(StopReason r);

/// Snapshot handed to the per-iteration callback after every iteration (0 = initial population).
struct IterationInfo {
  int iteration = 0;
  int evaluations = 0;         ///< total so far
  double best_fitness = kInf;
  Eigen::VectorXd best_x;
  double elapsed_s = 0;
  const std::vector<Evaluation>* batch = nullptr;        ///< candidates of this iteration
  const std::vector<Eigen::VectorXd>* population = nullptr;  ///< current positions / individuals
  int population_size = 0;
};
/// Return false to stop the run (StopReason::kCallback).
using IterationCallback = std::function<bool(const IterationInfo&)>;

/// Options every optimizer understands.
struct CommonOptions {
  int max_iterations = 20;     ///< iterations after the initial population (paper: 20)
  double target_fitness = -kInf;  ///< stop once best <= target
  int stall_iterations = 5;    ///< stop after this many iterations without improvement (0 = never)
  double min_improvement = 0;  ///< an iteration improves when best drops by more than this
  Budget budget;
  uint64_t seed = 1;
  std::vector<Seed> seeds;     ///< initial points (first particles / individuals), rest random
  IterationCallback on_iteration;
};

struct OptimResult {
  Eigen::VectorXd best_x;
  double best_fitness = kInf;
  int iterations = 0;          ///< completed iterations after the initial population
  int evaluations = 0;
  StopReason stop = StopReason::kIterations;
  std::vector<double> best_per_iteration;  ///< index 0 = after the initial population
  std::vector<int> evaluations_per_iteration;  ///< cumulative, same indexing
  std::vector<Evaluation> history;         ///< every candidate in evaluation order
  int max_population = 0;      ///< largest population held at any time (EA; PSO: particles)
  double elapsed_s = 0;
};

/// Bookkeeping shared by the optimizers: budget, best-so-far, stall counter, history.
class RunTracker {
 public:
  RunTracker(const CommonOptions& opt, int dims);
  /// How many of `wanted` candidates the evaluation budget still allows.
  int allowance(int wanted) const;
  Deadline deadline() const { return deadline_; }
  /// Records a batch (sets iteration/index fields are the caller's) and updates the best.
  void record(std::vector<Evaluation>& batch);
  /// Ends an iteration: updates stall counting, calls the callback; returns the stop reason, if any.
  std::optional<StopReason> endIteration(int iteration, const std::vector<Eigen::VectorXd>& population);
  OptimResult finish(StopReason why);
  double best() const { return result_.best_fitness; }
  const Eigen::VectorXd& bestX() const { return result_.best_x; }
  void notePopulation(int n) { result_.max_population = std::max(result_.max_population, n); }
  double elapsed() const;

 private:
  const CommonOptions& opt_;
  std::chrono::steady_clock::time_point t0_;
  Deadline deadline_;
  OptimResult result_;
  double best_at_last_improvement_ = kInf;
  int stall_ = 0;
  std::vector<Evaluation> last_batch_;
};

/// Uniform random point in [0, 1]^n.
Eigen::VectorXd randomPoint(int dims, std::mt19937_64& rng);

/// Evaluates `seeds` (those without a known fitness) plus `n_random` random points: the first
/// batch of every optimizer. Returns the batch in particle order.
std::vector<Evaluation> initialBatch(int dims, int total, const std::vector<Seed>& seeds, std::mt19937_64& rng,
                                     BatchObjective& objective, RunTracker& tracker);

}  // namespace rgbdvo
