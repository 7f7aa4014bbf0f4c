// bench_hard: the odometry on a sequence made hard in memory (dimmed, flashing, blurred, depth
// blacked out, frozen camera, decimated), against the same sequence clean.
//
// One pass over a TUM folder (or a rendered synthetic scenario, cached as a TUM folder like
// bench_vo's) decodes every frame once; each frame goes unchanged to the clean runs and, after
// the perturbations, to the perturbed runs. Every run is rgbdvo::Odometry::process() on its own
// Odometry (one per seed, the seed being VoParams::seed), as bench_vo does. Per run: ATE RMSE
// (SE(3)-aligned, core/metrics against the folder's groundtruth.txt), failed frames (status not
// success; the first frame is not counted), keyframes; per variant the median and range over the
// seeds and the ratio of the median ATE to the clean run's.
//
// Frame numbers in the perturbation ranges are the source's 0-based frame indices, inclusive
// ranges, before --every decimates. Perturbations of one variant are applied in a fixed order:
// freeze, depth-zero, dim, flash, blur.
#include "config/config.hpp"
#include "core/stopwatch.hpp"
#include "core/metrics.hpp"
#include "core/odometry.hpp"
#include "core/trajectory.hpp"
#include "drivers/frame_source.hpp"
#include "drivers/synth_sequence.hpp"
#include "drivers/synth_source.hpp"
#include "tools/app/cli.hpp"

#include <opencv2/imgproc.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

const char* kUsage =
    "usage: bench_hard (--tum DIR | --synth SCENARIO) [perturbations] [options]\n"
    "source:\n"
    "  --tum DIR            TUM folder (a bare name is also looked up under $RGBDVO_DATA, else ../shared/data)\n"
    "  --synth SCENARIO     rendered scenario (rgbdvo synth --list; low-texture is the bare wall), rendered\n"
    "                       once into --synth-cache as SCENARIO-fFRAMES-sSEED and replayed from there\n"
    "  --frames N           synth: frames to render (default the scenario's); TUM: only the first N frames\n"
    "  --synth-seed S       seed of the rendered frames (default 0)\n"
    "  --synth-cache DIR    default $RGBDVO_SYNTH_CACHE, else /work/synth\n"
    "  --camera P|FILE      camera preset or YAML file, as rgbdvo run (default: the source's own choice;\n"
    "                       TUM fr1/fr2/fr3 folders get that sensor's pinhole from their name)\n"
    "perturbations (repeatable, combinable; a-b = source frames a..b inclusive, 0-based):\n"
    "  --dim G:a-b          every RGB value times G, rounded down (saturating at 255); depth untouched\n"
    "  --flash G:a-b[:P]    blocks of P frames (default 1) alternately times G and times 1/G, rounded down\n"
    "  --blur K:a-b[:DEG]   linear motion blur, a normalised line kernel of K px at DEG degrees (default 0:\n"
    "                       horizontal) on the RGB image; depth untouched\n"
    "  --depth-zero a-b     depth all zero\n"
    "  --freeze a-b         frames a..b carry copies of frame a-1's images; their stamps keep advancing\n"
    "  --every N            process every Nth source frame (clean and perturbed alike; default 1)\n"
    "  --separately         one perturbed variant per perturbation (default: all in one variant)\n"
    "options:\n"
    "  --params NAME|FILE   parameter set (keyframe, manual, op1, op2 or YAML; default keyframe)\n"
    "  --method M           keyframe or paper\n"
    "  --seeds LIST         N (= 1-N), A-B or a comma list (default 1-5)\n"
    "  --csv FILE           one row per run\n"
    "  --dump-traj DIR      each run's trajectory, TUM format: VARIANT__sSEED.txt, and its per-frame status\n"
    "                       (source frame index, status, keyframe, reason): VARIANT__sSEED.status.txt\n";

