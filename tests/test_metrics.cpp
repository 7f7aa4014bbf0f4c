// Trajectory metrics: association rules, ATE/RPE on constructed trajectories with known errors,
// evo's figures on the reference trajectories, and the `rgbdvo eval` command.
#include "core/metrics.hpp"
#include "core/trajectory.hpp"
#include "test_support.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <string>
#include <sys/wait.h>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Isometry3d pose(const Eigen::Vector3d& t, const Eigen::Vector3d& rotvec = Eigen::Vector3d::Zero()) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (rotvec.norm() > 0) T.linear() = Eigen::AngleAxisd(rotvec.norm(), rotvec.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

/// A smooth 3-D camera path with rotation, `n` poses at `rate_hz` from t0.
Trajectory smoothPath(size_t n, double rate_hz, double t0 = 100.0) {
  Trajectory tr;
  for (size_t i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / rate_hz;
    tr.push_back({t0 + s, pose({std::sin(s), 0.5 * std::cos(0.7 * s), 0.3 * s}, {0.2 * std::sin(s), 0.1 * s, 0.3 * std::cos(0.5 * s)})});
  }
  return tr;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

/// Runs a shell command; returns (exit code, stdout).
std::pair<int, std::string> run(const std::string& cmd) {
  std::string out;
  FILE* p = popen((cmd + " 2>/dev/null").c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

/// Value of a numeric key in our flat JSON output.
double jsonNumber(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\": (-?[0-9.eE+-]+)");
  std::smatch m;
  if (!std::regex_search(json, m, re)) FAIL("key " << key << " not in " << json);
  return std::stod(m[1]);
}

std::string q(const std::string& s) { return "'" + s + "'"; }

}  // namespace

TEST_CASE("associate matches each pose of the shorter trajectory to the nearest stamp within max_dt as evo does") {
  Trajectory gt, est;
  for (int i = 0; i < 10; ++i) gt.push_back({(100 + i) / 100.0, pose({0.0 + i, 0, 0})});
  // 1.0149 -> gt 1.01 (0.0049) vs 1.02 (0.0051); 1.5 has nothing within 0.02; 1.03 exact;
  // 0.9801 is 0.0199 before gt 1.0 (kept); 1.1099 is 0.0199 after gt 1.09 (kept);
  // 1.12 is 0.03 after the last (dropped). Two estimate poses may share a gt pose (evo does that).
  for (double t : {0.9801, 1.0149, 1.03, 1.0301, 1.5, 1.1099, 1.12}) est.push_back({t, pose({0, 0, 0})});
  const IndexPairs p = associate(gt, est, 0.02);
  const IndexPairs expected = {{0, 0}, {1, 1}, {3, 2}, {3, 3}, {9, 5}};
  CHECK(p == expected);
  CHECK(associate(gt, est, 0.0).size() == 1);  // only the exact 1.03

  SECTION("the ground truth is iterated when the estimate is longer") {
    Trajectory sparse = {{1.0, pose({0, 0, 0})}, {1.05, pose({0, 0, 0})}};
    Trajectory dense;
    for (int i = 0; i < 20; ++i) dense.push_back({0.96 + 0.006 * i, pose({0, 0, 0})});
    const IndexPairs r = associate(sparse, dense, 0.02);
    REQUIRE(r.size() == 2);
    CHECK(r[0] == std::make_pair<size_t, size_t>(0, 7));   // 0.96 + 0.042 = 1.002 is nearest 1.0
    CHECK(r[1] == std::make_pair<size_t, size_t>(1, 15));  // 1.05 -> 1.05
  }
  SECTION("unsorted input gives the same pairs as sorted input (argmin semantics)") {
    Trajectory shuffled = gt;
    std::swap(shuffled[0], shuffled[9]);
    std::swap(shuffled[3], shuffled[5]);
    const IndexPairs r = associate(shuffled, est, 0.02);
    const IndexPairs e2 = {{9, 0}, {1, 1}, {5, 2}, {5, 3}, {0, 5}};
    CHECK(r == e2);
  }
  SECTION("ties go to the first index") {
    Trajectory g2 = {{1.0, pose({0, 0, 0})}, {1.0, pose({1, 0, 0})}, {2.0, pose({0, 0, 0})}};
    Trajectory e2 = {{1.0, pose({0, 0, 0})}};
    CHECK(associate(g2, e2, 0.02) == IndexPairs{{0, 0}});
  }
  SECTION("bad max_dt is rejected with the value") {
    CHECK_THROWS_WITH(associate(gt, est, -1.0), Catch::Contains("max_dt = -1 s"));
  }
}

TEST_CASE("associateGreedy reproduces TUM associate.py: closest pairs first and each stamp once within a strict max_dt") {
  const std::vector<double> a = {2.000, 2.016, 2.100, 2.2000, 2.3000, 2.400};
  const std::vector<double> b = {1.989, 2.010, 2.2199, 2.3201, 2.400};
  const IndexPairs expected = {{0, 0}, {1, 1}, {3, 2}, {5, 4}};
  CHECK(associateGreedy(a, b, 0.02) == expected);
  // Same stamps, unsorted input: same pairs by stamp.
  const std::vector<double> a2 = {2.400, 2.016, 2.100, 2.2000, 2.3000, 2.000};
  const IndexPairs r = associateGreedy(a2, b, 0.02);
  const IndexPairs expected2 = {{5, 0}, {1, 1}, {3, 2}, {0, 4}};
  CHECK(r == expected2);
  CHECK(associateGreedy({}, b).empty());
  CHECK(associateGreedy({1.0}, {1.02 + 1e-9}).empty());
  // An exact difference equal to max_dt (binary fractions, no rounding): associate.py's rule is
  // strict, evo's is not.
  CHECK(associateGreedy({0.5}, {0.515625}, 0.015625).empty());
  CHECK(associateGreedy({0.515625}, {0.5}, 0.015625).empty());
  CHECK(associateGreedy({0.7, 0.5}, {0.515625}, 0.015625).empty());  // unsorted input takes another path
  CHECK(associateGreedy({0.5}, {0.5156}, 0.015625).size() == 1);
  const Trajectory g = {{0.5, pose({0, 0, 0})}, {0.75, pose({0, 0, 0})}, {1.0, pose({0, 0, 0})}};
  const Trajectory e = {{0.515625, pose({0, 0, 0})}};
  CHECK(associate(g, e, 0.015625).size() == 1);
}

TEST_CASE("ATE and RPE of a rigidly transformed trajectory are zero and the alignment is recovered") {
  const Trajectory gt = smoothPath(200, 30.0);
  const Eigen::Isometry3d T_est_gt = pose({3.0, -1.0, 0.5}, {0.3, -1.2, 2.0});
  Trajectory est = gt;
  for (auto& p : est) p.T_world_cam = T_est_gt * p.T_world_cam;
  const AteResult ate = computeAte(gt, est);
  CHECK(ate.matched == 200);
  CHECK(ate.rmse_m < 1e-9);
  CHECK(ate.max_m < 1e-9);
  CHECK(ate.rot_rmse_deg < 1e-6);
  CHECK((ate.T_gt_est * T_est_gt).matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-9));
  const RpeResult rf = computeRpeFrames(gt, est, 1);
  CHECK(rf.pairs == 199);
  CHECK(rf.trans_rmse_m < 1e-9);
  CHECK(rf.rot_rmse_deg < 1e-6);
  const RpeResult rs = computeRpeSeconds(gt, est, 1.0);
  CHECK(rs.pairs > 100);
  CHECK(rs.trans_rmse_m < 1e-9);
}

