// bench_tuner: figures of the off-line tuner (cost per candidate, cache, optimizers).
//
//   build/bin/bench_tuner speedup [--data DIR] [--reps N]
//       cost of one candidate evaluation, cached vs full re-run (Odometry::process), on
//       tum_fr1_xyz at several theta; ratio per repetition, median and spread.
//   build/bin/bench_tuner ate --params FILE [--data DIR] [--seeds N]
//       ATE / RPE of FILE against manual, OP1, OP2 on tum_fr1_xyz and tum_fr1_rpy over N VO seeds.
//   build/bin/bench_tuner compare [--data DIR] [--budget N] [--threads T] [--seed S] [--out DIR]
//       PSO, EA, random search (and pagmo's PSO / CMA-ES when built with pagmo) on the 5-D ATE
//       objective of tum_fr1_xyz under the same evaluation budget: best fitness against
//       evaluations, as a table and OUT/compare.csv (plot: tools/plot_tuning.py --compare OUT).
// The 5-D PSO wall time is measured with `rgbdvo tune` itself (see tuner/README.md).
#include "core/metrics.hpp"
#include "tools/app/cli.hpp"
#include "config/config.hpp"
#include "tuner/eval_cache.hpp"
#include "tuner/objective.hpp"
#include "tuner/tuning.hpp"

#ifdef RGBDVO_HAVE_PAGMO
#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/cmaes.hpp>
#include <pagmo/algorithms/pso_gen.hpp>
#include <pagmo/batch_evaluators/thread_bfe.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#endif

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}

std::string dataDir(const cli::Args& a) {
  if (a.has("data")) return a.get("data");
  // The shared data beside the source tree (config/ is in the source tree).
  return (fs::path(configDir()) / ".." / ".." / "shared" / "data").lexically_normal().string();
}

int speedup(const cli::Args& a) {
  const int reps = static_cast<int>(a.getInt("reps", 3));
  const std::string dir = dataDir(a) + "/tum_fr1_xyz";
  cv::setNumThreads(1);
  auto seq = std::make_shared<const Sequence>(loadTumSequence(dir));
  std::printf("bench_tuner speedup: %s, %zu frames, one thread (cv::setNumThreads(1)), %d repetitions\n", dir.c_str(),
              seq->frames.size(), reps);
  auto t0 = Clock::now();
  SequenceCache cache(seq, namedParams("op2"), kTuneTauLo);
  const double build_s = since(t0);
  const auto st = cache.stats();
  std::printf("cache build (one-off): %.2f s (detection %.2f s, %d tables %.2f s), %d keypoints, %.1f MB\n", build_s,
              st.detect_s, st.tables, st.tables_s, st.keypoints_total, st.bytes / 1e6);
  std::vector<std::pair<std::string, VoParams>> thetas;
  for (const char* n : {"manual", "op1", "op2"}) thetas.emplace_back(n, namedParams(n));
  VoParams low = namedParams("op2");
  low.tau_a = 3e-4;  // many keypoints: the expensive end of the box
  thetas.emplace_back("op2@tau3e-4", low);
  std::printf("%-12s %10s %10s %8s   (seconds per candidate, median of %d)\n", "theta", "full_s", "cached_s", "ratio", reps);
  std::vector<double> all_ratios;
  for (const auto& [name, p] : thetas) {
    std::vector<double> full, fast, ratio;
    for (int r = 0; r < reps; ++r) {
      // Interleaved so that machine load affects both alike; the ratio is taken per repetition.
      auto t = Clock::now();
      const VoRun f = runFull(*seq, p);
      full.push_back(since(t));
      t = Clock::now();
      const int inner = 5;
      for (int k = 0; k < inner; ++k) cache.run(p);
      fast.push_back(since(t) / inner);
      ratio.push_back(full.back() / fast.back());
      all_ratios.push_back(ratio.back());
      (void)f;
    }
    std::printf("%-12s %10.3f %10.4f %8.1f   ratio min %.1f max %.1f\n", name.c_str(), median(full), median(fast),
                median(ratio), *std::min_element(ratio.begin(), ratio.end()), *std::max_element(ratio.begin(), ratio.end()));
  }
  std::printf("speedup over all: median %.1fx, min %.1fx, max %.1fx (target >= 20x)\n", median(all_ratios),
              *std::min_element(all_ratios.begin(), all_ratios.end()), *std::max_element(all_ratios.begin(), all_ratios.end()));
  return 0;
}