using Clock = std::chrono::steady_clock;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string fmt(double v, int prec = 4) {
  if (std::isnan(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

/// "median [min-max]" (just the value when all agree).
std::string rangeText(const std::vector<double>& v, int prec) {
  if (v.empty()) return "-";
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  if (*lo == *hi) return fmt(*lo, prec);
  return fmt(median(v), prec) + " [" + fmt(*lo, prec) + "-" + fmt(*hi, prec) + "]";
}

std::vector<std::string> splitOn(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) out.push_back(item);
  if (!s.empty() && s.back() == sep) out.push_back("");
  return out;
}

std::string fileSafe(std::string s) {
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) c = '-';
  return s;
}

long long parseInt(const std::string& s, const std::string& what) {
  size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (s.empty() || used != s.size() || !(std::isdigit(static_cast<unsigned char>(s[0])) || s[0] == '-'))
    throw cli::UsageError(what + ": '" + s + "' is not an integer");
  return v;
}

double parseReal(const std::string& s, const std::string& what) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (s.empty() || used != s.size() || !std::isfinite(v)) throw cli::UsageError(what + ": '" + s + "' is not a number");
  return v;
}

// ---------------------------------------------------------------------------- perturbations

struct Perturbation {
  enum class Kind { kDim, kFlash, kBlur, kDepthZero, kFreeze } kind;
  std::string text;  // as given, for labels: "dim 0.15:50-120"
  double gain = 1;   // dim, flash
  int period = 1;    // flash
  int kernel = 0;    // blur
  double angle_deg = 0;
  long long a = 0, b = 0;
  cv::Mat lut, lut_inv;  // dim and flash: value -> floor(value * gain), saturated
  cv::Mat blur_kernel;

  bool covers(long long i) const { return i >= a && i <= b; }
};

/// "a-b" (0 <= a <= b).
void parseRange(const std::string& s, const std::string& what, long long* a, long long* b) {
  const auto d = s.find('-');
  if (d == std::string::npos) throw cli::UsageError(what + ": '" + s + "': expected a frame range a-b");
  *a = parseInt(s.substr(0, d), what + " range start");
  *b = parseInt(s.substr(d + 1), what + " range end");
  if (*a < 0 || *b < *a) throw cli::UsageError(what + ": '" + s + "': expected 0 <= a <= b");
}

cv::Mat gainLut(double g) {
  cv::Mat lut(1, 256, CV_8U);
  for (int v = 0; v < 256; ++v) lut.at<uchar>(v) = static_cast<uchar>(std::min(255.0, std::floor(v * g)));
  return lut;
}

Perturbation parsePerturbation(const std::string& opt, const std::string& value) {
  Perturbation p{};
  p.text = opt + " " + value;
  const std::string what = "--" + opt + " " + value;
  const auto parts = splitOn(value, ':');
  if (opt == "dim" || opt == "flash") {
    p.kind = opt == "dim" ? Perturbation::Kind::kDim : Perturbation::Kind::kFlash;
    const size_t n_max = opt == "dim" ? 2 : 3;
    if (parts.size() < 2 || parts.size() > n_max)
      throw cli::UsageError(what + ": expected " + (opt == "dim" ? "G:a-b" : "G:a-b or G:a-b:P"));
    p.gain = parseReal(parts[0], what + " gain");
    if (!(p.gain > 0)) throw cli::UsageError(what + ": the gain must be > 0");
    parseRange(parts[1], what, &p.a, &p.b);
    if (parts.size() == 3) {
      p.period = static_cast<int>(parseInt(parts[2], what + " period"));
      if (p.period < 1) throw cli::UsageError(what + ": the period must be >= 1 frame");
    }
    p.lut = gainLut(p.gain);
    p.lut_inv = gainLut(1.0 / p.gain);
  } else if (opt == "blur") {
    p.kind = Perturbation::Kind::kBlur;
    if (parts.size() < 2 || parts.size() > 3) throw cli::UsageError(what + ": expected K:a-b or K:a-b:DEG");
    const long long k = parseInt(parts[0], what + " kernel");
    if (k < 2 || k > 255) throw cli::UsageError(what + ": the kernel must be 2..255 px");
    p.kernel = static_cast<int>(k);
    parseRange(parts[1], what, &p.a, &p.b);
    if (parts.size() == 3) p.angle_deg = parseReal(parts[2], what + " angle");
    // A line of K px through the centre of a K x K (odd) kernel, drawn anti-aliased, normalised.
    const int n = p.kernel | 1;
    cv::Mat k32 = cv::Mat::zeros(n, n, CV_32F);
    const double c = (n - 1) / 2.0, h = (p.kernel - 1) / 2.0, t = p.angle_deg * M_PI / 180.0;
    const int shift = 8;
    const double s = 1 << shift;
    cv::line(k32, cv::Point(cvRound((c - h * std::cos(t)) * s), cvRound((c + h * std::sin(t)) * s)),
             cv::Point(cvRound((c + h * std::cos(t)) * s), cvRound((c - h * std::sin(t)) * s)), cv::Scalar(1.0), 1, cv::LINE_AA, shift);
    const double sum = cv::sum(k32)[0];
    if (!(sum > 0)) throw cli::UsageError(what + ": empty blur kernel");
    p.blur_kernel = k32 / sum;
  } else {
    p.kind = opt == "depth-zero" ? Perturbation::Kind::kDepthZero : Perturbation::Kind::kFreeze;
    if (parts.size() != 1) throw cli::UsageError(what + ": expected a frame range a-b");
    parseRange(parts[0], what, &p.a, &p.b);
    if (p.kind == Perturbation::Kind::kFreeze && p.a < 1)
      throw cli::UsageError(what + ": a frozen range needs a frame before it (a >= 1)");
  }
  return p;
}

