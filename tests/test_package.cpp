// Release hygiene and what a robot team adopting rgbdvo relies on: --version, the run
// configuration's stated defaults, body-frame LCM poses, logs and progress, run/eval agreement,
// the README's quoted output, the plot series, the tuner's bound warning, the Python tools' --help.
// (Install, find_package, add_subdirectory and the .deb are tests/downstream/check.sh.)
#include "test_support.hpp"

#include "config/config.hpp"
#include "rgbdvo/version.hpp"
#include "tools/app/sinks.hpp"
#include "tuner/search_space.hpp"
#ifdef RGBDVO_HAVE_LCM
#include "lcm/bus.hpp"
#include "rgbdvo/odometry_t.hpp"
#include "rgbdvo/pose_t.hpp"

#include <lcm/lcm-cpp.hpp>
#endif

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <sys/wait.h>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

// Runs a shell command as given; returns (exit code, its stdout).
std::pair<int, std::string> runRaw(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return {-1, ""};
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int rc = ::pclose(p);
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, out};
}

// Runs a shell command; returns (exit code, stdout + stderr or only stdout).
std::pair<int, std::string> run(const std::string& cmd, bool with_stderr = true) {
  return runRaw(cmd + (with_stderr ? " 2>&1" : " 2>/dev/null"));
}

std::string q(const std::string& s) { return "'" + s + "'"; }
std::string bin() { return test::binPath("rgbdvo"); }
std::string src(const std::string& rel) { return std::string(RGBDVO_SOURCE_DIR) + "/" + rel; }

std::string readFile(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void writeFile(const fs::path& p, const std::string& text) {
  std::ofstream o(p);
  o << text;
}

// Numbers replaced by N: the shape of a line, whatever the figures.
std::string shape(const std::string& line) {
  return std::regex_replace(line, std::regex("-?[0-9]+(\\.[0-9]+)?"), "N");
}

// Lines of `text` starting with one of the prefixes, in order.
std::vector<std::string> linesStarting(const std::string& text, const std::vector<std::string>& prefixes) {
  std::vector<std::string> out;
  std::istringstream is(text);
  for (std::string l; std::getline(is, l);)
    for (const auto& p : prefixes)
      if (l.rfind(p, 0) == 0) out.push_back(l);
  return out;
}

}  // namespace

TEST_CASE("rgbdvo --version prints project(VERSION) of CMakeLists.txt") {
  const std::string cm = readFile(src("CMakeLists.txt"));
  std::smatch m;
  REQUIRE(std::regex_search(cm, m, std::regex("project\\(rgbdvo VERSION ([0-9]+\\.[0-9]+\\.[0-9]+)")));
  CHECK(std::string(kVersion) == m[1].str());
  const auto [rc, out] = run(q(bin()) + " --version");
  CHECK(rc == 0);
  CHECK(out == "rgbdvo " + m[1].str() + "\n");
}

TEST_CASE("config/rgbdvo.yaml states exactly RunConfig{}'s defaults, the ones rgbdvo run uses without it") {
  const RunConfig d;
  const RunConfig y = loadRunConfig(src("config/rgbdvo.yaml"));
  // `source:` is the one key that is an example, not a default (run without it asks for --source).
  CHECK(d.source.empty());
  CHECK(y.has_camera == d.has_camera);
  CHECK(toYaml(y.params) == toYaml(d.params));
  CHECK(toYaml(d.params) == toYaml(resolveParams(kDefaultParams)));
  CHECK(y.T_body_camera.isApprox(d.T_body_camera, 1e-12));
  CHECK(d.T_body_camera.isApprox(opticalToBody(), 1e-12));
  CHECK(y.queue_capacity == d.queue_capacity);
  CHECK(y.realtime == d.realtime);
  CHECK(y.lcm_url == d.lcm_url);
  CHECK(y.pose_channel == d.pose_channel);
  CHECK(y.odometry_channel == d.odometry_channel);
  CHECK(y.tuning_channel == d.tuning_channel);
  CHECK(y.info_channel == d.info_channel);
  CHECK(y.online_enabled == d.online_enabled);
  // Every numeric on-line setting: in the file, at its default.
  const std::string yaml_text = readFile(src("config/rgbdvo.yaml"));
  for (const auto& spec : onlineSettingTable()) {
    INFO("online_tuner." << spec.name);
    CHECK(yaml_text.find("\n  " + std::string(spec.name) + ":") != std::string::npos);
    CHECK(getOnlineSetting(y.online, spec) == getOnlineSetting(d.online, spec));
  }
  CHECK(y.online_knob == d.online_knob);
  CHECK(y.online_fitness == d.online_fitness);
  CHECK(y.online_target_survivors == d.online_target_survivors);
  CHECK(y.online_cpu == d.online_cpu);
  CHECK(y.online_opencv_threads == d.online_opencv_threads);
  // The help names the same default.
  const auto [rc, help] = run(q(bin()) + " run --help");
  CHECK(rc == 0);
  CHECK_THAT(help, Catch::Contains(std::string("default: ") + kDefaultParams));
}

