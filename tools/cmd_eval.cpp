// rgbdvo eval: ATE and RPE of an estimated trajectory against ground truth (both TUM format).
#include "core/metrics.hpp"
#include "core/trajectory.hpp"
#include "tools/app/cli.hpp"
#include "tools/app/outputs.hpp"
#include "tools/app/run_eval.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace rgbdvo {
namespace {

namespace fs = std::filesystem;

const char* kHelp = R"(usage: rgbdvo eval --gt GT.txt --est EST.txt [--delta-frames N | --delta-seconds S]
                   [--all-pairs] [--rpe-error paper|tum-script] [--max-dt S] [--json] [--plot OUT.png]

Absolute and relative trajectory error of EST against GT (TUM format: "t tx ty tz qx qy qz qw",
camera to world, seconds and metres).

  --gt FILE           ground-truth trajectory
  --est FILE          estimated trajectory
  --max-dt S          association tolerance, seconds (default 0.02): every pose of the shorter
                      trajectory takes the nearest stamp of the other, kept when |dt| <= S (evo)
  --delta-frames N    RPE over N associated poses (default 1, as in `rgbdvo run`'s summary),
                      as evo_rpe --delta N --delta_unit f
  --all-pairs         with --delta-frames: every pair (k, k+N), not only (0,N), (N,2N), ... (evo --all_pairs)
  --delta-seconds S   RPE over S seconds instead, as TUM evaluate_rpe.py --fixed_delta --delta S
  --rpe-error KIND    paper (default): E = (G_i^-1 G_j)^-1 (P_i^-1 P_j), TUM paper eq. 1 and evo;
                      tum-script: E = (P_i^-1 P_j)(G_i^-1 G_j)^-1, what evaluate_rpe.py computes
                      (same rotation error, translation differs slightly)
  --json              print one JSON object (ate_rmse_m, rpe_trans_rmse_m, rpe_rot_rmse_deg,
                      matched_poses, rpe_pairs, ...) instead of text
  --plot OUT.png      also draw the aligned estimate vs ground truth: top view coloured by ATE,
                      side view, x/y/z [m] and roll/pitch/yaw [deg] over time, ATE and RPE over time
                      (runs tools/plot_trajectory.py with python3 + matplotlib; $RGBDVO_PYTHON
                      picks the interpreter, $RGBDVO_PLOT_SCRIPT the script)

ATE: SE(3) Umeyama alignment without scale, then translation error per matched pose.
RPE: E = (G_i^-1 G_j)^-1 (P_i^-1 P_j); translation |t(E)| in metres, rotation angle(E) in degrees.
Exit codes: 0 ok, 2 usage error, 1 runtime error (unreadable file, fewer than 3 matches).
)";

std::string jsonString(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          o += b;
        } else {
          o += c;
        }
    }
  }
  return o + "\"";
}

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