/// One sequence variant: the clean one (no perturbations) or a set of perturbations.
struct Variant {
  std::string label;
  std::vector<Perturbation> ps;
  std::map<long long, Frame> held;  // freeze: a-1 -> the images frames a..b carry

  /// Source frame `i` (already decoded) as this variant sees it. Never writes into `f`'s images.
  Frame apply(const Frame& f, long long i) {
    for (const auto& p : ps)
      if (p.kind == Perturbation::Kind::kFreeze && i == p.a - 1) held[p.a - 1] = f;
    if (ps.empty()) return f;
    Frame out = f;
    for (const auto& p : ps)
      if (p.kind == Perturbation::Kind::kFreeze && p.covers(i)) {
        const Frame& h = held.at(p.a - 1);
        out.rgb = h.rgb;
        out.depth = h.depth;
      }
    for (const auto& p : ps)
      if (p.kind == Perturbation::Kind::kDepthZero && p.covers(i)) {
        // A new buffer: assigning cv::Mat::zeros (a MatExpr) to out.depth would write into the
        // source frame's buffer, which the clean runs share.
        out.depth = cv::Mat(out.depth.size(), out.depth.type(), cv::Scalar(0));
      }
    for (const auto& p : ps) {
      if (!p.covers(i)) continue;
      if (p.kind == Perturbation::Kind::kDim || p.kind == Perturbation::Kind::kFlash) {
        const bool inverse = p.kind == Perturbation::Kind::kFlash && ((i - p.a) / p.period) % 2 == 1;
        cv::Mat dst;
        cv::LUT(out.rgb, inverse ? p.lut_inv : p.lut, dst);
        out.rgb = dst;
      }
    }
    for (const auto& p : ps)
      if (p.kind == Perturbation::Kind::kBlur && p.covers(i)) {
        cv::Mat dst;
        cv::filter2D(out.rgb, dst, -1, p.blur_kernel, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
        out.rgb = dst;
      }
    return out;
  }

  bool perturbs(long long i) const {
    for (const auto& p : ps)
      if (p.covers(i)) return true;
    return false;
  }
  long long lastPerturbed() const {
    long long m = -1;
    for (const auto& p : ps) m = std::max(m, p.b);
    return m;
  }
};

// ------------------------------------------------------------------------------------ runs

struct Run {
  Run(const CameraIntrinsics& cam, const VoParams& p) : odo(cam, p) {}
  Odometry odo;
  uint64_t seed = 0;
  Trajectory est;
  std::vector<double> ms;
  std::vector<std::string> log;  // per processed frame: "source_index status reason"
  std::map<std::string, int> failures;  // status name -> frames
  int failed = 0, failed_in = 0, failed_after = 0, keyframes = 0;
  double ate = kNaN;