TEST_CASE("T_body_camera: rpy_deg and quaternion_wxyz give the same extrinsic, bad values name the key") {
  const fs::path d = test::tempDir("body_cfg");
  writeFile(d / "rpy.yaml", "T_body_camera:\n  translation: [0.1, 0, 0.5]\n  rpy_deg: [-90, 0, -90]\n");
  // The same rotation as a quaternion (w, x, y, z): 0.5 * (1, -1, 1, -1).
  writeFile(d / "quat.yaml", "T_body_camera:\n  translation: [0.1, 0, 0.5]\n  quaternion_wxyz: [0.5, -0.5, 0.5, -0.5]\n");
  const RunConfig a = loadRunConfig((d / "rpy.yaml").string()), b = loadRunConfig((d / "quat.yaml").string());
  CHECK(a.T_body_camera.isApprox(b.T_body_camera, 1e-9));
  CHECK(a.T_body_camera.linear().isApprox(opticalToBody().linear(), 1e-9));
  CHECK(a.T_body_camera.translation().isApprox(Eigen::Vector3d(0.1, 0, 0.5)));
  writeFile(d / "bad1.yaml", "T_body_camera:\n  translation: [0, 0]\n  rpy_deg: [0, 0, 0]\n");
  writeFile(d / "bad2.yaml", "T_body_camera:\n  quaternion_wxyz: [1, 1, 0, 0]\n");
  writeFile(d / "bad3.yaml", "T_body_camera:\n  translation: [0, 0, 0]\n");
  writeFile(d / "bad4.yaml", "T_body_camera:\n  rpy_deg: [0, 0, 0]\n  yaw: 3\n");
  CHECK_THROWS_WITH(loadRunConfig((d / "bad1.yaml").string()), Catch::Contains("bad1.yaml:2: T_body_camera.translation: expected a list of 3 numbers"));
  CHECK_THROWS_WITH(loadRunConfig((d / "bad2.yaml").string()), Catch::Contains("norm 1.414") && Catch::Contains("unit quaternion"));
  CHECK_THROWS_WITH(loadRunConfig((d / "bad3.yaml").string()), Catch::Contains("missing rpy_deg or quaternion_wxyz"));
  CHECK_THROWS_WITH(loadRunConfig((d / "bad4.yaml").string()), Catch::Contains("unknown key 'T_body_camera.yaw'"));
}

#ifdef RGBDVO_HAVE_LCM
namespace {
struct Received {
  std::vector<rgbdvo::pose_t> poses;
  std::vector<rgbdvo::odometry_t> odos;
  void pose(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::pose_t* m) { poses.push_back(*m); }
  void odo(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::odometry_t* m) { odos.push_back(*m); }
};

// Publishes camera poses T_world_cam[k] at 10 Hz through a publisher with `T_body_cam` (default
// when null) and returns what a memq subscriber decoded.
Received publishCameraPoses(const std::vector<Eigen::Isometry3d>& T, const Eigen::Isometry3d* T_body_cam = nullptr) {
  auto bus = LcmBus::open("memq://");
  Received got;
  bus->lcm().subscribe("RGBDVO_POSE", &Received::pose, &got);
  bus->lcm().subscribe("RGBDVO_ODOMETRY", &Received::odo, &got);
  {
    LcmPublisher pub(bus, LcmChannels{});
    if (T_body_cam) pub.setBodyFrame(*T_body_cam);
    for (size_t k = 0; k < T.size(); ++k) {
      FrameResult r;
      r.seq = k;
      r.ref_seq = k ? k - 1 : 0;
      r.utime = static_cast<int64_t>(k) * 100000;  // 10 Hz
      r.status = k ? VoStatus::kSuccess : VoStatus::kFirstFrame;
      r.T_world_cur = T[k];
      r.T_ref_cur = k ? T[k - 1].inverse() * T[k] : Eigen::Isometry3d::Identity();
      REQUIRE(pub.publishFrame(r, 0, 0));
    }
    REQUIRE(pub.flush(2));
  }
  for (int i = 0; i < 20 && (got.poses.size() < T.size() || got.odos.size() < T.size()); ++i) bus->lcm().handleTimeout(100);
  return got;
}
}  // namespace

