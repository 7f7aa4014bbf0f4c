// rgbdvo tune: off-line parameter search (PSO, ecological EA, random search) against ground truth,
// over one sequence or a dataset, in one process or as an MPI job (mpirun -n R rgbdvo tune ...).
#include "tuner/cluster/cluster.hpp"
#include "config/config.hpp"
#include "core/text.hpp"
#include "drivers/synth_source.hpp"
#include "tools/app/cli.hpp"
#include "tuner/dataset.hpp"
#include "tuner/frame_model.hpp"
#include "tuner/journal.hpp"
#include "tuner/objective.hpp"
#include "tuner/shard.hpp"
#include "tuner/tuning.hpp"

#include <opencv2/core.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <cerrno>
#include <fcntl.h>
#include <sys/file.h>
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

std::string fmt(double v, int prec = 6) {
  std::ostringstream os;
  os << std::setprecision(prec) << v;
  return os.str();
}

std::string exact(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// `error`: why no run was scored, printed instead of the figures when none was.
std::string spreadLine(const std::string& name, const Spread& s, const std::string& error = {}) {
  std::ostringstream os;
  os << std::left << std::setw(8) << name << std::right;
  if (s.n == 0 && !error.empty()) {
    os << "  not scored: " << error;
    return os.str();
  }
  os << std::fixed << std::setprecision(4) << "  mean " << s.mean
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

std::string sanitize(const std::string& s) {
  std::string o;
  for (char c : s) o += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return o;
}

std::string entryName(const DatasetEntry& e) {
  if (e.spec.rfind("synth:", 0) == 0) return e.spec;
  std::string n = fs::path(e.spec).filename().string();
  return n.empty() ? fs::path(e.spec).parent_path().filename().string() : n;
}

// A whole text file, every line written and checked, then renamed into place.
void writeFileAtomic(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  {
    CheckedLineWriter w(tmp.string(), "tuning output");
    std::istringstream is(text);
    for (std::string line; std::getline(is, line);) w.writeLine(line);
    w.close();
  }
  fs::rename(tmp, p);
}


// One `tune` per output folder: OUT/.lock held with flock(2) for the life of the process, with
// the holder's pid written in it. The kernel releases the lock when the holder exits (however it
// ends), so a lock file left by a dead process is simply taken over. Exit 2 when held.
class FolderLock {
 public:
  explicit FolderLock(const fs::path& dir) {
    const fs::path p = dir / ".lock";
    fd_ = ::open(p.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw std::runtime_error("tuning folder lock " + p.string() + ": cannot open: " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      char buf[32] = {0};
      const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
      ::close(fd_);
      fd_ = -1;
      if (err != EWOULDBLOCK)
        throw std::runtime_error("tuning folder lock " + p.string() + ": flock failed: " + std::strerror(err));
      std::string pid = n > 0 ? std::string(buf, static_cast<size_t>(n)) : "";
      while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
      throw cli::UsageError("--out " + dir.string() + ": the folder is in use by another rgbdvo tune (pid " +
                            (pid.empty() ? std::string("unknown") : pid) + ", lock " + p.string() +
                            "); wait for it to end or choose another --out");
    }
    const std::string me = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
      // The lock itself holds; only the pid shown to a second run is missing.
    }
  }
  ~FolderLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

// Message for SIGTERM / SIGINT on the process that owns the output: where the journal is.
char g_signal_msg[1024];
extern "C" void onSignal(int sig) {
  const ssize_t n = static_cast<ssize_t>(std::strlen(g_signal_msg));
  if (write(STDERR_FILENO, g_signal_msg, n) != n) {
  }
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

// Test hook: RGBDVO_TUNE_DIE=RANK:K kills process RANK with SIGKILL before its K-th score request
// (1 = the baselines, then one per batch the journal could not answer, then the report).
int dieAt(int rank) {
  const char* e = std::getenv("RGBDVO_TUNE_DIE");
  if (!e) return 0;
  int r = -1, k = 0;
  if (std::sscanf(e, "%d:%d", &r, &k) != 2 || r != rank) return 0;
  return k;
}
void maybeDie(int at, int k) {
  if (at > 0 && k == at) std::raise(SIGKILL);
}

// The root's backend with the test hook in front.
class HookedBackend : public ScoreBackend {
 public:
  HookedBackend(ScoreBackend& inner, int die_at) : inner_(inner), die_at_(die_at) {}
  ScoreTable score(const ScoreRequest& r) override {
    maybeDie(die_at_, ++calls_);
    return inner_.score(r);
  }

 private:
  ScoreBackend& inner_;
  int die_at_;
  int calls_ = 0;
};

struct Setup {
  std::vector<DatasetEntry> entries;
  std::vector<int> search, holdout;  // entry indices
  fs::path out;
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
  std::vector<std::string> argv;  // as run (after --resume expansion)
};

Setup parse(const std::vector<std::string>& argv_in) {
  Setup s;
  std::vector<std::string> argv = argv_in;
  {
    cli::Args pre(argv, kFlags, kOptions, kRepeatable);
    if (pre.has("resume")) {
      s.resume = true;
      argv = resumeArgs(pre.get("resume"), argv);
    }
  }
  s.argv = argv;
  cli::Args a(argv, kFlags, kOptions, kRepeatable);
  if (!a.positional().empty()) throw cli::UsageError("unexpected argument '" + a.positional()[0] + "'");
  if (a.has("resume") && !s.resume) throw cli::UsageError("--resume given twice");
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
  return s;
}

// What the fitness of a candidate depends on; a resumed run must match it line for line.
std::string fingerprint(const Setup& s, const VoParams& base, const SearchSpace& space) {
  std::ostringstream os;
  os << "objective " << toString(s.oo.metric) << " rpe_frames " << s.oo.rpe_delta_frames << " rpe_s "
     << exact(s.oo.rpe_delta_s) << " max_dt " << exact(s.oo.max_dt_s) << " cache " << s.oo.use_cache << "\n";
  // The frame costs the budget is applied with are in frame_costs.txt (measured once, reused on resume).
  if (s.oo.budget.enabled)
    os << "frame_budget_ms " << exact(s.oo.budget.budget_ms) << " mode " << toString(s.oo.budget.mode) << "\n";
  os << "aggregate " << toString(s.agg) << "\nvo_seeds";
  for (auto v : s.oo.vo_seeds) os << " " << v;
  os << "\nbox " << s.strategy;
  for (const auto& d : space.dimensions()) os << " " << d.spec->name << "=[" << exact(d.lo) << "," << exact(d.hi) << "]";
  os << "\ncamera " << s.so.camera_preset << s.so.camera_file << "\nbase";
  for (const auto& p : paramTable()) os << " " << p.name << "=" << exact(getParam(base, p));
  os << "\n";
  for (int i : s.search)
    os << "sequence " << s.entries[i].spec << " weight " << exact(s.entries[i].weight) << " frames " << s.entries[i].max_frames << "\n";
  return os.str();
}

int tuneCommand(const std::vector<std::string>& argv) {
  if (cli::wantsHelp(argv)) {
    std::cout << kHelp;
    return 0;
  }
  Setup s = parse(argv);
  const VoParams base = s.base;
  const SearchSpace space = *s.space;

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
  const int rank = job ? job->rank() : 0, ranks = job ? job->size() : 1;
  const std::string who = job ? "rgbdvo tune [rank " + std::to_string(rank) + "/" + std::to_string(ranks) + " on " + job->host() + "]" : "rgbdvo tune";
  // Past this point an error on any process ends the whole job (the others would wait forever).
  auto fail = [&](const std::string& msg) -> int {
    std::cerr << who << ": error: " << msg << "\n";
    if (job) job->abort(1);
    return 1;
  };

  const bool root = rank == 0;
  // The output folder is locked before any work (a second run on it refuses at once).
  std::optional<FolderLock> folder_lock;
  if (root) {
    try {
      fs::create_directories(s.out);
      folder_lock.emplace(s.out);
    } catch (const cli::UsageError& e) {
      if (!job) throw;
      std::cerr << who << ": " << e.what() << "\n";
      job->abort(2);
    } catch (const std::exception& e) {
      if (!job) throw;
      return fail(e.what());
    }
  }
  // A box the cache cannot serve (a dimension that changes detection) needs the images for full
  // re-runs of every candidate.
  // The keyframe method replays every candidate from the frames in memory (bit-identical to a
  // plain run): no floor detection, images kept. The paper's method uses the feature cache.
  const bool replay = base.vo_method() == VoMethod::kKeyframe;
  bool keep_images = !s.oo.use_cache || replay || s.budget_given;
  for (int d = 0; d < space.dims() && !replay; ++d)
    for (double x : {0.0, 1.0}) {
      VoParams p = base;
      setParam(p, *space.dimensions()[d].spec, space.toValue(d, x));
      std::string why;
      if (!cacheServes(base, s.tau_lo, p, &why) && !keep_images) {
        keep_images = true;
        if (rank == 0 && !s.quiet)
          std::cerr << "rgbdvo tune: the box includes " << space.dimensions()[d].spec->name
                    << ", which the feature cache cannot serve (" << why << "): such candidates are full re-runs (slow)\n";
      }
    }
  const bool quiet = s.quiet;
  const int die_at = dieAt(rank);
  cv::setNumThreads(1);  // parallelism comes from the pool; nested OpenCV threads would oversubscribe
  ThreadPool pool(s.threads, 2 * s.threads);
  const auto t_start = std::chrono::steady_clock::now();

  std::vector<int> cost;
  for (const auto& e : s.entries) cost.push_back(estimateFrames(e));
  const std::vector<int> owner = shardByCost(cost, ranks);

  // Every process loads and caches its own sequences, once.
  std::map<int, std::shared_ptr<const SequenceCache>> caches;
  std::string info;
  try {
    for (size_t i = 0; i < s.entries.size(); ++i) {
      if (owner[i] != rank) continue;
      const LoadedSequence ls = loadEntry(s.entries[i], s.so, base, s.tau_lo, &pool, keep_images, !replay);
      if (ls.cache->sequence().gt.empty()) throw std::runtime_error("sequence " + s.entries[i].spec + ": no groundtruth.txt");
      const auto st = ls.cache->stats();
      std::ostringstream os;
      os << who << ": " << entryName(s.entries[i]) << (s.entries[i].holdout ? " (holdout)" : "") << ": ";
      if (replay)
        os << ls.cache->frames() << " frames in memory (every candidate is a plain run replayed from them); load "
           << fmt(ls.build_s, 3) << " s\n";
      else
        os << ls.cache->frames() << " frames, " << st.keypoints_total << " keypoints at tau_A " << s.tau_lo
           << "; load + detection " << fmt(ls.build_s, 3) << " s, tables " << fmt(ls.tables_s, 3) << " s, "
           << fmt(st.bytes / 1e6, 3) << " MB\n";
      info += os.str();
      caches[static_cast<int>(i)] = ls.cache;
    }
  } catch (const std::exception& e) {
    if (!job) throw;
    return fail(e.what());
  }
  std::vector<std::string> infos = job ? job->gather(info) : std::vector<std::string>{info};
  if (root && !quiet)
    for (const auto& t : infos) std::cerr << t;

  // The frame-time model's costs: measured once (on this process's first sequence) and kept in
  // OUT/frame_costs.txt, which --resume reads back so that a resumed search scores as the first.
  ObjectiveOptions oo = s.oo;
  std::string costs_text;
  if (oo.budget.enabled || replay) {
    const fs::path cf = s.out / "frame_costs.txt";
    try {
      if (s.resume && fs::exists(cf)) {
        std::ifstream in(cf);
        std::stringstream ss;
        ss << in.rdbuf();
        oo.budget.costs = parseFrameCosts(ss.str(), cf.string());
      } else {
        for (const auto& [i, c] : caches)
          if (c->sequence().images && !s.entries[i].holdout) {
            oo.budget.costs = measureFrameCosts(c->sequence(), base);
            break;
          }
      }
    } catch (const std::exception& e) {
      if (!job) throw;
      return fail(e.what());
    }
    costs_text = formatFrameCosts(oo.budget.costs);
    if (root && !quiet && oo.budget.costs.valid())
      std::cerr << who << ": frame-time model: optical flow " << fmt(oo.budget.costs.point_us, 3) << " us per keypoint, AKAZE "
                << fmt(oo.budget.costs.detect_ms, 3) << " ms per detection, keyframe job +" << fmt(oo.budget.costs.anchor_ms, 3)
                << " ms; budget "
                << (oo.budget.budget_ms > 0 ? fmt(oo.budget.budget_ms, 4) + " ms" : std::string("the frame interval"))
                << (oo.budget.enabled ? std::string(", ") + toString(oo.budget.mode) : std::string(" (not applied)")) << "\n";
  }
  LocalScorer local(caches, ParamResolver(space, base), oo, &pool);
  if (!root) {
    try {
      serveScores(*job, local, owner, [&](int k) { maybeDie(die_at, k); });
    } catch (const std::exception& e) {
      return fail(e.what());
    }
    return 0;
  }

  try {
    std::unique_ptr<DistributedScorer> dist;
    if (job) dist = std::make_unique<DistributedScorer>(*job, local, owner);
    ScoreBackend& inner = dist ? static_cast<ScoreBackend&>(*dist) : static_cast<ScoreBackend&>(local);
    HookedBackend backend(inner, die_at);

    const fs::path journal = s.out / "evaluations.csv", journal_prev = s.out / "evaluations.resume.csv";
    std::snprintf(g_signal_msg, sizeof g_signal_msg,
                  "\nrgbdvo tune: stopped by a signal%s; the evaluations of the completed iterations are in %s; "
                  "continue with: rgbdvo tune --resume %s\n",
                  job ? " (the MPI job was ended: did a process die?)" : "", journal.c_str(), s.out.c_str());
    std::signal(SIGTERM, onSignal);
    std::signal(SIGINT, onSignal);

    const std::string fp = fingerprint(s, base, space);
    if (s.resume) {
      std::ifstream in(s.out / "objective.txt");
      std::stringstream old;
      old << in.rdbuf();
      if (old.str() != fp)
        throw cli::UsageError("--resume " + s.out.string() + ": objective.txt differs from this run's objective (" +
                              (old.str().empty() ? std::string("missing") : "changed") + "); cannot reuse its evaluations");
    } else {
      std::string args;
      for (const auto& t : absolutePaths(s.argv)) args += t + "\n";
      writeFileAtomic(s.out / "args.txt", args);
      writeFileAtomic(s.out / "objective.txt", fp);
      if (!costs_text.empty()) writeFileAtomic(s.out / "frame_costs.txt", costs_text);
      fs::remove(journal_prev);
    }

    // Baseline: the --base set on every search sequence, same VO seeds.
    ScoreRequest breq;
    breq.sets = {{SetRef::kBase, {}}};
    breq.sequences = s.search;
    breq.seeds = s.oo.vo_seeds;
    breq.raw = true;
    const ScoreTable btab = backend.score(breq);
    std::vector<double> baselines, weights;
    std::vector<std::string> part_names;
    std::set<std::string> used;
    for (size_t q = 0; q < s.search.size(); ++q) {
      const SeqValue v = seedMean(breq, btab, 0, q);
      if (needsBaseline(s.agg) && !(std::isfinite(v.value) && v.value > 0))
        throw std::runtime_error("the baseline (--base " + s.base_name + ") cannot be scored on " +
                                 entryName(s.entries[s.search[q]]) + ": " + (v.error.empty() ? "error 0" : v.error) +
                                 "; choose another --base or --aggregate mean");
      baselines.push_back(v.value);
      weights.push_back(s.entries[s.search[q]].weight);
      std::string n = std::string(toString(s.oo.metric)) + "_" + sanitize(entryName(s.entries[s.search[q]]));
      if (used.count(n)) n += "_" + std::to_string(q);
      used.insert(n);
      part_names.push_back(n);
      if (!quiet)
        std::cerr << "rgbdvo tune: baseline " << s.base_name << " on " << entryName(s.entries[s.search[q]]) << ": "
                  << fmt(v.value, 5) << " m\n";
    }
    DatasetObjective objective(backend, s.search, weights, baselines, s.agg, s.oo.vo_seeds);

    // The journal: what an earlier (killed) run evaluated answers the same candidates now.
    std::vector<Evaluation> known;
    if (s.resume) {
      std::set<std::vector<double>> seen;
      int dropped = 0;
      for (const fs::path& p : {journal_prev, journal}) {
        const JournalRead jr = readJournal(p.string(), space, part_names);
        dropped += jr.dropped;
        for (const auto& e : jr.rows)
          if (seen.insert(std::vector<double>(e.x.data(), e.x.data() + e.x.size())).second) known.push_back(e);
      }
      // Kept aside until this run has completed, so a kill during the resume loses nothing.
      std::string text = journalHeader(space, part_names) + "\n";
      for (const auto& e : known) text += journalRow(e, space, static_cast<int>(part_names.size())) + "\n";
      writeFileAtomic(journal_prev, text);
      if (!quiet)
        std::cerr << "rgbdvo tune: resuming " << s.out.string() << ": " << known.size() << " evaluations in the journal"
                  << (dropped ? " (" + std::to_string(dropped) + " incomplete lines dropped)" : "") << "\n";
    }
    ReplayObjective batch(objective, known);

    // Every write is checked (a full disk ends the run naming the file) and flushed per line.
    CheckedLineWriter evals(journal.string(), "tuning output");
    evals.writeLine(journalHeader(space, part_names));
    CheckedLineWriter iters((s.out / "iterations.csv").string(), "tuning output");
    {
      std::string h = "iteration,evaluations,best_fitness,elapsed_s";
      for (const auto& d : space.dimensions()) h += std::string(",best_") + d.spec->name;
      iters.writeLine(h);
    }

    CommonOptions common = s.common;
    common.on_iteration = [&](const IterationInfo& info) {
      for (const auto& e : *info.batch) evals.writeLine(journalRow(e, space, static_cast<int>(part_names.size())));
      std::ostringstream row;
      row << info.iteration << "," << info.evaluations << "," << fmt(info.best_fitness, 9) << "," << fmt(info.elapsed_s, 4);
      for (int d = 0; d < space.dims(); ++d) row << "," << fmt(space.toValue(d, info.best_x[d]), 9);
      iters.writeLine(row.str());
      if (!quiet) {
        const double per_iter = info.elapsed_s / (info.iteration + 1);
        const double left = per_iter * std::max(0, s.iterations - info.iteration);
        std::cerr << "rgbdvo tune: iteration " << info.iteration << "/" << s.iterations << "  best "
                  << fmt(info.best_fitness, 5) << (s.agg == Aggregate::kNorm || s.agg == Aggregate::kNormMax ? "" : " m")
                  << "  evaluations " << info.evaluations << "  elapsed " << fmt(info.elapsed_s, 3) << " s  left <= "
                  << fmt(left, 3) << " s\n";
      }
      return true;
    };
    const OptimResult r = runMethod(s.method, space.dims(), batch, common, s.particles);
    // The keyframe method's shared AKAZE (DetectionMemo) on this process's sequences.
    if (replay && !quiet)
      for (const auto& [i, c] : caches)
        if (const DetectionMemo* m = c->detectionMemo(); m && m->served() > 0)
          std::cerr << "rgbdvo tune: " << entryName(s.entries[i]) << ": AKAZE shared across candidates: " << m->detected()
                    << " frames detected once at tau_A " << s.tau_lo << ", " << m->served() << " detections served\n";
    if (!std::isfinite(r.best_fitness))
      throw std::runtime_error("no candidate could be scored (every VO run failed or was over the frame budget; --budget-mode penalty or a larger "
                               "--frame-budget-ms relaxes the budget); see the error column of " + journal.string());

    const VoParams best = space.apply(base, r.best_x);
    evals.close();
    iters.close();
    const std::vector<std::string> on_bound = space.onBound(r.best_x);
    const std::string unit = needsBaseline(s.agg) ? " (x baseline)" : " m";
    // Is the winner better than the base set? First on the search's own objective (the base's
    // fitness from the baselines, scored on the error alone), then, with --report-seeds, on the
    // report's seeds over the search sequences and over the holdouts.
    std::vector<std::string> verdict;
    {
      const double base_fitness = aggregate(s.agg, baselines, weights, baselines);
      if (!(r.best_fitness < base_fitness))
        verdict.push_back("the tuned set is not better than the base (" + s.base_name + ") on the search objective: " +
                          fmt(r.best_fitness, 6) + " against " + fmt(base_fitness, 6) + unit + "; keep the base set");
    }

    std::ostringstream sum;
    sum << "method " << s.method << "  objective " << toString(s.oo.metric) << "  params " << s.strategy << "  base "
        << s.base_name << "  aggregate " << toString(s.agg) << "  processes " << ranks << " x " << s.threads
        << " threads\nsearch on:";
    for (int i : s.search) sum << " " << entryName(s.entries[i]) << " (w " << s.entries[i].weight << ")";
    if (!s.holdout.empty()) {
      sum << "\nholdout:";
      for (int i : s.holdout) sum << " " << entryName(s.entries[i]);
    }
    sum << "\nbest fitness " << fmt(r.best_fitness, 6) << unit << "  evaluations " << r.evaluations << " ("
        << batch.replayed() << " from the journal)  iterations " << r.iterations << "  stop: " << toString(r.stop)
        << "  wall " << fmt(r.elapsed_s, 4) << " s (total "
        << fmt(std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count(), 4) << " s)\n";
    sum << "best theta:";
    for (const auto& d : space.dimensions()) sum << " " << d.spec->name << "=" << fmt(getParam(best, *d.spec), 5);
    sum << "\n";
    for (const auto& w : on_bound) sum << "warning: " << w << "\n";
    if (s.report_seeds > 0) {
      // Winner against the baseline and the paper's sets, on every sequence (holdout too), over
      // VO seeds 1..N (those the search used and others).
      ScoreRequest rq;
      rq.sets = {{SetRef::kCandidate, std::vector<double>(r.best_x.data(), r.best_x.data() + r.best_x.size())},
                 {SetRef::kManual, {}}, {SetRef::kOp1, {}}, {SetRef::kOp2, {}}};
      std::vector<std::string> names{"tuned", "manual", "op1", "op2"};
      size_t base_set = 0;
      if (s.base_name == "manual") base_set = 1;
      else if (s.base_name == "op1") base_set = 2;
      else if (s.base_name == "op2") base_set = 3;
      else {
        rq.sets.push_back({SetRef::kBase, {}});
        names.push_back("base");
        base_set = 4;
      }
      for (int i = 0; i < static_cast<int>(s.entries.size()); ++i) rq.sequences.push_back(i);
      for (int k = 1; k <= s.report_seeds; ++k) rq.seeds.push_back(static_cast<uint64_t>(k));
      rq.raw = true;  // the error itself; the modelled frame time is printed beside it
      const ScoreTable t = backend.score(rq);
      sum << toString(s.oo.metric) << " over VO seeds 1.." << s.report_seeds << " [m]:\n";
      for (size_t q = 0; q < rq.sequences.size(); ++q) {
        sum << " " << entryName(s.entries[q]) << (s.entries[q].holdout ? " (holdout)" : "") << "\n";
        for (size_t k = 0; k < rq.sets.size(); ++k) {
          std::vector<double> v;
          std::string error;
          double frame_ms = 0;
          int timed = 0;
          for (size_t sd = 0; sd < rq.seeds.size(); ++sd) {
            const RunScore& run = t[rq.index(k, q, sd)];
            v.push_back(run.value);
            if (error.empty() && !std::isfinite(run.value)) error = run.error.empty() ? "not run" : run.error;
            if (run.frame_ms > 0) frame_ms += run.frame_ms, ++timed;
          }
          const Spread sp = spreadOf(v);
          // A set no run of which could be scored says why rather than printing zeros (the
          // paper's sets detect with other AKAZE settings than a keyframe-method cache holds).
          sum << "   " << spreadLine(names[k], sp, error);
          // The modelled robot-side frame time (frame_model.hpp), mean over the seeds.
          if (timed > 0) sum << "  frame " << fmt(frame_ms / timed, 3) << " ms";
          sum << "\n";
        }
      }
      // The normalised aggregate of each set, over search and holdout sequences, with the base
      // set's seed means as the baselines.
      for (const auto& [label, group] : {std::pair<std::string, std::vector<int>>{"search", s.search}, {"holdout", s.holdout}}) {
        if (group.empty()) continue;
        sum << "mean of " << toString(s.oo.metric) << " / base (" << s.base_name << ") over the " << label << " sequences, seeds 1.."
            << s.report_seeds << ":";
        std::vector<double> bl, w;
        for (int q : group) {
          bl.push_back(seedMean(rq, t, base_set, q).value);
          w.push_back(s.entries[q].weight);
        }
        for (size_t k = 0; k < rq.sets.size(); ++k) {
          std::vector<double> v;
          for (int q : group) v.push_back(seedMean(rq, t, k, q).value);
          bool ok = true;
          for (double b : bl) ok = ok && std::isfinite(b) && b > 0;
          for (double x : v) ok = ok && std::isfinite(x);
          const double ratio = ok ? aggregate(Aggregate::kNorm, v, w, bl) : kInf;
          sum << "  " << names[k] << " " << (ok ? fmt(ratio, 4) : std::string("n/a"));
          if (k == 0 && !(ratio < 1.0))
            verdict.push_back("the tuned set is not better than the base (" + s.base_name + ") over the " + label +
                              " sequences, VO seeds 1.." + std::to_string(s.report_seeds) + ": " +
                              (ok ? fmt(ratio, 4) + "x the base's " + toString(s.oo.metric) : std::string("not scored")));
        }
        sum << "\n";
      }
    }
    {
      std::ostringstream y;
      y << "# rgbdvo tune: method " << s.method << ", objective " << toString(s.oo.metric) << ", aggregate "
        << toString(s.agg) << ", params " << s.strategy << ", base " << s.base_name << ", seed " << s.seed
        << ", VO seeds 1.." << s.n_seeds << "\n";
      for (int i : s.search) y << "# sequence " << s.entries[i].spec << " weight " << s.entries[i].weight << "\n";
      y << "# best fitness " << fmt(r.best_fitness, 9) << unit << " after " << r.evaluations << " evaluations, "
        << r.iterations << " iterations (" << toString(r.stop) << ")\n";
      for (const auto& w : on_bound) y << "# warning: " << w << "\n";
      for (const auto& w : verdict) y << "# warning: " << w << "\n";
      y << toYaml(best);
      writeFileAtomic(s.out / "best.yaml", y.str());
    }
    for (const auto& w : verdict) sum << "warning: " << w << "\n";
    if (dist) dist->stop();
    writeFileAtomic(s.out / "summary.txt", sum.str());
    std::cout << sum.str();
    for (const auto& w : on_bound) std::cerr << "rgbdvo tune: warning: " << w << "\n";
    // Exit status stays 0: the search itself succeeded; the warning (stderr, summary.txt and
    // best.yaml's header) says the base set should be kept.
    for (const auto& w : verdict) std::cerr << "rgbdvo tune: warning: " << w << "\n";
    fs::remove(journal_prev);

    if (s.plot) {
      const std::string script = findPlotScript();
      if (script.empty()) {
        std::cerr << "rgbdvo tune: tools/plot_tuning.py not found; no plots\n";
      } else {
        // Debian's python3-matplotlib lives in /usr/bin/python3's path; a python3 earlier on PATH
        // (pyenv, venv) may not see it.
        const std::string py = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
        const std::string cmd = py + " '" + script + "' '" + s.out.string() + "'";
        if (std::system(cmd.c_str()) != 0) std::cerr << "rgbdvo tune: plotting failed (" << cmd << "); the CSV files are complete\n";
      }
    }
  } catch (const cli::UsageError& e) {
    if (!job) throw;
    std::cerr << who << ": " << e.what() << "\n";
    job->abort(2);
  } catch (const std::exception& e) {
    if (!job) throw;
    return fail(e.what());
  }
  return 0;
}

}  // namespace

static const bool kReg = cli::registerCommand("tune", "search VO parameters (PSO, EA, random) against ground truth", tuneCommand);