int ate(const cli::Args& a) {
  const int n = static_cast<int>(a.getInt("seeds", 8));
  const std::string file = a.require("params");
  const VoParams tuned = loadParamsFile(file, namedParams("op2"));
  cv::setNumThreads(1);
  ThreadPool pool(static_cast<int>(a.getInt("threads", 2)), 8);
  std::printf("bench_tuner ate: %s against the paper's sets, VO seeds 1..%d (mean, sd, min, max in metres)\n", file.c_str(), n);
  for (const char* name : {"tum_fr1_xyz", "tum_fr1_rpy"}) {
    auto seq = std::make_shared<const Sequence>(loadTumSequence(dataDir(a) + "/" + name));
    auto cache = std::make_shared<const SequenceCache>(seq, tuned, std::min(kTuneTauLo, tuned.tau_a), &pool);
    for (Metric m : {Metric::kAte, Metric::kRpe}) {
      ObjectiveOptions o;
      o.metric = m;
      VoObjective obj({cache}, o);
      std::printf("%s %s\n", name, m == Metric::kAte ? "ATE RMSE" : "RPE(1 s) trans RMSE");
      std::vector<std::pair<std::string, VoParams>> sets{{"tuned", tuned}};
      for (const char* s : {"manual", "op1", "op2"}) sets.emplace_back(s, namedParams(s));
      for (const auto& set : sets) {
        const VoParams p = set.second;
        PoolObjective per_seed(
            [&](const Eigen::VectorXd& x) {
              ObjectiveOptions q = o;
              q.vo_seeds = {static_cast<uint64_t>(x[0])};
              return VoObjective({cache}, q).evaluate(p).fitness;
            },
            &pool);
        std::vector<Eigen::VectorXd> xs;
        for (int s = 1; s <= n; ++s) xs.push_back(Eigen::VectorXd::Constant(1, s));
        std::vector<double> v;
        for (const auto& e : per_seed.evaluate(xs, Deadline{})) v.push_back(e.fitness);
        const Spread sp = spreadOf(v);
        std::printf("  %-7s mean %.4f  sd %.4f  min %.4f  max %.4f  (n %d, failed %d)\n", set.first.c_str(), sp.mean, sp.sd,
                    sp.min, sp.max, sp.n, sp.failed);
      }
    }
  }
  return 0;
}

struct Curve {
  std::string name;
  std::vector<std::pair<int, double>> best;  // (evaluations, best so far)
  double wall_s = 0;
};

#ifdef RGBDVO_HAVE_PAGMO
// pagmo's view of the objective: records best-so-far against its own evaluation count.
struct PagmoProblem {
  const PoolObjective::Fn* fn = nullptr;
  int dims = 5;
  std::shared_ptr<std::mutex> mu = std::make_shared<std::mutex>();
  std::shared_ptr<std::vector<double>> log = std::make_shared<std::vector<double>>();
  pagmo::vector_double fitness(const pagmo::vector_double& x) const {
    Eigen::VectorXd e(dims);
    for (int d = 0; d < dims; ++d) e[d] = x[d];
    double f = 1e3;  // pagmo needs finite values; a failed candidate gets a large one
    try {
      f = (*fn)(e);
    } catch (const std::exception&) {
    }
    std::lock_guard<std::mutex> lk(*mu);
    log->push_back(f);
    return {f};
  }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    return {pagmo::vector_double(dims, 0.0), pagmo::vector_double(dims, 1.0)};
  }
  pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::constant; }
};

