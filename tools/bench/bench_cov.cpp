// bench_cov: consistency of the keyframe method's covariance (FrameResult::cov_ref_cur).
//
// For every frame with a covariance, the error of its published increment T_ref_cur (the motion
// from its reference frame, seq ref_seq, to the frame) against the ground truth,
// e = [ (T_true T^-1).translation ; log((T_true T^-1).rotation) ] (the covariance's convention,
// core/robust_motion.hpp), and its normalised estimation error squared NEES = e^T C^-1 e. For a
// consistent 6-DoF estimate E[NEES] = 6 and 95% of the frames fall below chi2_6(0.95) = 12.59.
// Tracked frames and frames carried by the motion prior are counted apart.
//
// Calibration: the covariance is reported as VoParams::cov_scale times the noise model's
// (--cov-scale overrides the parameter set's). A further factor k (C -> k C divides every NEES by
// k) is fitted on the first source (k = its mean NEES / 6) and checked on the others, which did
// not choose it; cov_scale x k is then the calibrated cov_scale for that first source.
// Exit 1 when a source's mean NEES (tracked frames, as reported) is outside [--band-lo, --band-hi].
//
//   build/bin/bench_cov [--synth textured,robot] [--frames 900] [--seed 0] [--cov-scale S]
//                       [--tum ../shared/data/tum_fr1_xyz,../shared/data/tum_fr1_rpy] [--per-frame]
#include "config/config.hpp"
#include "core/odometry.hpp"
#include "core/robust_motion.hpp"
#include "core/trajectory.hpp"
#include "drivers/frame_source.hpp"
#include "drivers/synth_sequence.hpp"
#include "tools/app/cli.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <vector>

using namespace rgbdvo;