TEST_CASE("LCM poses are bot_core's body frame: a camera moving along optical z moves the body along x, z up") {
  SECTION("forward at 1 m/s: pos along local x, vel (1, 0, 0), orientation identity, odometry_t along body x") {
    std::vector<Eigen::Isometry3d> T;
    for (int k = 0; k < 5; ++k) T.push_back(Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.1 * k)));
    const Received got = publishCameraPoses(T);
    REQUIRE(got.poses.size() == 5);
    REQUIRE(got.odos.size() == 5);
    for (int k = 1; k < 5; ++k) {
      CAPTURE(k);
      const rgbdvo::pose_t& p = got.poses[k];
      CHECK(p.pos[0] == Approx(0.1 * k));
      CHECK(p.pos[1] == Approx(0).margin(1e-12));
      CHECK(p.pos[2] == Approx(0).margin(1e-12));
      CHECK(p.vel[0] == Approx(1.0));
      CHECK(p.vel[2] == Approx(0).margin(1e-9));
      CHECK(p.orientation[0] == Approx(1.0));
      CHECK(got.odos[k].translation[0] == Approx(0.1));
      CHECK(got.odos[k].translation[2] == Approx(0).margin(1e-12));
    }
  }
  SECTION("turning left (about the camera's -y, i.e. up): yaw about body z, rotation_rate (0, 0, +1) rad/s") {
    std::vector<Eigen::Isometry3d> T;
    for (int k = 0; k < 4; ++k) T.push_back(Eigen::Isometry3d(Eigen::AngleAxisd(-0.1 * k, Eigen::Vector3d::UnitY())));
    const Received got = publishCameraPoses(T);
    REQUIRE(got.poses.size() == 4);
    const rgbdvo::pose_t& p = got.poses[3];
    CHECK(p.orientation[0] == Approx(std::cos(0.15)));  // yaw 0.3 rad: (cos 0.15, 0, 0, sin 0.15)
    CHECK(p.orientation[1] == Approx(0).margin(1e-12));
    CHECK(p.orientation[2] == Approx(0).margin(1e-12));
    CHECK(p.orientation[3] == Approx(std::sin(0.15)));
    CHECK(p.rotation_rate[2] == Approx(1.0));
    CHECK(p.rotation_rate[0] == Approx(0).margin(1e-9));
  }
  SECTION("facing local +y, forward: vel is in the local frame (0, 1, 0), not the body frame (1, 0, 0)") {
    const Eigen::Isometry3d T0(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitY()));
    const Received got = publishCameraPoses({T0, T0 * Eigen::Translation3d(0, 0, 0.1)});
    REQUIRE(got.poses.size() == 2);
    CHECK(got.poses[1].vel[0] == Approx(0).margin(1e-9));
    CHECK(got.poses[1].vel[1] == Approx(1.0));
    CHECK(got.odos[1].translation[0] == Approx(0.1));  // relative motion: forward in the body frame
  }
  SECTION("rolled 90 deg, then turning about local z: rotation_rate is in the local frame (0, 0, 1), not the body frame (0, 1, 0)") {
    // Identity mount: the body frame is the camera frame as published. The body is rolled 90 deg
    // about local x, then rotates 0.1 rad about local z in 0.1 s. bot_core's pose_t gives that
    // rate in local axes; in the (rolled) body's axes the same rotation would be about body y.
    const Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
    const Eigen::Isometry3d T0(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
    const Eigen::Isometry3d T1 = Eigen::Isometry3d(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ())) * T0;
    const Received got = publishCameraPoses({T0, T1}, &mount);
    REQUIRE(got.poses.size() == 2);
    CHECK(got.poses[1].rotation_rate[0] == Approx(0).margin(1e-9));
    CHECK(got.poses[1].rotation_rate[1] == Approx(0).margin(1e-9));
    CHECK(got.poses[1].rotation_rate[2] == Approx(1.0));
  }
  SECTION("a camera mounted 0.5 m above the body origin: the body starts at the local origin, moves the same") {
    const Eigen::Isometry3d mount = Eigen::Translation3d(0, 0, 0.5) * opticalToBody();
    const Received got = publishCameraPoses({Eigen::Isometry3d::Identity(), Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.1))}, &mount);
    REQUIRE(got.poses.size() == 2);
    CHECK(got.poses[0].pos[2] == Approx(0).margin(1e-12));
    CHECK(got.poses[1].pos[0] == Approx(0.1));
    CHECK(got.poses[1].pos[2] == Approx(0).margin(1e-12));
  }
}
#endif

