#include "tuner/optimizer.hpp"

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <stdexcept>

namespace rgbdvo {

const char* toString(StopReason r) {
  switch (r) {
    case StopReason::kTarget: return "target fitness reached";
    case StopReason::kStall: return "no improvement";
    case StopReason::kIterations: return "iteration limit";
    case StopReason::kEvaluations: return "evaluation budget";
    case StopReason::kTime: return "time budget";
    case StopReason::kCallback: return "stopped by callback";
    case StopReason::kNoProgress: return "no new candidates";
  }
  return "?";
}

namespace {

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Runs one candidate; never throws.
void evaluateOne(const PoolObjective::Fn& fn, const Deadline& deadline, Evaluation& e) {
  if (deadline.passed()) {
    e.evaluated = false;
    e.fitness = kInf;
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  e.evaluated = true;
  try {
    e.fitness = fn(e.x);
    if (std::isnan(e.fitness)) {
      e.fitness = kInf;
      e.error = "objective returned NaN";
    }
  } catch (const std::exception& ex) {
    e.fitness = kInf;
    e.error = ex.what();
  } catch (...) {
    e.fitness = kInf;
    e.error = "unknown exception";
  }
  e.seconds = secondsSince(t0);
}

}  // namespace

std::vector<Evaluation> PoolObjective::evaluate(const std::vector<Eigen::VectorXd>& xs, const Deadline& deadline) {
  std::vector<Evaluation> out(xs.size());
  for (size_t i = 0; i < xs.size(); ++i) out[i].x = xs[i];
  if (!pool_ || pool_->threads() <= 1 || xs.size() <= 1) {
    for (auto& e : out) evaluateOne(fn_, deadline, e);
    return out;
  }
  // Each task writes only its own slot; completion order therefore does not matter.
  struct Latch {
    std::mutex mu;
    std::condition_variable cv;
    size_t left;
  };
  auto latch = std::make_shared<Latch>();
  latch->left = xs.size();
  auto done = [latch] {
    std::lock_guard<std::mutex> lk(latch->mu);
    if (--latch->left == 0) latch->cv.notify_all();
  };
  for (size_t i = 0; i < out.size(); ++i) {
    Evaluation* e = &out[i];
    const bool queued = pool_->submit(
        [this, e, deadline, done] {
          evaluateOne(fn_, deadline, *e);
          done();
        },
        [e, done] {
          e->evaluated = false;
          e->error = "cancelled (pool shut down)";
          done();
        });
    if (!queued) {
      e->evaluated = false;
      e->error = "not run: the thread pool is not running";
      done();
    }
  }
  std::unique_lock<std::mutex> lk(latch->mu);
  latch->cv.wait(lk, [&] { return latch->left == 0; });
  return out;
}

RunTracker::RunTracker(const CommonOptions& opt, int dims) : opt_(opt), t0_(std::chrono::steady_clock::now()) {
  if (dims < 1) throw std::invalid_argument("optimizer: dims = " + std::to_string(dims) + ": must be >= 1");
  if (opt.max_iterations < 0) throw std::invalid_argument("optimizer: max_iterations must be >= 0");
  for (const auto& s : opt.seeds)
    if (s.x.size() != dims)
      throw std::invalid_argument("optimizer: a seed has " + std::to_string(s.x.size()) + " dims, expected " +
                                  std::to_string(dims));
  if (opt.budget.max_seconds > 0)
    deadline_.at = t0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             std::chrono::duration<double>(opt.budget.max_seconds));
  result_.best_x = Eigen::VectorXd::Constant(dims, 0.5);
}

int RunTracker::allowance(int wanted) const {
  if (opt_.budget.max_evaluations <= 0) return wanted;
  return std::max(0, std::min(wanted, opt_.budget.max_evaluations - result_.evaluations));
}

double RunTracker::elapsed() const { return secondsSince(t0_); }

void RunTracker::record(std::vector<Evaluation>& batch) {
  for (auto& e : batch) {
    if (e.evaluated) ++result_.evaluations;
    if ((e.evaluated || e.reused) && e.fitness < result_.best_fitness) {
      result_.best_fitness = e.fitness;
      result_.best_x = e.x;
    }
    result_.history.push_back(e);
  }
  last_batch_.insert(last_batch_.end(), batch.begin(), batch.end());
}

std::optional<StopReason> RunTracker::endIteration(int iteration, const std::vector<Eigen::VectorXd>& population) {
  result_.best_per_iteration.push_back(result_.best_fitness);
  result_.evaluations_per_iteration.push_back(result_.evaluations);
  if (iteration > 0) result_.iterations = iteration;
  // Stall: iterations since the best last dropped by more than min_improvement.
  if (iteration == 0 || result_.best_fitness < best_at_last_improvement_ - opt_.min_improvement) {
    best_at_last_improvement_ = result_.best_fitness;
    stall_ = 0;
  } else {
    ++stall_;
  }
  bool keep_going = true;
  if (opt_.on_iteration) {
    IterationInfo info;
    info.iteration = iteration;
    info.evaluations = result_.evaluations;
    info.best_fitness = result_.best_fitness;
    info.best_x = result_.best_x;
    info.elapsed_s = elapsed();
    info.batch = &last_batch_;
    info.population = &population;
    info.population_size = static_cast<int>(population.size());
    keep_going = opt_.on_iteration(info);
  }
  last_batch_.clear();
  if (result_.best_fitness <= opt_.target_fitness) return StopReason::kTarget;
  if (!keep_going) return StopReason::kCallback;
  if (deadline_.passed()) return StopReason::kTime;
  if (opt_.budget.max_evaluations > 0 && result_.evaluations >= opt_.budget.max_evaluations)
    return StopReason::kEvaluations;
  if (opt_.stall_iterations > 0 && stall_ >= opt_.stall_iterations) return StopReason::kStall;
  if (iteration >= opt_.max_iterations) return StopReason::kIterations;
  return std::nullopt;
}

OptimResult RunTracker::finish(StopReason why) {
  result_.stop = why;
  result_.elapsed_s = elapsed();
  return result_;
}

Eigen::VectorXd randomPoint(int dims, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::VectorXd x(dims);
  for (int d = 0; d < dims; ++d) x[d] = u(rng);
  return x;
}

std::vector<Evaluation> initialBatch(int dims, int total, const std::vector<Seed>& seeds, std::mt19937_64& rng,
                                     BatchObjective& objective, RunTracker& tracker) {
  std::vector<Evaluation> all(total);
  std::vector<Eigen::VectorXd> to_eval;
  std::vector<int> slot;
  // Random points are drawn for every slot past the seeds, whatever the budget, so that the
  // random stream (and thus the run) does not depend on the budget.
  for (int i = 0; i < total; ++i) {
    all[i].index = i;
    all[i].iteration = 0;
    if (i < static_cast<int>(seeds.size())) {
      all[i].x = seeds[i].x.cwiseMax(0.0).cwiseMin(1.0);
      if (seeds[i].fitness) {
        all[i].fitness = *seeds[i].fitness;
        all[i].reused = true;
        continue;
      }
    } else {
      all[i].x = randomPoint(dims, rng);
    }
    to_eval.push_back(all[i].x);
    slot.push_back(i);
  }
  const int allowed = tracker.allowance(static_cast<int>(to_eval.size()));
  to_eval.resize(allowed);
  std::vector<Evaluation> res = objective.evaluate(to_eval, tracker.deadline());
  for (int k = 0; k < allowed; ++k) {
    Evaluation& e = all[slot[k]];
    e.fitness = res[k].fitness;
    e.seconds = res[k].seconds;
    e.evaluated = res[k].evaluated;
    e.error = res[k].error;
    e.parts = res[k].parts;
  }
  tracker.record(all);
  return all;
}

}  // namespace rgbdvo
