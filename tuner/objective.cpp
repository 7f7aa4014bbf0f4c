#include "tuner/objective.hpp"

#include "core/metrics.hpp"

#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

const char* toString(Metric m) { return m == Metric::kAte ? "ate" : "rpe"; }

Metric parseMetric(const std::string& s) {
  if (s == "ate") return Metric::kAte;
  if (s == "rpe") return Metric::kRpe;
  throw std::invalid_argument("objective '" + s + "': expected ate or rpe");
}

VoObjective::VoObjective(std::vector<std::shared_ptr<const SequenceCache>> caches, ObjectiveOptions opt)
    : caches_(std::move(caches)), opt_(std::move(opt)) {
  if (caches_.empty()) throw std::invalid_argument("objective: no sequences");
  if (opt_.vo_seeds.empty()) throw std::invalid_argument("objective: no VO seeds");
  for (const auto& c : caches_)
    if (c->sequence().gt.empty())
      throw std::invalid_argument("objective: sequence " + c->sequence().dir + " has no groundtruth.txt");
}

double scoreTrajectory(const Trajectory& gt, const Trajectory& est, const ObjectiveOptions& opt) {
  if (opt.metric == Metric::kAte) return computeAte(gt, est, opt.max_dt_s).rmse_m;
  if (opt.rpe_delta_frames > 0)
    return computeRpeFrames(gt, est, opt.rpe_delta_frames, opt.max_dt_s, /*all_pairs=*/true).trans_rmse_m;
  return computeRpeSeconds(gt, est, opt.rpe_delta_s, opt.max_dt_s).trans_rmse_m;
}

RunScore scoreRun(const SequenceCache& cache, const VoParams& p, uint64_t seed, const ObjectiveOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  RunScore out;
  out.evaluated = true;
  const Sequence& seq = cache.sequence();
  const FrameCosts& costs = opt.budget.costs;
  double budget_ms = 0;
  if (opt.budget.enabled && costs.valid()) budget_ms = opt.budget.budget_ms > 0 ? opt.budget.budget_ms : frameIntervalMs(seq);
  try {
    VoParams q = p;
    q.seed = seed;
    const bool replay = opt.replay_keyframe && p.vo_method() == VoMethod::kKeyframe && seq.images;
    out.cached = replay || (opt.use_cache && cache.hasFeatures() && cache.compatible(p));
    ReplayCounts counts;
    VoRun run;
    if (replay) {
      ReplayOptions ro;
      if (costs.valid()) ro.costs = &costs;
      // AKAZE once per frame for all candidates (DetectionMemo); --no-cache detects afresh.
      if (opt.use_cache) ro.memo = cache.detectionMemo();
      if (budget_ms > 0 && opt.budget.mode == BudgetMode::kInfeasible) {
        ro.stop_above_ms = budget_ms;
      }
      run = replayRun(seq, q, false, &counts, ro);
    } else {
      run = out.cached ? cache.run(q) : runFull(seq, q);
      counts.keyframe_method = false;
      counts.frames = static_cast<int>(run.est.size());
    }
    if (costs.valid()) out.frame_ms = replay ? counts.peak_ms : modelFrameTime(counts, costs).frame_ms();
    out.tracked = run.tracked;
    out.failed = run.failed;
    if (counts.stopped) {
      std::ostringstream os;
      os.precision(4);
      os << "modelled frame time over the budget " << budget_ms << " ms (stopped at frame " << counts.frames << ")";
      throw std::runtime_error(os.str());
    }
    out.value = scoreTrajectory(seq.gt, run.est, opt);
    if (!std::isfinite(out.value)) throw std::runtime_error("metric is not finite");
    out.error_m = out.value;
    if (budget_ms > 0 && out.frame_ms > budget_ms) {
      std::ostringstream os;
      os.precision(4);
      os << "modelled frame time " << out.frame_ms << " ms over the budget " << budget_ms << " ms";
      if (opt.budget.mode == BudgetMode::kInfeasible) throw std::runtime_error(os.str());
      out.value *= 1.0 + opt.budget.penalty_weight * (out.frame_ms / budget_ms - 1.0);
    }
  } catch (const std::exception& e) {
    out.value = kInf;
    out.error = seq.name + " (VO seed " + std::to_string(seed) + "): " + e.what();
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

double VoObjective::score(const Trajectory& gt, const Trajectory& est) const { return scoreTrajectory(gt, est, opt_); }

ObjectiveResult VoObjective::evaluate(const VoParams& p) const {
  ObjectiveResult out;
  out.cached = opt_.use_cache;
  double sum = 0;
  bool failed = false;
  for (const auto& cache : caches_) {
    for (uint64_t seed : opt_.vo_seeds) {
      const RunScore r = scoreRun(*cache, p, seed, opt_);
      if (!r.cached) out.cached = false;
      out.tracked += r.tracked;
      out.failed += r.failed;
      if (!std::isfinite(r.value)) {
        failed = true;
        if (out.error.empty()) out.error = r.error;
      }
      out.per_run.push_back(r.value);
      sum += r.value;
    }
  }
  out.fitness = failed ? kInf : sum / static_cast<double>(out.per_run.size());
  return out;
}

std::vector<double> VoObjective::seedSpread(const VoParams& p, const std::vector<uint64_t>& seeds) const {
  ObjectiveOptions o = opt_;
  std::vector<double> out;
  for (uint64_t s : seeds) {
    o.vo_seeds = {s};
    out.push_back(VoObjective(caches_, o).evaluate(p).fitness);
  }
  return out;
}

PoolObjective::Fn makeVoFitness(const VoObjective& objective, const SearchSpace& space, const VoParams& base) {
  return [&objective, space, base](const Eigen::VectorXd& x) {
    const ObjectiveResult r = objective.evaluate(space.apply(base, x));
    if (!std::isfinite(r.fitness)) throw std::runtime_error(r.error.empty() ? "fitness not finite" : r.error);
    return r.fitness;
  };
}

Spread spreadOf(const std::vector<double>& v) {
  Spread s;
  double sum = 0;
  for (double x : v) {
    if (!std::isfinite(x)) {
      ++s.failed;
      continue;
    }
    if (s.n == 0 || x < s.min) s.min = x;
    if (s.n == 0 || x > s.max) s.max = x;
    sum += x;
    ++s.n;
  }
  if (s.n == 0) return s;
  s.mean = sum / s.n;
  double ss = 0;
  for (double x : v)
    if (std::isfinite(x)) ss += (x - s.mean) * (x - s.mean);
  s.sd = s.n > 1 ? std::sqrt(ss / (s.n - 1)) : 0.0;
  return s;
}

}  // namespace rgbdvo