TEST_CASE("rgbdvo run refuses an empty --lcm URL with exit 2, naming the option") {
  const fs::path d = test::tempDir("lcm_empty");
  const auto [rc, out] = run(q(bin()) + " run --source synth:textured --frames 2 --trajectory " + q((d / "t.txt").string()) + " --lcm ''");
  CHECK(rc == 2);
  CHECK_THAT(out, Catch::Contains("--lcm '': expected a URL"));
  CHECK_FALSE(fs::exists(d / "t.txt"));
}

TEST_CASE("rgbdvo run's summary and rgbdvo eval report the same ATE and RPE (over 1 frame) for the same trajectory") {
  const fs::path d = test::tempDir("run_eval_rpe");
  REQUIRE(run(q(bin()) + " synth --scenario textured --frames 15 --quiet --out " + q((d / "seq").string())).first == 0);
  const auto [rc, out] = run(q(bin()) + " run --source tum:" + q((d / "seq").string()) + " --quiet --trajectory " + q((d / "t.txt").string()), false);
  REQUIRE(rc == 0);
  std::smatch m;
  REQUIRE(std::regex_search(out, m, std::regex("ATE rmse ([0-9.]+) m .*; RPE over 1 frame: ([0-9.]+) m, ([0-9.]+) deg over ([0-9]+) pairs")));
  const auto [rc2, js] = run(q(bin()) + " eval --json --gt " + q((d / "seq" / "groundtruth.txt").string()) + " --est " + q((d / "t.txt").string()), false);
  REQUIRE(rc2 == 0);
  // A named copy: C++17 lambdas cannot capture a structured binding (gcc accepts it, clang 14 refuses).
  const std::string json = js;
  auto field = [&](const std::string& k) {
    std::smatch f;
    REQUIRE(std::regex_search(json, f, std::regex("\"" + k + "\": ([0-9.e+-]+)")));
    return std::stod(f[1].str());
  };
  CHECK(std::stod(m[1].str()) == Approx(field("ate_rmse_m")).margin(5e-5));
  CHECK(std::stod(m[2].str()) == Approx(field("rpe_trans_rmse_m")).margin(5e-5));
  CHECK(std::stod(m[3].str()) == Approx(field("rpe_rot_rmse_deg")).margin(5e-4));
  CHECK(std::stod(m[4].str()) == field("rpe_pairs"));
  CHECK(field("rpe_delta") == 1);
}

TEST_CASE("The README's quoted demo output has the lines and format rgbdvo demo prints") {
  // The figures change with the default method; the lines and their format must not go stale.
  // Regenerate the figures with: build/bin/rgbdvo demo | grep -E '^(frames|accuracy|subscriber):'
  const std::vector<std::string> keys{"frames:", "accuracy:", "subscriber:"};
  const std::vector<std::string> readme = linesStarting(readFile(src("README.md")), keys);
  const auto [rc, out] = run(q(bin()) + " demo --frames 12", false);
  REQUIRE(rc == 0);
  const std::vector<std::string> demo = linesStarting(out, keys);
  REQUIRE(readme.size() == keys.size());
  REQUIRE(demo.size() == keys.size());
  for (size_t i = 0; i < keys.size(); ++i) {
    CAPTURE(readme[i], demo[i]);
    CHECK(shape(readme[i]) == shape(demo[i]));
  }
}

TEST_CASE("Progress shows frames done of the total and an ETA, --progress prints it when stderr is not a terminal") {
  CHECK(ProgressSink::text(12, 144, 4.0) == "frame 12/144 (8 %)  3.0 fps  ETA 0:44");
  CHECK(ProgressSink::text(144, 144, 48.0) == "frame 144/144 (100 %)  3.0 fps  ETA 0:00");
  CHECK(ProgressSink::text(600, 1000, 10.0) == "frame 600/1000 (60 %)  60.0 fps  ETA 0:07");
  CHECK(ProgressSink::text(5, -1, 1.0) == "frame 5  5.0 fps");  // live: no total, no ETA
  const fs::path d = test::tempDir("progress");
  const std::string cmd = q(bin()) + " run --source synth:textured --frames 3 --trajectory " + q((d / "t.txt").string());
  const auto [rc, err] = runRaw(cmd + " --progress 2>&1 >/dev/null");
  CHECK(rc == 0);
  CHECK_THAT(err, Catch::Contains("frame 1/3 (33 %)") && Catch::Contains("ETA "));
  const auto [rc2, err2] = runRaw(cmd + " 2>&1 >/dev/null");
  CHECK(rc2 == 0);
  CHECK_THAT(err2, !Catch::Contains("frame 1/3"));
}