namespace {

constexpr double kChi2_6_95 = 12.5916;  // chi-square(6) 95% quantile
constexpr double kChi2_3_95 = 7.8147;   // chi-square(3) 95% quantile

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

// Ground-truth pose at t (linear in translation, slerp in rotation); none outside the trajectory
// or across a gap longer than max_gap_s.
std::optional<Eigen::Isometry3d> interpolate(const Trajectory& gt, double t, double max_gap_s = 0.05) {
  if (gt.empty() || t < gt.front().t_s || t > gt.back().t_s) return std::nullopt;
  const auto it = std::lower_bound(gt.begin(), gt.end(), t, [](const StampedPose& p, double v) { return p.t_s < v; });
  if (it == gt.begin()) return it->T_world_cam;
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  if (b.t_s - a.t_s > max_gap_s) return std::nullopt;
  const double s = (t - a.t_s) / std::max(b.t_s - a.t_s, 1e-12);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(a.T_world_cam.rotation()).slerp(s, Eigen::Quaterniond(b.T_world_cam.rotation())).toRotationMatrix();
  T.translation() = (1 - s) * a.T_world_cam.translation() + s * b.T_world_cam.translation();
  return T;
}

struct Sample {
  double nees = 0, nees_t = 0, nees_r = 0;
  double sigma_t = 0, sigma_r = 0;  // RMS of the three predicted sigmas, m and rad
  double err_t = 0, err_r = 0;      // |error| translation (m), rotation (rad)
};

struct Run {
  std::string name;
  int frames = 0;
  std::vector<Sample> tracked, carried;
  int no_cov = 0, no_gt = 0;
};

Sample sampleOf(const Eigen::Matrix<double, 6, 1>& e, const Eigen::Matrix<double, 6, 6>& C) {
  Sample s;
  s.nees = e.dot(C.ldlt().solve(e));
  s.nees_t = e.head<3>().dot(C.topLeftCorner<3, 3>().ldlt().solve(e.head<3>()));
  s.nees_r = e.tail<3>().dot(C.bottomRightCorner<3, 3>().ldlt().solve(e.tail<3>()));
  s.sigma_t = std::sqrt(C.diagonal().head<3>().mean());
  s.sigma_r = std::sqrt(C.diagonal().tail<3>().mean());
  s.err_t = e.head<3>().norm();
  s.err_r = e.tail<3>().norm();
  return s;
}

// Runs the odometry over `frame(i)` for i < n; gt(seq, utime) gives the camera-to-world truth.
template <class FrameAt, class GtAt>
Run runOdometry(const std::string& name, const CameraIntrinsics& cam, const VoParams& params, int n, FrameAt frameAt, GtAt gtAt,
                bool per_frame) {
  Run run;
  run.name = name;
  Odometry vo(cam, params);
  std::vector<int64_t> utime_of;  // by seq
  for (int i = 0; i < n; ++i) {
    std::optional<Frame> f = frameAt(i);
    if (!f) break;
    const FrameResult r = vo.process(*f);
    ++run.frames;
    if (utime_of.size() <= r.seq) utime_of.resize(r.seq + 1, -1);
    utime_of[r.seq] = r.utime;
    if (r.status == VoStatus::kFirstFrame || r.status == VoStatus::kBadFrame) continue;
    if (!r.cov_valid) {
      ++run.no_cov;
      continue;
    }
    if (r.ref_seq >= utime_of.size() || utime_of[r.ref_seq] < 0) {
      ++run.no_gt;
      continue;
    }
    const auto g_ref = gtAt(r.ref_seq, utime_of[r.ref_seq]);
    const auto g_cur = gtAt(r.seq, r.utime);
    if (!g_ref || !g_cur) {
      ++run.no_gt;
      continue;
    }
    const Eigen::Isometry3d T_true = g_ref->inverse() * *g_cur;
    const Sample s = sampleOf(motionError(T_true, r.T_ref_cur), r.cov_ref_cur);
    (r.status == VoStatus::kSuccess ? run.tracked : run.carried).push_back(s);
    if (per_frame)
      std::printf("  %s frame %llu ref %llu %s nees %.2f (t %.2f r %.2f) err %.2f mm %.3f deg sigma %.2f mm %.3f deg\n", name.c_str(),
                  static_cast<unsigned long long>(r.seq), static_cast<unsigned long long>(r.ref_seq), toString(r.status), s.nees, s.nees_t,
                  s.nees_r, 1e3 * s.err_t, s.err_r * 180 / M_PI, 1e3 * s.sigma_t, s.sigma_r * 180 / M_PI);
    if (i % 150 == 149) std::cerr << "[bench_cov] " << name << ": frame " << i + 1 << "\n";
  }
  return run;
}

double meanNees(const std::vector<Sample>& v) {
  double m = 0;
  for (const Sample& s : v) m += s.nees / static_cast<double>(v.size());
  return m;
}

void report(const std::string& label, const std::vector<Sample>& v, double k) {
  if (v.empty()) {
    std::printf("    %-8s none\n", label.c_str());
    return;
  }
  std::vector<double> nees;
  double mean = 0, mt = 0, mr = 0, in = 0, in_t = 0, in_r = 0, st = 0, sr = 0, et = 0, er = 0;
  const double n = static_cast<double>(v.size());
  for (const Sample& s : v) {
    nees.push_back(s.nees / k);
    mean += s.nees / k / n;
    mt += s.nees_t / k / n;
    mr += s.nees_r / k / n;
    in += (s.nees / k < kChi2_6_95) / n;
    in_t += (s.nees_t / k < kChi2_3_95) / n;
    in_r += (s.nees_r / k < kChi2_3_95) / n;
    st += s.sigma_t * s.sigma_t / n;
    sr += s.sigma_r * s.sigma_r / n;
    et += s.err_t * s.err_t / n;
    er += s.err_r * s.err_r / n;
  }
  std::sort(nees.begin(), nees.end());
  std::printf("    %-8s %5zu frames  mean NEES %7.2f (expected 6)  median %6.2f  inside chi2_6 95%% bound %5.1f%%   "
              "translation: mean %6.2f (3) inside %5.1f%%  rotation: mean %6.2f (3) inside %5.1f%%   "
              "RMS error %.2f mm %.3f deg, RMS predicted sigma %.2f mm %.3f deg\n",
              label.c_str(), v.size(), mean, nees[nees.size() / 2], 100 * in, mt, 100 * in_t, mr, 100 * in_r, 1e3 * std::sqrt(et / 3),
              std::sqrt(er / 3) * 180 / M_PI, 1e3 * std::sqrt(st * k), std::sqrt(sr * k) * 180 / M_PI);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const cli::Args a(std::vector<std::string>(argv + 1, argv + argc), {"per-frame"}, {"synth", "frames", "seed", "tum", "params", "band-lo", "band-hi", "cov-scale"});
    const std::vector<std::string> scenarios = splitList(a.get("synth", "textured,robot"));
    const std::vector<std::string> tums = splitList(a.get("tum", ""));
    const int frames = static_cast<int>(a.getInt("frames", 900, 1, 100000));
    const uint64_t seed = a.getUnsigned64("seed", 0);
    const std::string pname = a.get("params", kDefaultParams);
    const double band_lo = a.getDouble("band-lo", 2.0), band_hi = a.getDouble("band-hi", 18.0);
    VoParams params = resolveParams(pname);
    if (a.has("cov-scale")) params.cov_scale = a.getDouble("cov-scale", params.cov_scale);
    if (const std::string e = validate(params); !e.empty()) {
      std::cerr << "bench_cov: " << e << "\n";
      return 2;
    }
    if (params.vo_method() != VoMethod::kKeyframe) {
      std::cerr << "bench_cov: --params " << pname << ": the covariance is the keyframe method's (method: keyframe expected)\n";
      return 2;
    }
    const bool per_frame = a.flag("per-frame");
    std::vector<Run> runs;
    for (const std::string& sc : scenarios) {
      synth::SequenceOptions o;
      o.frames = frames;
      o.seed = seed;
      synth::Sequence seq(sc, o);
      runs.push_back(runOdometry(
          "synth:" + sc, seq.camera(), params, seq.size(), [&](int i) { return std::optional<Frame>(seq.frame(i)); },
          [&](uint64_t s, int64_t) { return std::optional<Eigen::Isometry3d>(seq.pose(static_cast<int>(s))); }, per_frame));
    }
    for (const std::string& dir : tums) {
      const std::filesystem::path gt_path = std::filesystem::path(dir) / "groundtruth.txt";
      if (!std::filesystem::exists(gt_path)) {
        std::printf("tum:%s: skipped (%s not found)\n", dir.c_str(), gt_path.string().c_str());
        continue;
      }
      const Trajectory gt = readTumTrajectory(gt_path.string());
      auto src = openSource("tum:" + dir);
      runs.push_back(runOdometry(
          "tum:" + std::filesystem::path(dir).filename().string(), src->camera(), params, 1 << 30,
          [&](int) -> std::optional<Frame> {
            for (;;) {
              SourceItem it = src->next();
              if (it.kind == SourceItem::Kind::kFrame) return std::move(it.frame);
              if (it.kind == SourceItem::Kind::kBadFrame) continue;
              if (it.kind == SourceItem::Kind::kFailed) throw std::runtime_error(it.error);
              return std::nullopt;
            }
          },
          [&](uint64_t, int64_t utime) { return interpolate(gt, 1e-6 * static_cast<double>(utime)); }, per_frame));
    }
    if (runs.empty()) return 0;
    const double k = runs.front().tracked.empty() ? 1.0 : meanNees(runs.front().tracked) / 6.0;
    std::printf("bench_cov: params %s, cov_scale %g, seed %llu; NEES of T_ref_cur's error against the ground truth (left perturbation, [t; rot])\n",
                pname.c_str(), params.cov_scale, static_cast<unsigned long long>(seed));
    std::printf("  scale k fitted on %s (tracked frames): %.4g (covariance x k makes its mean NEES 6: cov_scale %.4g)\n", runs.front().name.c_str(), k,
                k * params.cov_scale);
    int outside = 0;
    for (size_t i = 0; i < runs.size(); ++i) {
      const Run& r = runs[i];
      std::printf("  %s: %d frames, %zu tracked, %zu carried by the prior, %d without covariance, %d without ground truth\n", r.name.c_str(),
                  r.frames, r.tracked.size(), r.carried.size(), r.no_cov, r.no_gt);
      std::printf("   covariance as reported (cov_scale %g):\n", params.cov_scale);
      report("tracked", r.tracked, 1.0);
      report("carried", r.carried, 1.0);
      std::printf("   covariance x %.4g%s:\n", k, i == 0 ? " (fitted here)" : " (fitted on the first source, checked here)");
      report("tracked", r.tracked, k);
      const double m = r.tracked.empty() ? 0 : meanNees(r.tracked);
      const bool in = m >= band_lo && m <= band_hi;
      if (!r.tracked.empty() && !in) ++outside;
      std::printf("   mean NEES as reported %.2f %s the band [%g, %g]\n", m, in ? "inside" : "OUTSIDE", band_lo, band_hi);
    }
    return outside ? 1 : 0;
  } catch (const cli::UsageError& e) {
    std::cerr << "bench_cov: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bench_cov: error: " << e.what() << "\n";
    return 1;
  }
}