Curve runPagmo(const std::string& which, const PoolObjective::Fn& fn, int budget, unsigned seed) {
  PagmoProblem pp;
  pp.fn = &fn;
  const int pop_size = 40, gens = std::max(1, budget / pop_size - 1);
  auto t0 = Clock::now();
  pagmo::problem prob{pp};
  pagmo::population pop{prob, static_cast<pagmo::population::size_type>(pop_size), seed};
  if (which == "pagmo_pso_gen") {
    pagmo::pso_gen alg(gens, 0.7298, 2.05, 2.05, 0.5, 5u, 2u, 4u, false, seed);
    alg.set_bfe(pagmo::bfe{pagmo::thread_bfe{}});
    pop = pagmo::algorithm{alg}.evolve(pop);
  } else {
    pagmo::cmaes alg(gens, -1, -1, -1, -1, 0.3, 1e-12, 1e-12, false, true, seed);
    pop = pagmo::algorithm{alg}.evolve(pop);
  }
  Curve c;
  c.name = which;
  c.wall_s = since(t0);
  const auto& log = *prob.extract<PagmoProblem>()->log;
  double best = kInf;
  for (size_t i = 0; i < log.size() && static_cast<int>(i) < budget; ++i) {
    best = std::min(best, log[i]);
    if ((i + 1) % pop_size == 0 || static_cast<int>(i + 1) == budget) c.best.emplace_back(static_cast<int>(i + 1), best);
  }
  return c;
}
#endif

int compare(const cli::Args& a) {
  const int budget = static_cast<int>(a.getInt("budget", 400));
  const int threads = static_cast<int>(a.getInt("threads", 2));
  const uint64_t seed = static_cast<uint64_t>(a.getInt("seed", 1));
  const fs::path out = a.get("out", "out/bench_tuner_compare");
  fs::create_directories(out);
  cv::setNumThreads(1);
  ThreadPool pool(threads, 2 * threads);
  auto seq = std::make_shared<const Sequence>(loadTumSequence(dataDir(a) + "/tum_fr1_xyz"));
  const VoParams base = namedParams("op2");
  auto cache = std::make_shared<const SequenceCache>(seq, base, kTuneTauLo, &pool);
  VoObjective obj({cache}, ObjectiveOptions{});
  const SearchSpace space = tuningSpace("all");
  const PoolObjective::Fn fn = makeVoFitness(obj, space, base);
  std::printf("bench_tuner compare: 5-D ATE on tum_fr1_xyz (VO seed 1), budget %d evaluations, %d threads, seed %llu\n",
              budget, threads, static_cast<unsigned long long>(seed));
  std::vector<Curve> curves;
  for (const std::string m : {"pso", "ea", "random"}) {
    PoolObjective batch(fn, &pool);
    CommonOptions c;
    c.seed = seed;
    c.max_iterations = 100000;
    c.stall_iterations = 0;  // equal budgets: no early stop
    c.budget.max_evaluations = budget;
    auto t0 = Clock::now();
    OptimResult r = runMethod(m, space.dims(), batch, c, 40);
    Curve cv;
    cv.name = m;
    cv.wall_s = since(t0);
    for (size_t i = 0; i < r.best_per_iteration.size(); ++i)
      cv.best.emplace_back(r.evaluations_per_iteration[i], r.best_per_iteration[i]);
    curves.push_back(cv);
    std::fprintf(stderr, "  %s done: best %.5f after %d evaluations, %.1f s\n", m.c_str(), r.best_fitness, r.evaluations, cv.wall_s);
  }
#ifdef RGBDVO_HAVE_PAGMO
  for (const std::string m : {"pagmo_pso_gen", "pagmo_cmaes"}) {
    curves.push_back(runPagmo(m, fn, budget, static_cast<unsigned>(seed)));
    std::fprintf(stderr, "  %s done: best %.5f, %.1f s\n", m.c_str(), curves.back().best.back().second, curves.back().wall_s);
  }
#else
  std::printf("(built without pagmo: no library optimizer rows; apt-get install libpagmo-dev and reconfigure)\n");
#endif
  // Table: best fitness at fixed evaluation counts.
  std::vector<int> marks;
  for (int e = 40; e < budget; e *= 2) marks.push_back(e);
  marks.push_back(budget);
  std::printf("%-14s", "evaluations");
  for (int e : marks) std::printf(" %9d", e);
  std::printf(" %9s\n", "wall_s");
  std::ofstream csv(out / "compare.csv");
  csv << "method,evaluations,best_fitness\n";
  for (const auto& c : curves) {
    std::printf("%-14s", c.name.c_str());
    for (int e : marks) {
      double b = kInf;
      for (const auto& [n, f] : c.best)
        if (n <= e) b = f;
      std::printf(" %9.5f", b);
    }
    std::printf(" %9.1f\n", c.wall_s);
    for (const auto& [n, f] : c.best) csv << c.name << "," << n << "," << f << "\n";
  }
  std::printf("best ATE RMSE [m] reached within that many evaluations; CSV: %s\n", (out / "compare.csv").string().c_str());
  return 0;
}