TEST_CASE("ATE of known position noise equals its RMSE whatever rigid motion the estimate is in") {
  // Poses come in pairs at the same position, the noise is +d and -d: the noise is then
  // uncorrelated with the positions, so the optimal alignment is exactly the true one and the
  // ATE is exactly the noise. Magnitudes are drawn, so the expected RMSE is computed from them.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> mag(0.002, 0.03), coord(-1.0, 1.0);
  Trajectory gt, est;
  const Eigen::Isometry3d T_est_gt = pose({0.4, 2.0, -1.0}, {1.0, 0.2, -0.4});
  double sum2 = 0, max_e = 0;
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d p(coord(rng) * 2, coord(rng), coord(rng) * 0.5);
    const Eigen::Vector3d d = Eigen::Vector3d(coord(rng), coord(rng), coord(rng)).normalized() * mag(rng);
    for (int s : {1, -1}) {
      const double t = 10.0 + 0.1 * static_cast<double>(gt.size());
      const Eigen::Isometry3d G = pose(p, {0.1 * k, 0.0, 0.2});
      gt.push_back({t, G});
      Eigen::Isometry3d P = G;
      P.translation() += s * d;
      est.push_back({t + 0.005, T_est_gt * P});
    }
    sum2 += 2 * d.squaredNorm();
    max_e = std::max(max_e, d.norm());
  }
  const AteResult ate = computeAte(gt, est);
  CHECK(ate.matched == 200);
  CHECK(ate.rmse_m == Approx(std::sqrt(sum2 / 200)).epsilon(1e-9));
  CHECK(ate.max_m == Approx(max_e).epsilon(1e-9));
  CHECK(ate.errors_m.size() == 200);
  CHECK(ate.t_s.front() == Approx(10.005));
  CHECK((ate.T_gt_est * T_est_gt).matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-9));
  // Median: of 200 values made of 100 doubled ones, numpy's median is the 50th smallest magnitude.
  std::vector<double> m = ate.errors_m;
  std::sort(m.begin(), m.end());
  CHECK(ate.median_m == Approx(0.5 * (m[99] + m[100])));
  CHECK(ate.min_m == Approx(m.front()));
}