/// Runs argv[0] (PATH lookup) with stdout sent to our stderr; returns the exit status (-1: not run).
int runProcess(const std::vector<std::string>& argv, bool quiet) {
  std::vector<char*> cargv;
  for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (quiet) {
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  } else {
    posix_spawn_file_actions_adddup2(&fa, 2, 1);  // keep our stdout clean for --json
  }
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, cargv[0], &fa, nullptr, cargv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// The plotting script: $RGBDVO_PLOT_SCRIPT, else <exe>/../share/rgbdvo/tools/plot_trajectory.py.
/// That is where an install (or a .deb unpacked anywhere) puts it, and the build tree mirrors it
/// (tools/CMakeLists.txt links build/share/rgbdvo/tools/ to the source's tools/), so the
/// executable needs no path of the machine it was built on.
std::string findPlotScript() {
  if (const char* e = std::getenv("RGBDVO_PLOT_SCRIPT"); e && *e) {
    if (!fs::exists(e)) throw std::runtime_error(std::string("RGBDVO_PLOT_SCRIPT=") + e + ": no such file");
    return e;
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("--plot: cannot read /proc/self/exe (" + ec.message() + "); set RGBDVO_PLOT_SCRIPT");
  const fs::path script = exe.parent_path().parent_path() / "share" / "rgbdvo" / "tools" / "plot_trajectory.py";
  if (fs::exists(script, ec)) return script.string();
  throw std::runtime_error("plot_trajectory.py not found (expected " + script.string() + "); set RGBDVO_PLOT_SCRIPT");
}

/// A python3 that can import matplotlib: $RGBDVO_PYTHON, else python3 on PATH, else /usr/bin/python3.
std::string findPython() {
  if (const char* e = std::getenv("RGBDVO_PYTHON"); e && *e) return e;
  for (const char* c : {"python3", "/usr/bin/python3"})
    if (runProcess({c, "-c", "import matplotlib, numpy"}, true) == 0) return c;
  throw std::runtime_error("--plot: no python3 with matplotlib and numpy found (apt-get install python3-matplotlib, or set RGBDVO_PYTHON)");
}

void plot(const std::string& out_png, const Trajectory& gt, const Trajectory& est, const AteResult& ate,
          const RpeResult& rpe, const std::string& rpe_label, const std::string& title) {
  const std::string script = findPlotScript();
  const std::string python = findPython();
  std::string tmpl = (fs::temp_directory_path() / "rgbdvo_eval_XXXXXX").string();
  if (!mkdtemp(tmpl.data())) throw std::runtime_error("--plot: cannot create a temporary folder in " + fs::temp_directory_path().string());
  const fs::path dir = tmpl;
  struct Cleanup {
    fs::path d;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(d, ec);
    }
  } cleanup{dir};
  // Matched ground truth and aligned estimate, pair by pair, so the script draws no association.
  Trajectory g, e;
  g.reserve(ate.pairs.size()), e.reserve(ate.pairs.size());
  for (const auto& [gi, ei] : ate.pairs) {
    g.push_back({est[ei].t_s, gt[gi].T_world_cam});
    e.push_back({est[ei].t_s, ate.T_gt_est * est[ei].T_world_cam});
  }
  writeTumTrajectory((dir / "gt_matched.txt").string(), g);
  writeTumTrajectory((dir / "est_aligned.txt").string(), e);
  {
    FILE* f = std::fopen((dir / "rpe.txt").c_str(), "w");
    if (!f) throw std::runtime_error("--plot: cannot write " + (dir / "rpe.txt").string());
    std::fprintf(f, "# t_s trans_error_m rot_error_deg (%s)\n", rpe_label.c_str());
    for (size_t i = 0; i < rpe.pairs; ++i) std::fprintf(f, "%.6f %.9g %.9g\n", rpe.t_s[i], rpe.trans_errors_m[i], rpe.rot_errors_deg[i]);
    std::fclose(f);
  }
  const std::vector<std::string> argv = {python, script, "--aligned", (dir / "gt_matched.txt").string(),
                                         (dir / "est_aligned.txt").string(), "--rpe", (dir / "rpe.txt").string(),
                                         "--rpe-label", rpe_label, "--title", title, "-o", out_png};
  const int rc = runProcess(argv, false);
  if (rc != 0)
    throw std::runtime_error("--plot: " + python + " " + script + " failed (exit " + std::to_string(rc) + "), " + out_png + " not written");
}

// The options of `rgbdvo eval`, checked.
struct EvalOptions {
  std::string gt_path, est_path, rpe_error_name;
  double max_dt = 0.02, delta_s = 1.0;
  bool by_time = false, all_pairs = false;
  long long delta_frames = kRpeDeltaFrames;
  RpeError rpe_error = RpeError::kPaper;
};

EvalOptions parseEvalOptions(const cli::Args& args) {
  EvalOptions o;
  if (!args.positional().empty()) throw cli::UsageError("unexpected argument '" + args.positional().front() + "' (see --help)");
  o.gt_path = args.require("gt");
  o.est_path = args.require("est");
  if (args.has("delta-frames") && args.has("delta-seconds")) throw cli::UsageError("give --delta-frames or --delta-seconds, not both");
  o.max_dt = args.getDouble("max-dt", 0.02);
  if (!(o.max_dt >= 0) || !std::isfinite(o.max_dt)) throw cli::UsageError("--max-dt = " + args.get("max-dt") + ": expected seconds >= 0");
  o.by_time = args.has("delta-seconds");
  o.delta_frames = args.getInt("delta-frames", kRpeDeltaFrames);
  o.delta_s = args.getDouble("delta-seconds", 1.0);
  if (!o.by_time && o.delta_frames < 1) throw cli::UsageError("--delta-frames = " + args.get("delta-frames") + ": expected an integer >= 1");
  if (o.by_time && !(o.delta_s > 0 && std::isfinite(o.delta_s))) throw cli::UsageError("--delta-seconds = " + args.get("delta-seconds") + ": expected seconds > 0");
  o.all_pairs = args.flag("all-pairs");
  if (o.all_pairs && o.by_time) throw cli::UsageError("--all-pairs applies to --delta-frames only");
  o.rpe_error_name = args.get("rpe-error", "paper");
  if (o.rpe_error_name != "paper" && o.rpe_error_name != "tum-script")
    throw cli::UsageError("--rpe-error = '" + o.rpe_error_name + "': expected paper or tum-script");
  o.rpe_error = o.rpe_error_name == "paper" ? RpeError::kPaper : RpeError::kTumScript;
  if (o.delta_frames > 1000000000LL) throw cli::UsageError("--delta-frames = " + args.get("delta-frames") + ": too large");
  return o;
}

// Association pairs each ground-truth pose with the estimate nearest in time: an estimate out of
// order or with a stamp twice would be matched twice (a duplicate counted twice in the ATE).
void checkIncreasingStamps(const Trajectory& est, const std::string& est_path) {
  for (size_t i = 1; i < est.size(); ++i)
    if (!(est[i].t_s > est[i - 1].t_s)) {
      std::ostringstream os;
      os << std::fixed << std::setprecision(6) << "--est " << est_path << ": pose " << i + 1 << " has timestamp " << est[i].t_s
         << (est[i].t_s == est[i - 1].t_s ? ", the same as" : ", before") << " pose " << i << " (" << est[i - 1].t_s
         << "): expected strictly increasing timestamps";
      throw std::runtime_error(os.str());
    }
}

void printJson(const EvalOptions& e, const Trajectory& gt, const Trajectory& est, const AteResult& ate, const RpeResult& rpe) {
  const Eigen::Quaterniond q(ate.T_gt_est.linear());
  const Eigen::Vector3d t = ate.T_gt_est.translation();
  std::ostringstream o;
  o << "{\"gt\": " << jsonString(e.gt_path) << ", \"est\": " << jsonString(e.est_path)
    << ", \"gt_poses\": " << gt.size() << ", \"est_poses\": " << est.size() << ", \"max_dt_s\": " << num(e.max_dt)
    << ", \"matched_poses\": " << ate.matched
    << ", \"ate_rmse_m\": " << num(ate.rmse_m) << ", \"ate_mean_m\": " << num(ate.mean_m)
    << ", \"ate_median_m\": " << num(ate.median_m) << ", \"ate_min_m\": " << num(ate.min_m)
    << ", \"ate_max_m\": " << num(ate.max_m) << ", \"ate_rot_rmse_deg\": " << num(ate.rot_rmse_deg)
    << ", \"rpe_delta\": " << (e.by_time ? num(e.delta_s) : std::to_string(e.delta_frames))
    << ", \"rpe_delta_unit\": \"" << (e.by_time ? "s" : "frames") << "\""
    << ", \"rpe_all_pairs\": " << (e.all_pairs ? "true" : "false")
    << ", \"rpe_error\": \"" << e.rpe_error_name << "\""
    << ", \"rpe_pairs\": " << rpe.pairs << ", \"rpe_trans_rmse_m\": " << num(rpe.trans_rmse_m)
    << ", \"rpe_trans_mean_m\": " << num(rpe.trans_mean_m) << ", \"rpe_trans_max_m\": " << num(rpe.trans_max_m)
    << ", \"rpe_rot_rmse_deg\": " << num(rpe.rot_rmse_deg) << ", \"rpe_rot_mean_deg\": " << num(rpe.rot_mean_deg)
    << ", \"rpe_rot_max_deg\": " << num(rpe.rot_max_deg)
    << ", \"T_gt_est\": {\"t\": [" << num(t.x()) << ", " << num(t.y()) << ", " << num(t.z()) << "], \"q_xyzw\": ["
    << num(q.x()) << ", " << num(q.y()) << ", " << num(q.z()) << ", " << num(q.w()) << "]}}";
  std::cout << o.str() << std::endl;
}

void printText(const EvalOptions& e, const Trajectory& gt, const Trajectory& est, const AteResult& ate, const RpeResult& rpe,
               const std::string& label) {
  char b[512];
  std::cout << "ground truth  " << e.gt_path << " (" << gt.size() << " poses)\n"
            << "estimate      " << e.est_path << " (" << est.size() << " poses)\n";
  std::snprintf(b, sizeof b, "matched       %zu poses (|dt| <= %g s)\n", ate.matched, e.max_dt);
  std::cout << b;
  std::snprintf(b, sizeof b,
                "ATE  rmse %.6f m  mean %.6f  median %.6f  min %.6f  max %.6f  (rotation rmse %.3f deg; SE(3) alignment, no scale)\n",
                ate.rmse_m, ate.mean_m, ate.median_m, ate.min_m, ate.max_m, ate.rot_rmse_deg);
  std::cout << b;
  std::snprintf(b, sizeof b, "RPE  %s: %zu pairs  trans rmse %.6f m  mean %.6f  max %.6f  rot rmse %.3f deg  mean %.3f  max %.3f\n",
                label.c_str(), rpe.pairs, rpe.trans_rmse_m, rpe.trans_mean_m, rpe.trans_max_m, rpe.rot_rmse_deg,
                rpe.rot_mean_deg, rpe.rot_max_deg);
  std::cout << b << std::flush;
}

int runEval(const std::vector<std::string>& argv) {
  if (cli::wantsHelp(argv)) {
    std::cout << kHelp;
    return 0;
  }
  const cli::Args args(argv, {"json", "all-pairs"}, {"gt", "est", "delta-frames", "delta-seconds", "max-dt", "plot", "rpe-error"});
  const EvalOptions e = parseEvalOptions(args);
  if (args.has("plot")) {
    // The plot is the one output: never one of the inputs.
    OutputFiles files;
    files.addInput("--gt", e.gt_path);
    files.addInput("--est", e.est_path);
    files.addOutput("--plot", args.get("plot"), true);
    files.check();
  }
  const Trajectory gt = readTumTrajectory(e.gt_path);
  const Trajectory est = readTumTrajectory(e.est_path);
  checkIncreasingStamps(est, e.est_path);
  const AteResult ate = computeAte(gt, est, e.max_dt);
  const RpeResult rpe = e.by_time ? computeRpeSeconds(gt, est, e.delta_s, e.max_dt, e.rpe_error)
                                  : computeRpeFrames(gt, est, static_cast<int>(e.delta_frames), e.max_dt, e.all_pairs, e.rpe_error);
  std::ostringstream label;
  if (e.by_time) label << e.delta_s << " s";
  else label << e.delta_frames << (e.delta_frames == 1 ? " frame" : " frames") << (e.all_pairs ? ", all pairs" : "");
  if (e.rpe_error == RpeError::kTumScript) label << ", evaluate_rpe.py error";

  if (args.flag("json")) printJson(e, gt, est, ate, rpe);
  else printText(e, gt, est, ate, rpe, label.str());

  if (args.has("plot")) {
    const std::string out = args.get("plot");
    char title[256];
    std::snprintf(title, sizeof title, "%s vs %s: ATE %.4f m (%zu poses), RPE %.4f m / %.3f deg", fs::path(e.est_path).filename().c_str(),
                  fs::path(e.gt_path).filename().c_str(), ate.rmse_m, ate.matched, rpe.trans_rmse_m, rpe.rot_rmse_deg);
    plot(out, gt, est, ate, rpe, "RPE over " + label.str(), title);
    std::cerr << "rgbdvo eval: wrote " << out << "\n";
  }
  return 0;
}

const bool kReg = cli::registerCommand("eval", "ATE and RPE of a trajectory against ground truth", runEval);

}  // namespace
}  // namespace rgbdvo