  void step(const Frame& f, long long i, bool perturbed, bool after) {
    const auto t0 = Clock::now();
    const FrameResult r = odo.process(f);
    ms.push_back(msSince(t0));
    log.push_back(std::to_string(i) + " " + toString(r.status) + (r.is_keyframe ? " keyframe" : "") + (r.reason.empty() ? "" : " " + r.reason));
    est.push_back({r.utime * 1e-6, r.T_world_cur});
    if (r.is_keyframe) ++keyframes;
    if (r.status != VoStatus::kSuccess && r.status != VoStatus::kFirstFrame) {
      ++failed;
      ++failures[toString(r.status)];
      if (perturbed) ++failed_in;
      if (after) ++failed_after;
    }
  }
};

// ------------------------------------------------------------------------------- sources

/// The value of `key: value` in a synth.yaml, or "".
std::string yamlValue(const fs::path& file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + ":", 0) == 0) {
      std::string v = line.substr(key.size() + 1);
      v.erase(0, v.find_first_not_of(' '));
      v = v.substr(0, v.find_first_of(" #"));
      return v;
    }
  return "";
}

/// The cached TUM folder of a scenario (the same layout and names as bench_vo's cache),
/// rendered first when absent.
fs::path synthFolder(const std::string& scenario, int frames, uint64_t seed, const fs::path& cache) {
  const fs::path dir = cache / (scenario + "-f" + std::to_string(frames) + "-s" + std::to_string(seed));
  const fs::path meta = dir / "synth.yaml";
  if (fs::exists(dir)) {
    if (yamlValue(meta, "scenario") == scenario && yamlValue(meta, "frames") == std::to_string(frames) &&
        yamlValue(meta, "seed") == std::to_string(seed))
      return dir;
    throw cli::UsageError(dir.string() + ": exists but its synth.yaml does not say scenario " + scenario + ", frames " +
                          std::to_string(frames) + ", seed " + std::to_string(seed) + " (remove it to render again)");
  }
  fs::create_directories(cache);
  const fs::path tmp = cache / (dir.filename().string() + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  synth::SequenceOptions o;
  o.frames = frames;
  o.seed = seed;
  const auto t0 = Clock::now();
  std::cerr << "[bench_hard] rendering synth:" << scenario << " (" << frames << " frames, seed " << seed << ") into " << dir << "\n";
  synth::Sequence seq(scenario, o);
  synth::writeTumFolder(seq, tmp.string(), [&](int done, int total) {
    if (done % 150 == 0 || done == total) std::cerr << "[bench_hard]   rendered " << done << "/" << total << "\n";
  });
  fs::rename(tmp, dir);
  std::cerr << "[bench_hard]   done in " << static_cast<int>(msSince(t0) / 1000) << " s\n";
  return dir;
}

std::vector<uint64_t> parseSeeds(const std::string& s) {
  std::vector<uint64_t> out;
  const std::string what = "--seeds";
  if (s.find(',') != std::string::npos) {
    for (const auto& x : splitOn(s, ',')) {
      const long long v = parseInt(x, what);
      if (v < 0) throw cli::UsageError(what + ": '" + x + "': expected a seed >= 0");
      out.push_back(static_cast<uint64_t>(v));
    }
  } else if (s.find('-') != std::string::npos) {
    long long a = 0, b = 0;
    parseRange(s, what, &a, &b);
    for (long long v = a; v <= b; ++v) out.push_back(static_cast<uint64_t>(v));
  } else {
    const long long n = parseInt(s, what);
    if (n < 1) throw cli::UsageError(what + ": '" + s + "': expected N >= 1, A-B or a comma list");
    for (long long v = 1; v <= n; ++v) out.push_back(static_cast<uint64_t>(v));
  }
  if (out.empty() || out.size() > 1000) throw cli::UsageError(what + ": '" + s + "': expected 1 to 1000 seeds");
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const auto t_start = Clock::now();
    const std::vector<std::string> repeatable = {"dim", "flash", "blur", "depth-zero", "freeze"};
    cli::Args args(std::vector<std::string>(argv + 1, argv + argc), {"help", "separately"},
                   {"tum", "synth", "frames", "synth-seed", "synth-cache", "camera", "every", "params", "method", "seeds", "csv",
                    "dump-traj"},
                   repeatable);
    if (args.flag("help")) {
      std::cout << kUsage;
      return 0;
    }
    if (!args.positional().empty()) throw cli::UsageError("unexpected argument '" + args.positional()[0] + "'");
    if (args.has("tum") == args.has("synth")) throw cli::UsageError("expected one source: --tum DIR or --synth SCENARIO");

    // Parameters, as rgbdvo run resolves them.
    VoParams base;
    try {
      base = resolveParams(args.get("params", "keyframe"));
    } catch (const std::exception& e) {
      throw cli::UsageError(std::string("--params: ") + e.what());
    }
    if (args.has("method")) {
      VoMethod m;
      if (!parseMethod(args.get("method"), &m)) throw cli::UsageError("--method = '" + args.get("method") + "': expected keyframe or paper");
      selectMethod(&base, m);
    }
    if (const std::string e = validate(base); !e.empty()) throw cli::UsageError("parameters: " + e);
    const std::vector<uint64_t> seeds = parseSeeds(args.get("seeds", "1-5"));
    const long long every = args.getInt("every", 1, 1, 1000000);
    const long long frames_opt = args.getInt("frames", 0, 0, std::numeric_limits<int>::max());

    SourceOptions so;
    if (args.has("camera")) {
      const std::string c = args.get("camera");
      if (fs::exists(c) || c.find(".yaml") != std::string::npos || c.find(".yml") != std::string::npos) {
        so.camera_file = c;
        loadCameraFile(c);
      } else {
        try {
          CameraIntrinsics::preset(c);
        } catch (const std::invalid_argument& e) {
          throw cli::UsageError(std::string("--camera: ") + e.what());
        }
        so.camera_preset = c;
      }
    }

    // Perturbations, in the order given; variants: clean, then one (or one per perturbation).
    std::vector<Perturbation> ps;
    for (const auto& opt : repeatable)
      for (const auto& v : args.all(opt)) ps.push_back(parsePerturbation(opt, v));
    std::vector<Variant> variants(1);
    variants[0].label = "clean";
    if (args.flag("separately")) {
      for (const auto& p : ps) variants.push_back(Variant{p.text, {p}, {}});
    } else if (!ps.empty()) {
      Variant v;
      for (const auto& p : ps) {
        v.label += (v.label.empty() ? "" : " + ") + p.text;
        v.ps.push_back(p);
      }
      variants.push_back(std::move(v));
    }

    // Source folder.
    fs::path dir;
    std::string source_name;
    if (args.has("synth")) {
      const std::string sc = args.get("synth");
      const auto known = synthScenarioNames();
      if (std::find(known.begin(), known.end(), sc) == known.end()) {
        std::string k;
        for (const auto& n : known) k += (k.empty() ? "" : ", ") + n;
        throw cli::UsageError("--synth: unknown scenario '" + sc + "' (known: " + k + ")");
      }
      const long long sseed = args.getInt("synth-seed", 0, 0, std::numeric_limits<long long>::max());
      int n = static_cast<int>(frames_opt);
      if (n == 0) n = static_cast<int>(synthGroundTruth(sc, 0, static_cast<uint64_t>(sseed)).size());
      const char* env_cache = std::getenv("RGBDVO_SYNTH_CACHE");
      const fs::path cache = args.get("synth-cache", env_cache ? env_cache : "/work/synth");
      dir = synthFolder(sc, n, static_cast<uint64_t>(sseed), cache);
      source_name = "synth:" + sc + " (" + std::to_string(n) + " frames, seed " + std::to_string(sseed) + ")";
    } else {
      dir = args.get("tum");
      if (!fs::exists(dir) && dir.is_relative()) {
        const char* env_data = std::getenv("RGBDVO_DATA");
        const fs::path alt = fs::path(env_data ? env_data : "../shared/data") / dir;
        if (fs::exists(alt)) dir = alt;
      }
      if (!fs::is_directory(dir)) throw cli::UsageError("--tum " + args.get("tum") + ": expected a TUM folder (not found)");
      source_name = dir.filename().string();
    }
    const fs::path gt_file = dir / "groundtruth.txt";
    if (!fs::exists(gt_file)) throw std::runtime_error(gt_file.string() + ": not found (ATE needs the folder's ground truth)");
    const Trajectory gt = readTumTrajectory(gt_file.string());

    auto src = openSource("tum:" + dir.string(), so);
    const CameraIntrinsics cam = src->camera();
    const std::string src_how = src->describe();
    const int64_t n_src = src->frameCount();
    const long long n_avail = frames_opt > 0 && n_src > 0 ? std::min<long long>(frames_opt, n_src) : (n_src > 0 ? n_src : frames_opt);
    for (const auto& p : ps)
      if (n_avail > 0 && p.b >= n_avail)
        throw cli::UsageError("--" + p.text + ": the range ends past the sequence's last frame " + std::to_string(n_avail - 1));

    std::vector<std::vector<std::unique_ptr<Run>>> runs(variants.size());
    for (auto& rs : runs)
      for (uint64_t sd : seeds) {
        VoParams p = base;
        p.seed = sd;
        rs.push_back(std::make_unique<Run>(cam, p));
        rs.back()->seed = sd;
      }

    std::ofstream csv;
    if (args.has("csv")) {
      csv.open(args.get("csv"));
      if (!csv) throw std::runtime_error(args.get("csv") + ": cannot open for writing");
      csv << "source,variant,seed,frames,every,ate_m,ratio_to_clean,failed,failed_in_perturbed,failed_after_perturbed,keyframes,ms_median,"
             "statuses\n";
    }
    const std::string dump = args.get("dump-traj");
    if (!dump.empty()) fs::create_directories(dump);

    // The pass: decode once, feed every variant's runs.
    long long i = 0, processed = 0;
    int bad = 0;
    const auto t0 = Clock::now();
    for (;; ++i) {
      if (frames_opt > 0 && i >= frames_opt) break;
      SourceItem it = src->next();
      if (it.kind == SourceItem::Kind::kBadFrame) {
        if (bad++ == 0) std::cerr << "[bench_hard] warning: " << it.error << "\n";
        continue;
      }
      if (it.kind != SourceItem::Kind::kFrame) {
        if (it.kind == SourceItem::Kind::kFailed) throw std::runtime_error(it.error);
        break;
      }
      const bool take = i % every == 0;
      // The clean runs and every variant share the decoded images: none may write into them.
      const cv::Scalar sum_rgb = cv::sum(it.frame.rgb), sum_depth = cv::sum(it.frame.depth);
      for (size_t v = 0; v < variants.size(); ++v) {
        Frame f = variants[v].apply(it.frame, i);  // also records frames a freeze holds
        if (!take) continue;
        if (every > 1) f.seq = static_cast<uint64_t>(i / every);
        const bool in = variants[v].perturbs(i);
        const bool after = !variants[v].ps.empty() && i > variants[v].lastPerturbed();
        for (auto& r : runs[v]) r->step(f, i, in, after);
      }
      if (cv::sum(it.frame.rgb) != sum_rgb || cv::sum(it.frame.depth) != sum_depth)
        throw std::logic_error("source frame " + std::to_string(i) + " was modified while the runs used it");
      if (take) ++processed;
      if (processed % 150 == 0 && take)
        std::cerr << "[bench_hard] frame " << i << " (" << static_cast<int>(msSince(t0) / 1000) << " s)\n";
    }
    if (bad) std::cerr << "[bench_hard] " << bad << " unreadable frames skipped\n";

    // Metrics.
    for (auto& rs : runs)
      for (auto& r : rs) {
        try {
          r->ate = computeAte(gt, r->est).rmse_m;
        } catch (const std::exception& e) {
          std::cerr << "[bench_hard] ATE not computed: " << e.what() << "\n";
        }
      }
    auto ates = [&](size_t v) {
      std::vector<double> a;
      for (const auto& r : runs[v]) a.push_back(r->ate);
      return a;
    };
    const double clean_med = median(ates(0));

    std::printf("# bench_hard\n\nsource: %s; %s\n", source_name.c_str(), src_how.c_str());
    std::printf("params: %s, method %s | seeds %s | every %lld | %lld frames processed of %lld | gt %zu poses\n\n",
                args.get("params", "keyframe").c_str(), base.vo_method() == VoMethod::kPaper ? "paper" : "keyframe",
                args.get("seeds", "1-5").c_str(), every, processed, i, gt.size());
    std::printf("| variant | ATE m median [min-max] | x clean | failed | in perturbed | after perturbed | keyframes | ms/frame med | failures (all seeds) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    for (size_t v = 0; v < variants.size(); ++v) {
      std::vector<double> failed, in, after, kf, ms;
      std::map<std::string, int> why;
      for (const auto& r : runs[v]) {
        failed.push_back(r->failed);
        in.push_back(r->failed_in);
        after.push_back(r->failed_after);
        kf.push_back(r->keyframes);
        ms.insert(ms.end(), r->ms.begin(), r->ms.end());
        for (const auto& [k, n] : r->failures) why[k] += n;
      }
      std::string why_text;
      for (const auto& [k, n] : why) why_text += (why_text.empty() ? "" : ", ") + k + " " + std::to_string(n);
      const bool clean = variants[v].ps.empty();
      std::printf("| %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", variants[v].label.c_str(), rangeText(ates(v), 4).c_str(),
                  fmt(median(ates(v)) / clean_med, 2).c_str(), rangeText(failed, 0).c_str(), clean ? "-" : rangeText(in, 0).c_str(),
                  clean ? "-" : rangeText(after, 0).c_str(), rangeText(kf, 0).c_str(), fmt(median(ms), 1).c_str(),
                  why_text.empty() ? "-" : why_text.c_str());
      for (size_t s = 0; s < runs[v].size(); ++s) {
        const Run& r = *runs[v][s];
        if (csv) {
          std::string st;
          for (const auto& [k, n] : r.failures) st += (st.empty() ? "" : " ") + k + "=" + std::to_string(n);
          csv << '"' << source_name << "\",\"" << variants[v].label << "\"," << r.seed << "," << r.est.size() << "," << every << ","
              << fmt(r.ate, 6) << "," << fmt(r.ate / runs[0][s]->ate, 4) << "," << r.failed << "," << (clean ? 0 : r.failed_in) << ","
              << (clean ? 0 : r.failed_after) << "," << r.keyframes << "," << fmt(median(r.ms), 3) << ",\"" << st << "\"\n";
        }
        if (!dump.empty()) {
          const fs::path stem = fs::path(dump) / (fileSafe(variants[v].label) + "__s" + std::to_string(r.seed));
          writeTumTrajectory(stem.string() + ".txt", r.est);
          std::ofstream st(stem.string() + ".status.txt");
          for (const auto& l : r.log) st << l << "\n";
          if (!st) throw std::runtime_error(stem.string() + ".status.txt: cannot write");
        }
      }
    }
    std::printf("\nfailed: frames whose status is not success (the first frame not counted); x clean: median ATE over the clean run's;\n"
                "in / after perturbed: failures on perturbed frames / after the last perturbed frame.\n");
    std::printf("(bench_hard: %.0f s wall)\n", msSince(t_start) / 1000);
    return 0;
  } catch (const cli::UsageError& e) {
    std::cerr << "bench_hard: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bench_hard: error: " << e.what() << "\n";
    return 1;
  }
}
