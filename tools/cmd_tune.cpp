// rgbdvo tune: off-line parameter search (PSO, ecological EA, random search) against ground truth.
#include "config/config.hpp"
#include "core/text.hpp"
#include "tools/app/cli.hpp"
#include "tuner/eval_cache.hpp"
#include "tuner/objective.hpp"
#include "tuner/tuning.hpp"

#include <opencv2/core.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

// A whole text file, every line written and checked (CheckedLineWriter).
void writeTextFile(const fs::path& path, const std::string& text) {
  CheckedLineWriter w(path.string(), "tuning output");
  std::istringstream is(text);
  for (std::string line; std::getline(is, line);) w.writeLine(line);
  w.close();
}

const char* kHelp = R"(usage: rgbdvo tune --sequence DIR [--sequence DIR ...] --out DIR [options]

Searches the VO parameters that minimise the trajectory error against DIR/groundtruth.txt
(TUM folders). Per sequence, frames are loaded and AKAZE runs once at the lowest tau_A of the
box; every candidate reuses that work (see tuner/README.md).

  --method pso|ea|random   optimizer (default pso: canonical PSO, c1 = c2 = 2, v_max 0.1 normalised)
  --objective ate|rpe      ATE RMSE or translational RPE RMSE over 1 s (default ate)
  --rpe-frames N           RPE over N frames instead of 1 s
  --params all|tau_a       all five theta parameters, or tau_A alone with the RANSAC ones from --base
  --base SET|FILE          manual | op1 | op2 | YAML: fixed parameters and the baseline (default: run's default)
  --threads N              evaluation threads (default 2)
  --seed S                 optimizer seed (default 1)
  --seeds K                VO seeds 1..K every candidate is averaged over (common random numbers, default 1)
  --particles M            swarm size / EA max population / random batch (default 40)
  --iterations I           iteration limit (default 20)
  --stall K                stop after K iterations without improvement (default 5, 0 = never)
  --target F               stop once the best fitness is <= F metres
  --max-evals N            evaluation budget (default none)
  --budget-s T             time budget in seconds (default none)
  --tau-lo X, --tau-hi X   tau_A search box (default 1e-4, 1e-2)
  --camera P|FILE          camera preset or YAML file for every sequence (default: the folder's)
  --report-seeds N         VO seeds for the spread report of winner vs manual/op1/op2 (default 8, 0 = skip)
  --no-cache               full re-run per candidate (slow; for checking the cache)
  --no-plot                do not run tools/plot_tuning.py
  --quiet                  no progress lines

Writes OUT/evaluations.csv (every candidate: iteration, particle, theta, fitness, seconds),
OUT/iterations.csv, OUT/best.yaml (for `rgbdvo run --params OUT/best.yaml`), OUT/summary.txt,
and OUT/best_fitness.png, OUT/particles.png (python3 + matplotlib).
)";

std::string fmt(double v, int prec = 6) {
  std::ostringstream os;
  os << std::setprecision(prec) << v;
  return os.str();
}

std::string csvEscape(std::string s) {
  for (char& c : s)
    if (c == '"' || c == '\n' || c == '\r') c = '\'';
  return "\"" + s + "\"";
}

std::string spreadLine(const std::string& name, const Spread& s) {
  std::ostringstream os;
  os << std::left << std::setw(8) << name << std::right << std::fixed << std::setprecision(4) << "  mean " << s.mean
     << "  sd " << s.sd << "  min " << s.min << "  max " << s.max << "  (n " << s.n;
  if (s.failed) os << ", failed " << s.failed;
  os << ")";
  return os.str();
}

std::string findPlotScript() {
  for (const fs::path& p : {fs::path(configDir()) / ".." / "tools" / "plot_tuning.py", fs::path("tools/plot_tuning.py")})
    if (fs::exists(p)) return fs::canonical(p).string();
  return {};
}

int tuneCommand(const std::vector<std::string>& argv) {
  if (cli::wantsHelp(argv)) {
    std::cout << kHelp;
    return 0;
  }
  cli::Args a(argv, {"no-cache", "no-plot", "quiet"},
              {"method", "objective", "rpe-frames", "params", "base", "threads", "seed", "seeds", "particles",
               "iterations", "stall", "target", "max-evals", "budget-s", "tau-lo", "tau-hi", "camera", "report-seeds",
               "out"},
              {"sequence"});
  if (!a.positional().empty()) throw cli::UsageError("unexpected argument '" + a.positional()[0] + "'");
  const std::vector<std::string> dirs = a.all("sequence");
  if (dirs.empty()) throw cli::UsageError("missing required option --sequence DIR (see --help)");
  const fs::path out = a.require("out");
  const std::string method = a.get("method", "pso");
  if (method != "pso" && method != "ea" && method != "random")
    throw cli::UsageError("--method = '" + method + "': expected pso, ea or random");
  const std::string strategy = a.get("params", "all");
  if (strategy != "all" && strategy != "tau_a") throw cli::UsageError("--params = '" + strategy + "': expected all or tau_a");
  ObjectiveOptions oo;
  try {
    oo.metric = parseMetric(a.get("objective", "ate"));
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(std::string("--objective: ") + e.what());
  }
  oo.rpe_delta_frames = static_cast<int>(a.getInt("rpe-frames", 0, 0, 100000));
  if (oo.rpe_delta_frames < 0) throw cli::UsageError("--rpe-frames must be >= 1");
  const int threads = static_cast<int>(a.getInt("threads", 2, 1, 256));
  if (threads < 1) throw cli::UsageError("--threads = " + std::to_string(threads) + ": expected >= 1");
  const long long seed = a.getInt("seed", 1, 0, std::numeric_limits<long long>::max());
  if (seed < 0) throw cli::UsageError("--seed must be >= 0");
  const int n_seeds = static_cast<int>(a.getInt("seeds", 1, 1, 1000));
  if (n_seeds < 1) throw cli::UsageError("--seeds = " + std::to_string(n_seeds) + ": expected >= 1");
  const int particles = static_cast<int>(a.getInt("particles", 40, 2, 100000));
  if (particles < 2) throw cli::UsageError("--particles = " + std::to_string(particles) + ": expected >= 2");
  const int iterations = static_cast<int>(a.getInt("iterations", 20, 0, 1000000));
  if (iterations < 0) throw cli::UsageError("--iterations must be >= 0");
  const int report_seeds = static_cast<int>(a.getInt("report-seeds", 8, 0, 1000));
  const double tau_lo = a.getDouble("tau-lo", kTuneTauLo), tau_hi = a.getDouble("tau-hi", kTuneTauHi);
  if (!(tau_lo > 0 && tau_lo < tau_hi)) throw cli::UsageError("--tau-lo/--tau-hi: expected 0 < lo < hi");
  oo.use_cache = !a.flag("no-cache");
  oo.vo_seeds.clear();
  for (int s = 1; s <= n_seeds; ++s) oo.vo_seeds.push_back(static_cast<uint64_t>(s));

  const std::string base_name = a.get("base", kDefaultParams);
  const VoParams base = resolveParams(base_name);
  SearchSpace space = tuningSpace(strategy, tau_lo, tau_hi);
  SourceOptions so;
  if (a.has("camera")) {
    const std::string c = a.get("camera");
    (c.find(".yaml") != std::string::npos || c.find(".yml") != std::string::npos ? so.camera_file : so.camera_preset) = c;
  }
  fs::create_directories(out);
  const bool quiet = a.flag("quiet");
  cv::setNumThreads(1);  // parallelism comes from the pool; nested OpenCV threads would oversubscribe

  ThreadPool pool(threads, 2 * threads);
  const auto t_start = std::chrono::steady_clock::now();
  std::vector<std::shared_ptr<const SequenceCache>> caches;
  for (const auto& d : dirs) {
    auto seq = std::make_shared<const Sequence>(loadTumSequence(d, so));
    if (seq->gt.empty()) throw std::runtime_error("sequence " + d + ": no groundtruth.txt");
    auto cache = std::make_shared<const SequenceCache>(seq, base, tau_lo, &pool);
    const auto st = cache->stats();
    if (!quiet)
      std::cerr << "rgbdvo tune: " << seq->name << ": " << seq->frames.size() << " frames, " << st.keypoints_total
                << " keypoints at tau_A " << tau_lo << "; detection " << fmt(st.detect_s, 3) << " s, tables "
                << fmt(st.tables_s, 3) << " s\n";
    caches.push_back(cache);
  }
  VoObjective objective(caches, oo);
  PoolObjective batch(makeVoFitness(objective, space, base), &pool);

  // Every evaluation, as it is recorded per iteration. Every write is checked: a full disk ends
  // the run (exit 1) naming the file, and each file keeps whole lines only.
  CheckedLineWriter evals((out / "evaluations.csv").string(), "tuning output");
  {
    std::ostringstream h;
    h << "iteration,particle";
    for (const auto& d : space.dimensions()) h << "," << d.spec->name;
    for (int d = 0; d < space.dims(); ++d) h << ",x" << d;
    h << ",fitness,seconds,evaluated,error";
    evals.writeLine(h.str());
  }
  CheckedLineWriter iters((out / "iterations.csv").string(), "tuning output");
  {
    std::ostringstream h;
    h << "iteration,evaluations,best_fitness,elapsed_s";
    for (const auto& d : space.dimensions()) h << ",best_" << d.spec->name;
    iters.writeLine(h.str());
  }

  CommonOptions common;
  common.seed = static_cast<uint64_t>(seed);
  common.max_iterations = iterations;
  common.stall_iterations = static_cast<int>(a.getInt("stall", 5, 0, 1000000));
  if (a.has("target")) common.target_fitness = a.getDouble("target", 0);
  common.budget.max_evaluations = static_cast<int>(a.getInt("max-evals", 0, 0, std::numeric_limits<int>::max()));
  common.budget.max_seconds = a.getDouble("budget-s", 0);
  common.on_iteration = [&](const IterationInfo& info) {
    for (const auto& e : *info.batch) {
      std::ostringstream row;
      row << e.iteration << "," << e.index;
      for (int d = 0; d < space.dims(); ++d) row << "," << fmt(space.toValue(d, e.x[d]), 9);
      for (int d = 0; d < space.dims(); ++d) row << "," << fmt(e.x[d], 9);
      row << "," << fmt(e.fitness, 9) << "," << fmt(e.seconds, 4) << "," << (e.evaluated ? 1 : 0) << "," << csvEscape(e.error);
      evals.writeLine(row.str());
    }
    std::ostringstream row;
    row << info.iteration << "," << info.evaluations << "," << fmt(info.best_fitness, 9) << "," << fmt(info.elapsed_s, 4);
    for (int d = 0; d < space.dims(); ++d) row << "," << fmt(space.toValue(d, info.best_x[d]), 9);
    iters.writeLine(row.str());
    if (!quiet) {
      const double per_iter = info.elapsed_s / (info.iteration + 1);
      const double left = per_iter * std::max(0, iterations - info.iteration);
      std::cerr << "rgbdvo tune: iteration " << info.iteration << "/" << iterations << "  best " << fmt(info.best_fitness, 5)
                << " m  evaluations " << info.evaluations << "  elapsed " << fmt(info.elapsed_s, 3) << " s  left <= "
                << fmt(left, 3) << " s\n";
    }
    return true;
  };
  const OptimResult r = runMethod(method, space.dims(), batch, common, particles);
  if (!std::isfinite(r.best_fitness))
    throw std::runtime_error("no candidate could be scored (every VO run failed); see " + (out / "evaluations.csv").string());

  VoParams best = space.apply(base, r.best_x);
  evals.close();
  iters.close();
  const std::vector<std::string> on_bound = space.onBound(r.best_x);
  {
    std::ostringstream y;
    y << "# rgbdvo tune: method " << method << ", objective " << toString(oo.metric) << ", params " << strategy
      << ", base " << base_name << ", seed " << seed << ", VO seeds 1.." << n_seeds << "\n";
    for (const auto& d : dirs) y << "# sequence " << d << "\n";
    y << "# best fitness " << fmt(r.best_fitness, 9) << " m after " << r.evaluations << " evaluations, "
      << r.iterations << " iterations (" << toString(r.stop) << ")\n";
    for (const auto& w : on_bound) y << "# warning: " << w << "\n";
    y << toYaml(best);
    writeTextFile(out / "best.yaml", y.str());
  }

  std::ostringstream sum;
  sum << "method " << method << "  objective " << toString(oo.metric) << "  params " << strategy << "  base " << base_name
      << "\nbest fitness " << fmt(r.best_fitness, 6) << " m  evaluations " << r.evaluations << "  iterations "
      << r.iterations << "  stop: " << toString(r.stop) << "  wall " << fmt(r.elapsed_s, 4) << " s (total "
      << fmt(std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count(), 4) << " s)\n";
  sum << "best theta:";
  for (const auto& n : thetaNames()) sum << " " << n << "=" << fmt(getParam(best, *findParam(n)), 5);
  sum << "\n";
  for (const auto& w : on_bound) sum << "warning: " << w << "\n";
  if (report_seeds > 0) {
    // Spread over VO seeds the tuner did not see (and those it did), winner vs the paper's sets.
    std::vector<uint64_t> rs;
    for (int s = 1; s <= report_seeds; ++s) rs.push_back(static_cast<uint64_t>(s));
    sum << toString(oo.metric) << " over VO seeds 1.." << report_seeds << " [m]:\n";
    std::vector<std::pair<std::string, VoParams>> sets{{"tuned", best}};
    for (const char* n : {"manual", "op1", "op2"}) sets.emplace_back(n, namedParams(n));
    for (const auto& set : sets) {
      const VoParams p = set.second;
      std::vector<double> v(rs.size());
      const ObjectiveOptions o1 = oo;
      // One task per seed on the pool.
      PoolObjective per_seed(
          [&](const Eigen::VectorXd& x) {
            ObjectiveOptions o = o1;
            o.vo_seeds = {static_cast<uint64_t>(x[0])};
            return VoObjective(caches, o).evaluate(p).fitness;
          },
          &pool);
      std::vector<Eigen::VectorXd> xs;
      for (uint64_t s : rs) xs.push_back(Eigen::VectorXd::Constant(1, static_cast<double>(s)));
      const auto res = per_seed.evaluate(xs, Deadline{});
      for (size_t i = 0; i < res.size(); ++i) v[i] = res[i].fitness;
      sum << "  " << spreadLine(set.first, spreadOf(v)) << "\n";
    }
  }
  writeTextFile(out / "summary.txt", sum.str());
  std::cout << sum.str();
  for (const auto& w : on_bound) std::cerr << "rgbdvo tune: warning: " << w << "\n";

  if (!a.flag("no-plot")) {
    const std::string script = findPlotScript();
    if (script.empty()) {
      std::cerr << "rgbdvo tune: tools/plot_tuning.py not found; no plots\n";
    } else {
      // Debian's python3-matplotlib lives in /usr/bin/python3's path; a python3 earlier on PATH
      // (pyenv, venv) may not see it.
      const std::string py = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
      const std::string cmd = py + " '" + script + "' '" + out.string() + "'";
      if (std::system(cmd.c_str()) != 0) std::cerr << "rgbdvo tune: plotting failed (" << cmd << "); the CSV files are complete\n";
    }
  }
  return 0;
}

}  // namespace

static const bool kReg = cli::registerCommand("tune", "search VO parameters (PSO, EA, random) against ground truth", tuneCommand);