TEST_CASE("RPE of known per-frame errors: alternating offsets or rotations and a constant drift") {
  Trajectory gt, est_t, est_r;
  const double r = 0.004, alpha_deg = 0.5;
  for (int i = 0; i < 90; ++i) {
    const double t = 5.0 + i / 30.0;
    const Eigen::Vector3d p(0.01 * i, 0.02 * std::sin(0.1 * i), 0.0);
    gt.push_back({t, pose(p)});
    const double sgn = (i % 2 == 0) ? 1.0 : -1.0;
    est_t.push_back({t, pose(p + sgn * r * Eigen::Vector3d(0.6, 0.0, 0.8))});
    est_r.push_back({t, pose(p, Eigen::Vector3d(0, 0, sgn * alpha_deg * kPi / 180.0))});
  }
  SECTION("1 frame, translation: |e_j - e_i| = 2r for every pair") {
    const RpeResult rpe = computeRpeFrames(gt, est_t, 1);
    CHECK(rpe.pairs == 89);
    CHECK(rpe.trans_rmse_m == Approx(2 * r).epsilon(1e-9));
    CHECK(rpe.trans_max_m == Approx(2 * r).epsilon(1e-9));
    CHECK(rpe.rot_rmse_deg < 1e-6);
  }
  SECTION("2 frames: same parity, zero error; evo's non-overlapping pairs") {
    const RpeResult rpe = computeRpeFrames(gt, est_t, 2);
    CHECK(rpe.pairs == 44);  // (0,2), (2,4), ..., (86,88)
    CHECK(rpe.trans_rmse_m < 1e-12);
    CHECK(computeRpeFrames(gt, est_t, 2, 0.02, true).pairs == 88);  // every (k, k+2)
  }
  SECTION("1 frame, rotation: angle 2 alpha for every pair") {
    const RpeResult rpe = computeRpeFrames(gt, est_r, 1);
    CHECK(rpe.rot_rmse_deg == Approx(2 * alpha_deg).epsilon(1e-9));
    CHECK(rpe.rot_max_deg == Approx(2 * alpha_deg).epsilon(1e-9));
    // The two error conventions share the rotation angle.
    CHECK(computeRpeFrames(gt, est_r, 1, 0.02, false, RpeError::kTumScript).rot_rmse_deg == Approx(rpe.rot_rmse_deg));
  }
  SECTION("1 s at 30 Hz: a drift of 1 mm per frame is 3 cm per second") {
    Trajectory drift;
    for (int i = 0; i < 90; ++i) {
      Eigen::Isometry3d P = gt[i].T_world_cam;
      P.translation().y() += 0.001 * i;
      drift.push_back({gt[i].t_s, P});
    }
    const RpeResult rpe = computeRpeSeconds(gt, drift, 1.0);
    // i + 30 must not be the last pose (index 89): i = 0 .. 58.
    CHECK(rpe.pairs == 59);
    CHECK(rpe.trans_rmse_m == Approx(0.030).epsilon(1e-9));
    CHECK(rpe.t_s.front() == Approx(5.0));
    // A ground truth that stops after 2 s removes the pairs whose end has no ground truth.
    Trajectory short_gt(gt.begin(), gt.begin() + 60);
    CHECK(computeRpeSeconds(short_gt, drift, 1.0).pairs == 30);  // i + 30 <= 59
  }
}

