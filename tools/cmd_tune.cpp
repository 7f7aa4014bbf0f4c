// rgbdvo tune: off-line parameter search (PSO, ecological EA, random search) against ground truth,
// over one sequence or a dataset, in one process or as an MPI job (mpirun -n R rgbdvo tune ...).
#include "tuner/cluster/cluster.hpp"
#include "config/config.hpp"
#include "drivers/synth_source.hpp"
#include "tools/app/cli.hpp"
#include "tools/app/runtime.hpp"
#include "tuner/dataset.hpp"
#include "tuner/tuning.hpp"
#include "tuner/tuning_run.hpp"

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <unistd.h>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

const char* kHelp = R"(usage: rgbdvo tune (--sequence SPEC ... | --dataset FILE) --out DIR [options]
       rgbdvo tune --resume DIR [--threads N] [--iterations I] ...
       mpirun -n R rgbdvo tune ...            (built with MPI: the sequences are shared out over R processes)

Searches the VO parameters that minimise the trajectory error against ground truth. SPEC is a
TUM folder (with groundtruth.txt) or synth:NAME[:FRAMES[:SEED]] (a synthetic scenario rendered in
memory). Per sequence, frames are loaded and AKAZE runs once at the lowest tau_A of the box;
every candidate reuses that work (see tuner/README.md).

Sequences:
  --sequence SPEC          a sequence to tune on (repeatable)
  --dataset FILE           one entry per line: SPEC [WEIGHT] [weight=W] [frames=N] [holdout]
  --holdout SPEC           a sequence never used by the search, scored at the end (repeatable)
  --frames N               use only the first N frames of every sequence (default all)
  --aggregate A            norm | mean | max | norm-max over the search sequences (default norm with
                           several sequences, mean with one): norm = weighted mean of each sequence's
                           error divided by the baseline's (the --base set, same VO seeds)