TEST_CASE("Log lines are timestamped and levelled, --log-level filters them, --log-file keeps them") {
  const fs::path d = test::tempDir("logs");
  const std::string cmd = q(bin()) + " run --source synth:textured --frames 2 --quiet --trajectory " + q((d / "t.txt").string());
  const auto [rc, err] = runRaw(cmd + " --log-file " + q((d / "run.log").string()) + " 2>&1 >/dev/null");
  REQUIRE(rc == 0);
  const std::regex line("[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}\\.[0-9]{3}Z info: rgbdvo " + std::string(kVersion) + " run: synth:textured");
  CHECK(std::regex_search(err, line));
  CHECK(std::regex_search(readFile(d / "run.log"), line));
  const auto [rc2, err2] = runRaw(cmd + " --log-level warning 2>&1 >/dev/null");
  CHECK(rc2 == 0);
  CHECK_THAT(err2, !Catch::Contains(" info: "));
  const auto [rc3, err3] = run(cmd + " --log-level loud");
  CHECK(rc3 == 2);
  CHECK_THAT(err3, Catch::Contains("--log-level = 'loud': expected debug, info, warning, error or off"));
  const auto [rc4, err4] = run(cmd + " --log-file /nonexistent/dir/x.log");
  CHECK(rc4 == 1);
  CHECK_THAT(err4, Catch::Contains("log file '/nonexistent/dir/x.log': cannot open"));
}

TEST_CASE("The tuner flags a tuned value on a bound of its search box") {
  const SearchSpace s = SearchSpace::strategy("all");  // d_e1_m, gamma_o1, d_e2_m, gamma_o2, tau_a
  Eigen::VectorXd x(5);
  x << 0.0, 0.5, 0.3, 1.0, 0.9995;
  const std::vector<std::string> w = s.onBound(x);
  REQUIRE(w.size() == 3);
  CHECK(w[0] == "d_e1_m = 0.001 is on the lower bound of its search box [0.001, 0.2]: the optimum may lie outside it");
  CHECK_THAT(w[1], Catch::StartsWith("gamma_o2 = 0.99 is on the upper bound"));
  CHECK_THAT(w[2], Catch::StartsWith("tau_a = "));
  x << 0.01, 0.5, 0.3, 0.98, 0.5;
  CHECK(s.onBound(x).empty());
}

TEST_CASE("The Python tools answer --help with exit 0") {
  for (const char* script : {"tools/plot_tuning.py", "tools/plot_trajectory.py", "tools/listen.py"}) {
    CAPTURE(script);
    const auto [rc, out] = run("/usr/bin/python3 " + q(src(script)) + " --help");
    CHECK(rc == 0);
    CHECK_THAT(out, Catch::StartsWith("usage:"));
  }
}