TEST_CASE("metrics reject fewer than 3 matched poses and bad deltas with clear messages") {
  const Trajectory gt = smoothPath(50, 30.0, 0.0);
  Trajectory far = smoothPath(50, 30.0, 1000.0);
  CHECK_THROWS_AS(computeAte(gt, far), std::invalid_argument);
  CHECK_THROWS_WITH(computeAte(gt, far), Catch::Contains("0 poses associate within 0.02 s, expected at least 3"));
  Trajectory two(gt.begin(), gt.begin() + 2);
  CHECK_THROWS_WITH(computeAte(gt, two), Catch::Contains("2 poses associate"));
  CHECK_THROWS_WITH(computeRpeFrames(gt, two, 1), Catch::Contains("expected at least 3"));
  CHECK_THROWS_WITH(computeRpeSeconds(gt, two, 1.0), Catch::Contains("expected at least 3"));
  CHECK_THROWS_WITH(computeAte(Trajectory{}, Trajectory{}), Catch::Contains("ground truth: empty"));
  CHECK_THROWS_WITH(computeRpeFrames(gt, gt, 0), Catch::Contains("RPE delta = 0 frames: expected >= 1"));
  CHECK_THROWS_WITH(computeRpeFrames(gt, gt, 50), Catch::Contains("no pose pair fits"));
  CHECK_THROWS_WITH(computeRpeSeconds(gt, gt, -1.0), Catch::Contains("expected a finite value > 0"));
  CHECK_THROWS_WITH(computeRpeSeconds(gt, gt, 100.0), Catch::Contains("no pose pair fits"));
  CHECK(computeAte(gt, Trajectory(gt.begin(), gt.begin() + 3)).matched == 3);
}

TEST_CASE("workspace forms give the same figures as the plain ones and can skip per-pose output") {
  const Trajectory gt = smoothPath(300, 100.0);
  Trajectory est;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 0.01);
  for (size_t i = 0; i < gt.size(); i += 3) {
    Eigen::Isometry3d P = gt[i].T_world_cam;
    P.translation() += Eigen::Vector3d(n(rng), n(rng), n(rng));
    est.push_back({gt[i].t_s + 0.001, P});
  }
  const AteResult a = computeAte(gt, est);
  MetricsWorkspace ws;
  AteResult b;
  for (int rep = 0; rep < 3; ++rep) computeAte(gt, est, 0.02, b, ws, rep != 1);
  CHECK(b.rmse_m == a.rmse_m);
  CHECK(b.median_m == a.median_m);
  CHECK(b.errors_m == a.errors_m);
  computeAte(gt, est, 0.02, b, ws, false);
  CHECK(b.rmse_m == a.rmse_m);
  CHECK(b.median_m == a.median_m);
  CHECK(b.errors_m.empty());
  RpeResult r;
  computeRpeFrames(gt, est, 1, 0.02, false, RpeError::kPaper, r, ws, false);
  CHECK(r.trans_rmse_m == computeRpeFrames(gt, est, 1).trans_rmse_m);
  CHECK(r.trans_errors_m.empty());
  computeRpeSeconds(gt, est, 0.5, 0.02, RpeError::kPaper, r, ws, true);
  CHECK(r.trans_rmse_m == computeRpeSeconds(gt, est, 0.5).trans_rmse_m);
  CHECK(r.trans_errors_m.size() == r.pairs);
}