Search:
  --method pso|ea|random   optimizer (default pso: canonical PSO, c1 = c2 = 2, v_max 0.1 normalised)
  --objective ate|rpe      ATE RMSE or translational RPE RMSE over 1 s (default ate)
  --rpe-frames N           RPE over N frames instead of 1 s
  --params all|tau_a|LIST  all = the base method's five (paper: d_E1, Gamma_o1, d_E2, Gamma_o2, tau_A;
                           keyframe: tau_A, msac_threshold, refine_gate, kf_min_inliers, pixel_noise_px),
                           tau_a = tau_A alone, or a comma-separated list of parameter-table names
  --base SET|FILE          keyframe | manual | op1 | op2 | YAML: the method, fixed parameters and the
                           baseline (default keyframe, the run's default; manual/op1/op2: the paper's method)
  --threads N              evaluation threads per process (default 2)
  --seed S                 optimizer seed (default 1)
  --seeds K                VO seeds 1..K every candidate is averaged over (common random numbers, default 1)
  --particles M            swarm size / EA max population / random batch (default 40)
  --iterations I           iteration limit (default 20)
  --stall K                stop after K iterations without improvement (default 5, 0 = never)
  --target F               stop once the best fitness is <= F
  --max-evals N            evaluation budget (default none)
  --budget-s T             time budget in seconds (default none)
  --tau-lo X, --tau-hi X   tau_A search box (default 1e-4, 1e-2)
  --camera P|FILE          camera preset or YAML file for every sequence (default: the folder's)
  --frame-budget-ms MS     the robot-side frame time a set may take (default: each sequence's frame
                           interval, 33.3 ms at 30 Hz); modelled from operation counts, see tuner/frame_model.hpp.
                           On by default for the keyframe method; the paper's method only when given
  --budget-mode M          infeasible (default: a set over the budget cannot win) | penalty (its error is
                           multiplied by 1 + 4 x (frame time / budget - 1))
  --report-seeds N         VO seeds for the report of winner vs base/manual/op1/op2, with each set's
                           modelled frame time (default 8, 0 = skip)
  --no-cache               full re-run per candidate (slow; for checking the cache; the keyframe
                           method then detects per candidate instead of sharing one detection per frame)
  --no-plot                do not run tools/plot_tuning.py
  --quiet                  no progress lines
  --resume DIR             continue the run in DIR from DIR/evaluations.csv with its options (DIR/args.txt);
                           only --threads, --iterations, --stall, --target, --max-evals, --budget-s,
                           --report-seeds, --no-plot, --quiet may be given again

Writes OUT/evaluations.csv (every candidate: iteration, particle, theta, x, fitness, the per-sequence
errors, seconds; the journal --resume continues from), OUT/iterations.csv, OUT/best.yaml (for
`rgbdvo run --params OUT/best.yaml`), OUT/summary.txt, OUT/args.txt, OUT/objective.txt and
OUT/best_fitness.png, OUT/particles.png (python3 + matplotlib). OUT/.lock (flock, the holder's pid)
keeps a second tune off the folder while one runs: it exits 2 naming that pid. A winner that is not
better than --base (on the search objective, or in the report over the search or holdout sequences)
is named in a warning on stderr, in summary.txt and in best.yaml's header; the exit status stays 0.
)";

const std::vector<std::string> kFlags{"no-cache", "no-plot", "quiet"};
const std::vector<std::string> kOptions{"method", "objective", "rpe-frames", "params", "base", "threads", "seed", "seeds",
                                        "particles", "iterations", "stall", "target", "max-evals", "budget-s", "tau-lo",
                                        "tau-hi", "camera", "report-seeds", "out", "dataset", "frames", "aggregate",
                                        "resume", "frame-budget-ms", "budget-mode"};
const std::vector<std::string> kRepeatable{"sequence", "holdout"};
// What --resume may change: nothing the fitness of a candidate depends on.
const std::set<std::string> kResumable{"threads", "iterations", "stall", "target", "max-evals", "budget-s",
                                       "report-seeds", "no-plot", "quiet"};

std::string findPlotScript() {
  for (const fs::path& p : {fs::path(configDir()) / ".." / "tools" / "plot_tuning.py", fs::path("tools/plot_tuning.py")})
    if (fs::exists(p)) return fs::canonical(p).string();
  return {};
}

// argv split into option groups ("--key value", "--flag", "--key=value").
std::vector<std::vector<std::string>> groups(const std::vector<std::string>& argv) {
  std::vector<std::vector<std::string>> out;
  for (size_t i = 0; i < argv.size(); ++i) {
    std::vector<std::string> g{argv[i]};
    const std::string key = argv[i].rfind("--", 0) == 0 ? argv[i].substr(2) : "";
    const bool takes_value = key.find('=') == std::string::npos &&
                             std::find(kFlags.begin(), kFlags.end(), key) == kFlags.end() && !key.empty();
    if (takes_value && i + 1 < argv.size()) g.push_back(argv[++i]);
    out.push_back(g);
  }
  return out;
}

std::string groupKey(const std::vector<std::string>& g) {
  std::string k = g[0].rfind("--", 0) == 0 ? g[0].substr(2) : g[0];
  return k.substr(0, k.find('='));
}

// Path-valued options made absolute, so that args.txt works from any folder.
std::vector<std::string> absolutePaths(const std::vector<std::string>& argv) {
  std::vector<std::string> out;
  for (auto g : groups(argv)) {
    const std::string k = groupKey(g);
    if (g.size() == 2 && (k == "sequence" || k == "holdout" || k == "dataset" || k == "out" ||
                          ((k == "base" || k == "camera") && fs::exists(g[1]))))
      if (g[1].rfind("synth:", 0) != 0) g[1] = fs::absolute(g[1]).lexically_normal().string();
    out.insert(out.end(), g.begin(), g.end());
  }
  return out;
}

// The run's own options from DIR/args.txt, with the allowed ones overridden by `now`.
std::vector<std::string> resumeArgs(const std::string& dir, const std::vector<std::string>& now) {
  std::ifstream in(fs::path(dir) / "args.txt");
  if (!in) throw cli::UsageError("--resume " + dir + ": " + (fs::path(dir) / "args.txt").string() + " not found (not a tune output folder)");
  std::vector<std::string> saved;
  for (std::string l; std::getline(in, l);) saved.push_back(l);
  std::set<std::string> given;
  std::vector<std::string> extra;
  for (const auto& g : groups(now)) {
    const std::string k = groupKey(g);
    if (k == "resume") continue;
    if (!kResumable.count(k))
      throw cli::UsageError("--resume takes the run's options from " + dir + "/args.txt; --" + k +
                            " cannot be changed (only --threads, --iterations, --stall, --target, --max-evals, "
                            "--budget-s, --report-seeds, --no-plot, --quiet)");
    given.insert(k);
    extra.insert(extra.end(), g.begin(), g.end());
  }
  std::vector<std::string> out;
  for (const auto& g : groups(saved))
    if (!given.count(groupKey(g)) && groupKey(g) != "out") out.insert(out.end(), g.begin(), g.end());
  out.insert(out.end(), extra.begin(), extra.end());
  out.push_back("--out");
  out.push_back(dir);
  return out;
}

// The sequences: --sequence, --dataset, --holdout, each capped at --frames.
void parseSequences(const cli::Args& a, TuningSetup& s) {
  const long long frames = a.getInt("frames", 0, 0, 1000000);
  if (frames < 0) throw cli::UsageError("--frames = " + std::to_string(frames) + ": expected >= 1");
  auto add = [&](const std::string& spec, bool holdout) {
    DatasetEntry e;
    e.spec = spec;
    e.holdout = holdout;
    s.entries.push_back(e);
  };
  for (const auto& d : a.all("sequence")) add(d, false);
  if (a.has("dataset")) {
    try {
      for (const auto& e : readDatasetFile(a.get("dataset"))) s.entries.push_back(e);
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }
  }
  for (const auto& d : a.all("holdout")) add(d, true);
  for (size_t i = 0; i < s.entries.size(); ++i) {
    auto& e = s.entries[i];
    if (e.max_frames == 0) e.max_frames = static_cast<int>(frames);
    try {
      std::string n;
      int f;
      uint64_t sd;
      if (parseSynthSpec(e.spec, &n, &f, &sd)) synthGroundTruth(n, 1, sd);  // an unknown scenario fails here
    } catch (const std::invalid_argument& ex) {
      throw cli::UsageError(ex.what());
    }
    (e.holdout ? s.holdout : s.search).push_back(static_cast<int>(i));
  }
  if (s.search.empty()) throw cli::UsageError("missing required option --sequence SPEC or --dataset FILE with a non-holdout entry (see --help)");
}

// The base set, the search box and the frame budget.
void parseBaseAndBudget(const cli::Args& a, TuningSetup& s) {
  s.base_name = a.get("base", kDefaultParams);
  try {
    s.base = resolveParams(s.base_name);
    s.space = std::make_shared<SearchSpace>(tuningSpace(s.strategy, s.tau_lo, s.tau_hi, s.base.vo_method()));
  } catch (const ConfigError& e) {
    throw cli::UsageError(std::string("--base: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(std::string("--params: ") + e.what());
  }
  s.oo.use_cache = !a.flag("no-cache");
  s.budget_given = a.has("frame-budget-ms");
  s.oo.budget.budget_ms = a.getDouble("frame-budget-ms", 0);
  if (s.budget_given && !(s.oo.budget.budget_ms > 0 && std::isfinite(s.oo.budget.budget_ms)))
    throw cli::UsageError("--frame-budget-ms = " + a.get("frame-budget-ms") + ": expected a number of milliseconds > 0");
  try {
    s.oo.budget.mode = parseBudgetMode(a.get("budget-mode", "infeasible"));
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(std::string("--budget-mode: ") + e.what());
  }
  s.oo.budget.enabled = s.base.vo_method() == VoMethod::kKeyframe || s.budget_given;
}

TuningSetup parse(const std::vector<std::string>& argv_in) {
  TuningSetup s;
  std::vector<std::string> argv = argv_in;
  {
    cli::Args pre(argv, kFlags, kOptions, kRepeatable);
    if (pre.has("resume")) {
      s.resume = true;
      argv = resumeArgs(pre.get("resume"), argv);
    }
  }
  cli::Args a(argv, kFlags, kOptions, kRepeatable);
  if (!a.positional().empty()) throw cli::UsageError("unexpected argument '" + a.positional()[0] + "'");
  if (a.has("resume") && !s.resume) throw cli::UsageError("--resume given twice");
  parseSequences(a, s);
  s.out = a.require("out");
  s.method = a.get("method", "pso");
  if (s.method != "pso" && s.method != "ea" && s.method != "random")
    throw cli::UsageError("--method = '" + s.method + "': expected pso, ea or random");
  s.strategy = a.get("params", "all");
  try {
    s.oo.metric = parseMetric(a.get("objective", "ate"));
    s.agg = parseAggregate(a.get("aggregate", s.search.size() > 1 ? "norm" : "mean"));
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(e.what());
  }
  s.oo.rpe_delta_frames = static_cast<int>(a.getInt("rpe-frames", 0, 0, 100000));
  if (s.oo.rpe_delta_frames < 0) throw cli::UsageError("--rpe-frames must be >= 1");
  s.threads = static_cast<int>(a.getInt("threads", 2, 1, 256));
  if (s.threads < 1) throw cli::UsageError("--threads = " + std::to_string(s.threads) + ": expected >= 1");
  s.seed = a.getInt("seed", 1, 0, std::numeric_limits<long long>::max());
  if (s.seed < 0) throw cli::UsageError("--seed must be >= 0");
  s.n_seeds = static_cast<int>(a.getInt("seeds", 1, 1, 1000));
  if (s.n_seeds < 1) throw cli::UsageError("--seeds = " + std::to_string(s.n_seeds) + ": expected >= 1");
  s.particles = static_cast<int>(a.getInt("particles", 40, 2, 100000));
  if (s.particles < 2) throw cli::UsageError("--particles = " + std::to_string(s.particles) + ": expected >= 2");
  s.iterations = static_cast<int>(a.getInt("iterations", 20, 0, 1000000));
  if (s.iterations < 0) throw cli::UsageError("--iterations must be >= 0");
  s.report_seeds = static_cast<int>(a.getInt("report-seeds", 8, 0, 1000));
  if (s.report_seeds < 0) throw cli::UsageError("--report-seeds must be >= 0");
  s.tau_lo = a.getDouble("tau-lo", kTuneTauLo);
  s.tau_hi = a.getDouble("tau-hi", kTuneTauHi);
  if (!(s.tau_lo > 0 && s.tau_lo < s.tau_hi)) throw cli::UsageError("--tau-lo/--tau-hi: expected 0 < lo < hi");
  parseBaseAndBudget(a, s);
  s.oo.vo_seeds.clear();
  for (int k = 1; k <= s.n_seeds; ++k) s.oo.vo_seeds.push_back(static_cast<uint64_t>(k));
  if (a.has("camera")) {
    const std::string c = a.get("camera");
    (c.find(".yaml") != std::string::npos || c.find(".yml") != std::string::npos ? s.so.camera_file : s.so.camera_preset) = c;
  }
  s.quiet = a.flag("quiet");
  s.plot = !a.flag("no-plot");
  s.common.seed = static_cast<uint64_t>(s.seed);
  s.common.max_iterations = s.iterations;
  s.common.stall_iterations = static_cast<int>(a.getInt("stall", 5, 0, 1000000));
  if (a.has("target")) s.common.target_fitness = a.getDouble("target", 0);
  s.common.budget.max_evaluations = static_cast<int>(a.getInt("max-evals", 0, 0, std::numeric_limits<int>::max()));
  s.common.budget.max_seconds = a.getDouble("budget-s", 0);
  s.saved_args = absolutePaths(argv);
  return s;
}

// Draws the plots of OUT with tools/plot_tuning.py; a missing script or python only warns.
void plot(const fs::path& out) {
  const std::string script = findPlotScript();
  if (script.empty()) {
    std::cerr << "rgbdvo tune: tools/plot_tuning.py not found; no plots\n";
    return;
  }
  // Debian's python3-matplotlib lives in /usr/bin/python3's path; a python3 earlier on PATH
  // (pyenv, venv) may not see it.
  const std::string py = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd = py + " '" + script + "' '" + out.string() + "'";
  if (std::system(cmd.c_str()) != 0) std::cerr << "rgbdvo tune: plotting failed (" << cmd << "); the CSV files are complete\n";
}

int tuneCommand(const std::vector<std::string>& argv) {
  if (cli::wantsHelp(argv)) {
    std::cout << kHelp;
    return 0;
  }
  TuningSetup s = parse(argv);

  // One job of several processes when started by mpirun / srun.
  std::unique_ptr<cluster::Job> job;
  const std::string launcher = cluster::launcherVariable();
  if (!launcher.empty()) {
    if (!cluster::available())
      throw cli::UsageError("started as a job process (" + launcher +
                            ") but this rgbdvo has no MPI: start rgbdvo-mpi under mpirun instead (package rgbdvo-mpi, "
                            "built with -DRGBDVO_WITH_MPI=ON and libopenmpi-dev) or run one process");
    job = cluster::Job::start();
  }
  const int rank = job ? job->rank() : 0;
  const bool plots = s.plot;
  const fs::path out = s.out;

  // Stop signals (SIGINT, SIGTERM, SIGHUP), once the root writes into OUT: the message says where
  // the journal is and how to resume, then the signal ends the process as it would have.
  std::optional<SignalStopper> stopper;
  std::string signal_message;
  auto onOutputsOwned = [&](const std::string& message) {
    signal_message = message;
    stopper.emplace([&signal_message](int sig) {
      const ssize_t n = static_cast<ssize_t>(signal_message.size());
      if (::write(STDERR_FILENO, signal_message.data(), n) != n) {
      }
      std::signal(sig, SIG_DFL);
      std::raise(sig);
    });
  };
  TuningRun run(std::move(s), job.get(), tuningFaultFromEnvironment(rank), onOutputsOwned);
  int rc = 0;
  try {
    rc = run.run();
  } catch (const TuningUsageError& e) {
    throw cli::UsageError(e.what());
  }
  if (rc == 0 && run.root() && plots) plot(out);
  return rc;
}

}  // namespace

static const bool kReg = cli::registerCommand("tune", "search VO parameters (PSO, EA, random) against ground truth", tuneCommand);