TEST_CASE("rgbdvo eval --plot draws x/y/z [m] and roll/pitch/yaw [deg] against ground truth (plot_trajectory.py --series)") {
  if (run("/usr/bin/python3 -c 'import matplotlib, numpy'").first != 0) {
    WARN("skipped: /usr/bin/python3 has no matplotlib/numpy");
    return;
  }
  // Ground truth over 2 s: x = t, y = 0.5 t^2, z = 1 m, yawing at 20 deg/s about world z, pitched
  // by 15 deg; the estimate is the same motion shifted by 0.1 m along world y (aligned away).
  const fs::path d = test::tempDir("plot_series");
  std::ofstream gt(d / "gt.txt"), est(d / "est.txt");
  gt.precision(12), est.precision(12);
  for (int k = 0; k <= 20; ++k) {
    const double t = 0.1 * k, yaw = 20.0 * t * M_PI / 180.0, pitch = 15.0 * M_PI / 180.0;
    const Eigen::Quaterniond qr(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()));
    gt << 100 + t << " " << t << " " << 0.5 * t * t << " 1 " << qr.x() << " " << qr.y() << " " << qr.z() << " " << qr.w() << "\n";
    est << 100 + t << " " << t << " " << 0.5 * t * t + 0.1 << " 1 " << qr.x() << " " << qr.y() << " " << qr.z() << " " << qr.w() << "\n";
  }
  gt.close(), est.close();
  const auto [rc, out] = run("/usr/bin/python3 " + q(src("tools/plot_trajectory.py")) + " " + q((d / "gt.txt").string()) + " " +
                             q((d / "est.txt").string()) + " -o " + q((d / "p.png").string()) + " --series " + q((d / "s.csv").string()));
  REQUIRE(rc == 0);
  CHECK(fs::file_size(d / "p.png") > 10000);
  std::ifstream s(d / "s.csv");
  std::string header;
  std::getline(s, header);
  CHECK(header == "t_s,gt_x_m,gt_y_m,gt_z_m,est_x_m,est_y_m,est_z_m,gt_roll_deg,gt_pitch_deg,gt_yaw_deg,est_roll_deg,est_pitch_deg,est_yaw_deg,ate_m");
  int rows = 0;
  for (std::string l; std::getline(s, l); ++rows) {
    std::vector<double> v;
    std::stringstream ls(l);
    for (std::string f; std::getline(ls, f, ',');) v.push_back(std::stod(f));
    REQUIRE(v.size() == 14);
    const double t = v[0] - 100;
    CAPTURE(t);
    CHECK(v[1] == Approx(t).margin(1e-6));         // gt x [m]
    CHECK(v[3] == Approx(1).margin(1e-6));         // gt z [m]
    CHECK(v[2] == Approx(0.5 * t * t).margin(1e-6)); // gt y [m]
    CHECK(v[5] == Approx(0.5 * t * t).margin(1e-6)); // aligned estimate y [m]
    CHECK(v[7] == Approx(0).margin(1e-6));         // roll [deg]
    CHECK(v[8] == Approx(15).margin(1e-6));        // pitch [deg]
    CHECK(v[9] == Approx(20 * t).margin(1e-6));    // yaw [deg]
    CHECK(v[12] == Approx(20 * t).margin(1e-4));   // estimate yaw [deg]
    CHECK(v[13] == Approx(0).margin(1e-6));        // ATE [m]
  }
  CHECK(rows == 21);
}

TEST_CASE("Selecting the paper's method gives it the paper's AKAZE unless a value is set, whatever the key order") {
  const VoParams kf;
  REQUIRE(kf.akaze_sublevels != kPaperAkazeSublevels);
  CHECK(namedParams("manual").akaze_sublevels == kPaperAkazeSublevels);
  CHECK(namedParams("manual").tau_a == kPaperTauA);
  CHECK(resolveParams("op2").akaze_sublevels == kPaperAkazeSublevels);
  CHECK(resolveParams("keyframe").akaze_sublevels == kf.akaze_sublevels);
  const fs::path d = test::tempDir("method_cfg");
  writeFile(d / "paper.yaml", "method: paper\n");
  writeFile(d / "paper3a.yaml", "method: paper\nakaze_sublevels: 3\n");
  writeFile(d / "paper3b.yaml", "akaze_sublevels: 3\nmethod: paper\n");
  writeFile(d / "paper2.yaml", "akaze_sublevels: 2\nmethod: paper\n");
  CHECK(loadParamsFile((d / "paper.yaml").string()).akaze_sublevels == kPaperAkazeSublevels);
  CHECK(loadParamsFile((d / "paper.yaml").string()).tau_a == kPaperTauA);
  CHECK(loadParamsFile((d / "paper3a.yaml").string()).akaze_sublevels == 3);
  CHECK(loadParamsFile((d / "paper3b.yaml").string()).akaze_sublevels == 3);
  CHECK(loadParamsFile((d / "paper2.yaml").string()).akaze_sublevels == 2);  // set explicitly: kept
  VoParams p;
  selectMethod(&p, VoMethod::kPaper);
  CHECK(p.akaze_sublevels == kPaperAkazeSublevels);
  p.akaze_sublevels = 6;
  selectMethod(&p, VoMethod::kPaper);
  CHECK(p.akaze_sublevels == 6);
  // The parameter table's documentation names both methods' defaults as they are.
  auto shown = [](double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  };
  CHECK_THAT(std::string(findParam("tau_a")->doc), Catch::Contains("default " + shown(kf.tau_a)) && Catch::Contains(shown(kPaperTauA)));
  CHECK_THAT(std::string(findParam("akaze_sublevels")->doc),
             Catch::Contains("default " + shown(kf.akaze_sublevels)) && Catch::Contains("method " + shown(kPaperAkazeSublevels)));
  fs::remove_all(d);
}