TEST_CASE("metrics equal evo's figures on the reference trajectories (freiburg1_xyz rgbdslam)") {
  RGBDVO_REQUIRE_DATA(gt_path, "tum_fr1_xyz/groundtruth.txt");
  RGBDVO_REQUIRE_DATA(ref_dir, "reference_trajectories");
  const Trajectory gt = readTumTrajectory(gt_path);
  SECTION("rgbdslam: evo_ape -a and evo_rpe --delta 1 --delta_unit f") {
    const Trajectory est = readTumTrajectory(ref_dir + "/freiburg1_xyz-rgbdslam.txt");
    REQUIRE(est.size() == 788);
    const AteResult ate = computeAte(gt, est);
    CHECK(ate.matched == 786);
    CHECK(fmt("%.6f", ate.rmse_m) == "0.013473");
    CHECK(fmt("%.6f", ate.mean_m) == "0.012029");
    CHECK(fmt("%.6f", ate.median_m) == "0.011176");
    CHECK(fmt("%.6f", ate.min_m) == "0.000939");
    CHECK(fmt("%.6f", ate.max_m) == "0.034727");
    CHECK(fmt("%.3f", ate.rot_rmse_deg) == "2.052");
    const RpeResult rpe = computeRpeFrames(gt, est, 1);
    CHECK(rpe.pairs == 785);
    CHECK(fmt("%.6f", rpe.trans_rmse_m) == "0.005759");
    CHECK(fmt("%.6f", rpe.trans_mean_m) == "0.004814");
    CHECK(fmt("%.6f", rpe.trans_max_m) == "0.020866");
    CHECK(fmt("%.3f", rpe.rot_rmse_deg) == "0.353");
  }
  SECTION("rgbdslam over 1 s, TUM evaluate_rpe.py --fixed_delta pairs") {
    // Cross-checked with a transcription of evaluate_rpe.py's fixed-delta logic (numpy): 753
    // pairs; its own error formula gives 0.021217 m, the paper's 0.021554 m; both 0.934 deg.
    const Trajectory est = readTumTrajectory(ref_dir + "/freiburg1_xyz-rgbdslam.txt");
    const RpeResult paper = computeRpeSeconds(gt, est, 1.0);
    const RpeResult script = computeRpeSeconds(gt, est, 1.0, 0.02, RpeError::kTumScript);
    CHECK(paper.pairs == 753);
    CHECK(script.pairs == 753);
    CHECK(fmt("%.6f", paper.trans_rmse_m) == "0.021554");
    CHECK(fmt("%.6f", script.trans_rmse_m) == "0.021217");
    CHECK(fmt("%.3f", paper.rot_rmse_deg) == "0.934");
    CHECK(fmt("%.3f", script.rot_rmse_deg) == "0.934");
  }
  SECTION("drift_short: evo_ape -a and 1-frame RPE") {
    const Trajectory est = readTumTrajectory(ref_dir + "/freiburg1_xyz-rgbdslam_drift_short.txt");
    const AteResult ate = computeAte(gt, est);
    CHECK(ate.matched == 40);
    CHECK(fmt("%.6f", ate.rmse_m) == "0.008190");
    CHECK(fmt("%.6f", ate.max_m) == "0.014787");
    CHECK(fmt("%.2f", ate.rot_rmse_deg) == "14.73");
    const RpeResult rpe = computeRpeFrames(gt, est, 1);
    CHECK(rpe.pairs == 39);
    CHECK(fmt("%.6f", rpe.trans_rmse_m) == "0.006090");
    CHECK(fmt("%.3f", rpe.rot_rmse_deg) == "0.439");
  }
}