// Where a keyframe-method candidate spends its time: one full replay (Odometry::process on the
// frames in memory) against the per-frame pieces it repeats: grey conversion, the optical-flow
// pyramid and AKAZE at tau_A.
int kfcost(const cli::Args& a) {
  const int reps = static_cast<int>(a.getInt("reps", 3));
  const std::string dir = dataDir(a) + "/tum_fr1_xyz";
  cv::setNumThreads(1);
  auto seq = std::make_shared<const Sequence>(loadTumSequence(dir));
  const VoParams p = namedParams("keyframe");
  std::vector<double> full, grey, pyr, akaze;
  for (int r = 0; r < reps; ++r) {
    const double c0 = threadCpuMs();
    const VoRun run = runFull(*seq, p);
    full.push_back(1e-3 * (threadCpuMs() - c0));
    auto t0 = Clock::now();
    double g = 0, y = 0, k = 0;
    for (const Frame& f : seq->frames) {
      if (f.rgb.empty()) continue;
      t0 = Clock::now();
      (void)run;
      cv::Mat gr;
      cv::cvtColor(f.rgb, gr, cv::COLOR_BGR2GRAY);
      g += since(t0);
      t0 = Clock::now();
      std::vector<cv::Mat> pyramid;
      cv::buildOpticalFlowPyramid(gr, pyramid, cv::Size(p.flow_window_px, p.flow_window_px), p.flow_levels);
      y += since(t0);
      t0 = Clock::now();
      extractFeatures(f, seq->cam, p);
      k += since(t0);
    }
    grey.push_back(g);
    pyr.push_back(y);
    akaze.push_back(k);
  }
  std::printf("bench_tuner kfcost: %s, %zu frames, keyframe set, one thread, median of %d\n", dir.c_str(), seq->frames.size(), reps);
  std::printf("full replay %.3f s CPU; per frame (wall), summed over all frames: grey %.3f s, flow pyramid %.3f s, AKAZE at tau_a %.3f s\n",
              median(full), median(grey), median(pyr), median(akaze));
  return 0;
}