TEST_CASE("rgbdvo eval --json prints evo's figures and exits 2 on usage errors and 1 on runtime errors") {
  const std::string bin = rgbdvo::test::binPath("rgbdvo");
  REQUIRE(fs::exists(bin));
  SECTION("help and usage errors") {
    auto [rc_help, help] = run(q(bin) + " eval --help");
    CHECK(rc_help == 0);
    CHECK(help.find("--delta-seconds") != std::string::npos);
    CHECK(run(q(bin) + " eval --est x.txt").first == 2);                      // no --gt
    CHECK(run(q(bin) + " eval --gt x.txt").first == 2);                       // no --est
    CHECK(run(q(bin) + " eval --gt a --est b --delta-frames 1 --delta-seconds 1").first == 2);
    CHECK(run(q(bin) + " eval --gt a --est b --delta-frames zero").first == 2);
    CHECK(run(q(bin) + " eval --gt a --est b --delta-frames 0").first == 2);
    CHECK(run(q(bin) + " eval --gt a --est b --frobnicate").first == 2);
    CHECK(run(q(bin) + " eval --gt a --est b --rpe-error other").first == 2);
  }
  SECTION("runtime errors: missing file, malformed file, nothing associates") {
    const fs::path dir = rgbdvo::test::tempDir("eval_cli");
    const std::string a = (dir / "a.txt").string(), b = (dir / "b.txt").string();
    std::ofstream(a) << "1.0 0 0 0 0 0 0 1\n1.1 0 0 1 0 0 0 1\n1.2 1 0 1 0 0 0 1\n1.3 1 1 1 0 0 0 1\n";
    std::ofstream(b) << "1.0 0 0 0 0 0 0 1\n1.1 0 0 1 0 0 0\n";
    CHECK(run(q(bin) + " eval --gt " + q(a) + " --est " + q((dir / "missing.txt").string())).first == 1);
    CHECK(run(q(bin) + " eval --gt " + q(a) + " --est " + q(b)).first == 1);
    std::ofstream(b) << "9.0 0 0 0 0 0 0 1\n9.1 0 0 1 0 0 0 1\n9.2 0 0 1 0 0 0 1\n";
    CHECK(run(q(bin) + " eval --gt " + q(a) + " --est " + q(b)).first == 1);
    auto [rc, out] = run(q(bin) + " eval --json --gt " + q(a) + " --est " + q(a));
    CHECK(rc == 0);
    CHECK(jsonNumber(out, "matched_poses") == 4);
    CHECK(jsonNumber(out, "ate_rmse_m") < 1e-9);
  }
  SECTION("the reference trajectory") {
    RGBDVO_REQUIRE_DATA(gt_path, "tum_fr1_xyz/groundtruth.txt");
    RGBDVO_REQUIRE_DATA(est_path, "reference_trajectories/freiburg1_xyz-rgbdslam.txt");
    auto [rc, out] = run(q(bin) + " eval --json --gt " + q(gt_path) + " --est " + q(est_path));
    REQUIRE(rc == 0);
    CHECK(std::count(out.begin(), out.end(), '\n') == 1);  // one object on one line
    CHECK(jsonNumber(out, "matched_poses") == 786);
    CHECK(jsonNumber(out, "rpe_pairs") == 785);
    CHECK(fmt("%.6f", jsonNumber(out, "ate_rmse_m")) == "0.013473");
    CHECK(fmt("%.6f", jsonNumber(out, "rpe_trans_rmse_m")) == "0.005759");
    CHECK(fmt("%.3f", jsonNumber(out, "rpe_rot_rmse_deg")) == "0.353");
    auto [rc_s, out_s] = run(q(bin) + " eval --json --delta-seconds 1 --gt " + q(gt_path) + " --est " + q(est_path));
    REQUIRE(rc_s == 0);
    CHECK(jsonNumber(out_s, "rpe_pairs") == 753);
    CHECK(fmt("%.6f", jsonNumber(out_s, "rpe_trans_rmse_m")) == "0.021554");
    auto [rc_t, text] = run(q(bin) + " eval --gt " + q(gt_path) + " --est " + q(est_path));
    CHECK(rc_t == 0);
    CHECK(text.find("ATE  rmse 0.013473 m") != std::string::npos);
  }
  SECTION("--plot writes a PNG when python3 with matplotlib is available") {
    RGBDVO_REQUIRE_DATA(gt_path, "tum_fr1_xyz/groundtruth.txt");
    RGBDVO_REQUIRE_DATA(est_path, "reference_trajectories/freiburg1_xyz-rgbdslam_drift_short.txt");
    const bool have_mpl = run("python3 -c 'import matplotlib, numpy'").first == 0 ||
                          run("/usr/bin/python3 -c 'import matplotlib, numpy'").first == 0;
    if (!have_mpl) {
      WARN("skipped: no python3 with matplotlib");
      return;
    }
    const fs::path png = rgbdvo::test::tempDir("eval_plot") / "plot.png";
    auto [rc, out] = run(q(bin) + " eval --json --plot " + q(png.string()) + " --gt " + q(gt_path) + " --est " + q(est_path));
    CHECK(rc == 0);
    CHECK(jsonNumber(out, "matched_poses") == 40);  // stdout stays one JSON object
    REQUIRE(fs::exists(png));
    std::ifstream in(png, std::ios::binary);
    char magic[8] = {};
    in.read(magic, 8);
    CHECK(std::string(magic + 1, 3) == "PNG");
    CHECK(fs::file_size(png) > 10000);
    // An unwritable output is a runtime error.
    CHECK(run(q(bin) + " eval --plot /nonexistent/dir/x.png --gt " + q(gt_path) + " --est " + q(est_path)).first == 1);
  }
}