// Seconds per keyframe-method candidate, old vs new, in one process: each candidate replayed
// with its own AKAZE (what every candidate paid before the detection memo, and what --no-cache
// still does) and through the sequence's DetectionMemo (frames detected once at kTuneTauLo,
// shared). The memo's one-off detections are timed apart. Thread CPU time, one thread.
int kfmemo(const cli::Args& a) {
  const std::string dir = dataDir(a) + "/tum_fr1_xyz";
  cv::setNumThreads(1);
  auto seq = std::make_shared<const Sequence>(loadTumSequence(dir));
  const VoParams base = namedParams("keyframe");
  // The default set and variants across the keyframe box: tau_a and kf_min_inliers moved.
  std::vector<VoParams> cands;
  for (double tau : {base.tau_a, 0.5 * base.tau_a, 2.0 * base.tau_a})
    for (int kmi : {base.kf_min_inliers, 2 * base.kf_min_inliers}) {
      VoParams p = base;
      p.tau_a = tau;
      p.kf_min_inliers = kmi;
      cands.push_back(p);
    }
  ObjectiveOptions oo;
  const double tau_lo = std::min(kTuneTauLo, 0.5 * base.tau_a);
  const DetectionMemo memo_obj(seq, base, tau_lo);
  const DetectionMemo* memo = &memo_obj;
  double old_s = 0, new_s = 0, warm_s = 0, max_dev = 0;
  std::printf("bench_tuner kfmemo: %s, %zu frames, %zu candidates, memo at tau_lo %g, one thread, thread CPU\n", dir.c_str(),
              seq->frames.size(), cands.size(), tau_lo);
  for (size_t k = 0; k < cands.size(); ++k) {
    double c0 = threadCpuMs();
    const VoRun r_old = replayRun(*seq, cands[k]);
    const double t_old = 1e-3 * (threadCpuMs() - c0);
    ReplayOptions ro;
    ro.memo = memo;
    const int before = memo->detected();
    c0 = threadCpuMs();
    const VoRun r_new = replayRun(*seq, cands[k], false, nullptr, ro);
    const double t_new = 1e-3 * (threadCpuMs() - c0);
    // A run that detected new frames paid the one-off work: counted apart, re-timed warm.
    double t_warm = t_new;
    if (memo->detected() > before) {
      c0 = threadCpuMs();
      replayRun(*seq, cands[k], false, nullptr, ro);
      t_warm = 1e-3 * (threadCpuMs() - c0);
      warm_s += t_new - t_warm;
    }
    const double e_old = scoreTrajectory(seq->gt, r_old.est, oo), e_new = scoreTrajectory(seq->gt, r_new.est, oo);
    max_dev = std::max(max_dev, std::abs(e_new - e_old) / e_old);
    old_s += t_old;
    new_s += t_warm;
    std::printf("  tau_a %.6g kf_min_inliers %d: own AKAZE %.3f s ATE %.5f m | memo %.3f s ATE %.5f m\n", cands[k].tau_a,
                cands[k].kf_min_inliers, t_old, e_old, t_warm, e_new);
  }
  const double n = static_cast<double>(cands.size());
  std::printf("per candidate: own AKAZE %.3f s, memo %.3f s (%.2fx); memo's one-off detections %.3f s; largest ATE change %.1f%%\n",
              old_s / n, new_s / n, old_s / std::max(1e-9, new_s), warm_s, 100.0 * max_dev);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || cli::wantsHelp(args)) {
    std::cerr << "usage: bench_tuner speedup|ate|compare|kfcost|kfmemo [--data DIR] [--reps N] [--params FILE] [--seeds N] "
                 "[--budget N] [--threads T] [--seed S] [--out DIR]\n";
    return args.empty() ? 2 : 0;
  }
  const std::string mode = args[0];
  args.erase(args.begin());
  try {
    cli::Args a(args, {}, {"data", "reps", "params", "seeds", "budget", "threads", "seed", "out"});
    if (mode == "speedup") return speedup(a);
    if (mode == "ate") return ate(a);
    if (mode == "compare") return compare(a);
    if (mode == "kfcost") return kfcost(a);
    if (mode == "kfmemo") return kfmemo(a);
    std::cerr << "bench_tuner: unknown mode '" << mode << "' (speedup, ate, compare, kfcost, kfmemo)\n";
    return 2;
  } catch (const cli::UsageError& e) {
    std::cerr << "bench_tuner: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bench_tuner: error: " << e.what() << "\n";
    return 1;
  }
}
