// OpenNI2 source tests, without hardware: the real libOpenNI2 (a private copy, see
// tests/openni2_fake/CMakeLists.txt) loads the synthetic device driver libRgbdvoFakeDevice.so.0
// and Debian's .oni player. The fake's behaviour is set through RGBDVO_FAKE_* variables, read
// when OpenNI initialises (device count) or a device is opened (faults); every source here
// holds OpenNI only while it lives, so each test case starts from a fresh OpenNI.
#include "test_support.hpp"

#ifdef RGBDVO_HAVE_OPENNI2

#include "core/odometry.hpp"
#include "drivers/openni2/openni2_source.hpp"
#include "fake_scene.hpp"
#if __has_include("drivers/synth_sequence.hpp")
#include "drivers/synth_sequence.hpp"
#define RGBDVO_TEST_HAVE_SYNTH 1
#endif

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <csignal>
#include <execinfo.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace rgbdvo;

namespace {

// A crash inside OpenNI2 or a driver thread gives Catch2 only "SegFault": print the stack too.
// Catch2 reports first, restores this handler and re-raises, so both appear.
void printStackAndDie(int sig) {
  void* frames[64];
  const int n = backtrace(frames, 64);
  const char head[] = "test_openni2: fatal signal, stack:\n";
  (void)!write(2, head, sizeof(head) - 1);
  backtrace_symbols_fd(frames, n, 2);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}
const bool kStackOnCrash = [] {
  for (int sig : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE}) std::signal(sig, printStackAndDie);
  return true;
}();

const char* kFakeVars[] = {"RGBDVO_FAKE_DEVICES",        "RGBDVO_FAKE_DISCONNECT_AFTER", "RGBDVO_FAKE_RECONNECT_AFTER_MS",
                           "RGBDVO_FAKE_STALL_AFTER",    "RGBDVO_FAKE_NO_REGISTRATION",  "RGBDVO_FAKE_FPS_SCALE",
                           "RGBDVO_FAKE_SCENARIO",       "RGBDVO_FAKE_SEED",             "RGBDVO_FAKE_FRAMES"};

/// Sets the fake driver's variables for one test and clears them all afterwards.
struct FakeEnv {
  FakeEnv(std::initializer_list<std::pair<std::string, std::string>> vars = {}) {
    clear();
    for (const auto& [k, v] : vars) ::setenv(k.c_str(), v.c_str(), 1);
  }
  ~FakeEnv() { clear(); }
  FakeEnv(const FakeEnv&) = delete;
  FakeEnv& operator=(const FakeEnv&) = delete;
  static void clear() {
    for (const char* v : kFakeVars) ::unsetenv(v);
  }
};

std::string openError(const std::string& arg, const SourceOptions& opt = {}) {
  try {
    auto src = makeOpenni2Source(arg, opt);
  } catch (const SourceError& e) {
    return e.what();
  }
  return "";
}

/// Reads until a non-frame item or `max` frames.
struct Run {
  std::vector<Frame> frames;
  SourceItem last;  // the item that ended the run (kFrame when `max` was reached)
};
Run readAll(FrameSource& src, size_t max) {
  Run r;
  while (r.frames.size() < max) {
    SourceItem it = src.next();
    if (it.kind != SourceItem::Kind::kFrame) {
      r.last = std::move(it);
      return r;
    }
    r.frames.push_back(std::move(it.frame));
  }
  r.last.kind = SourceItem::Kind::kFrame;
  return r;
}

/// Fraction of pixels where `depth` equals the fake scene's depth at `units` per metre.
double depthAgreement(const Frame& f, double units) {
  const int w = f.depth.cols, h = f.depth.rows;
  std::vector<float> z(static_cast<size_t>(w) * h);
  // Device timestamps are tick * 1e6 / 30 us; the scene is rendered at tick / 30 s.
  const double tick = std::round(f.utime * 30.0 / 1e6);
  fake::FakeScene::instance().render(tick / 30.0, w, h, z.data(), nullptr);
  size_t same = 0;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const double want = std::lround(z[static_cast<size_t>(v) * w + u] * units);
      same += f.depth.at<uint16_t>(v, u) == (want > 65535 ? 0 : want);
    }
  return static_cast<double>(same) / (static_cast<double>(w) * h);
}

int runChild(const std::string& cmd, std::string* output) {
  const std::string out = (test::tempDir("child") / "out.txt").string();
  const int status = std::system((cmd + " >" + out + " 2>&1").c_str());
  std::ifstream in(out);
  output->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST_CASE("The tests run the private libOpenNI2, which finds the synthetic driver beside it", "[openni2]") {
  const std::string lib = openni2LibraryPath();
  INFO("loaded " << lib);
  REQUIRE(lib.rfind(RGBDVO_OPENNI2_FAKE_ROOT, 0) == 0);
  const auto folders = openni2DriverFolders();
  REQUIRE(folders.size() == 1);
  CHECK(folders[0] == std::string(RGBDVO_OPENNI2_FAKE_ROOT) + "/OpenNI2/Drivers");
  const std::string drivers = [] {
    std::string s;
    for (const auto& d : openni2DriversFound()) s += d + ";";
    return s;
  }();
  CHECK(drivers.find("RgbdvoFakeDevice (libRgbdvoFakeDevice.so.0)") != std::string::npos);
  CHECK(drivers.find("OniFile (libOniFile.so.0)") != std::string::npos);
}

TEST_CASE("The synthetic device delivers frames of the right size, depth scale and timestamps", "[openni2]") {
  FakeEnv env;
  SECTION("default modes: 640x480 at 30 Hz, 1 mm depth, registered and synced") {
    auto src = makeOpenni2Source("", {});
    REQUIRE(src->isLive());
    const std::string d = src->describe();
    INFO(d);
    CHECK(d.find("rgbdvo-fake://0") != std::string::npos);
    CHECK(d.find("registered") != std::string::npos);
    CHECK(d.find("synced") != std::string::npos);
    const CameraIntrinsics cam = src->camera();
    CHECK(cam.width == 640);
    CHECK(cam.height == 480);
    CHECK(cam.depth_scale == 1000.0);
    CHECK(cam.fx == Approx(525.0).epsilon(1e-5));  // from the reported field of view
    CHECK(cam.fy == Approx(525.0).epsilon(1e-5));
    CHECK(cam.cx == 319.5);
    Run r = readAll(*src, 30);
    REQUIRE(r.last.kind == SourceItem::Kind::kFrame);
    REQUIRE(r.frames.size() == 30);
    for (size_t i = 0; i < r.frames.size(); ++i) {
      const Frame& f = r.frames[i];
      INFO("frame " << i << " " << f.source_name);
      CHECK(validateFrame(f, 640, 480).empty());
      CHECK(f.seq == i);
      if (i > 0) {
        const int64_t dt = f.utime - r.frames[i - 1].utime;
        CHECK(dt > 0);
        const double periods = dt * 30.0 / 1e6;  // whole frame periods: nothing paired wrongly
        CHECK(std::abs(periods - std::round(periods)) < 1e-4);
      }
    }
    // The device served what the scene renders at those timestamps (so pairing and units hold).
    CHECK(depthAgreement(r.frames.front(), 1000.0) > 0.999);
    CHECK(depthAgreement(r.frames.back(), 1000.0) > 0.999);
    std::vector<uint8_t> rgb(640 * 480 * 3);
    const Frame& f = r.frames[10];
    fake::FakeScene::instance().render(std::round(f.utime * 30.0 / 1e6) / 30.0, 640, 480, nullptr, rgb.data());
    const cv::Mat want_rgb(480, 640, CV_8UC3, rgb.data());
    cv::Mat got_rgb;
    cv::cvtColor(f.rgb, got_rgb, cv::COLOR_BGR2RGB);  // the source hands out BGR
    CHECK(cv::norm(got_rgb, want_rgb, cv::NORM_INF) == 0);
  }
  SECTION("100 um depth gives depth_scale 10000") {
    auto src = makeOpenni2Source("?depth_format=100um", {});
    CHECK(src->camera().depth_scale == 10000.0);
    Run r = readAll(*src, 5);
    REQUIRE(r.frames.size() == 5);
    CHECK(depthAgreement(r.frames.back(), 10000.0) > 0.999);
  }
  SECTION("320x240 modes scale the intrinsics") {
    auto src = makeOpenni2Source("rgbdvo-fake://0?depth=320x240@30&color=320x240@30", {});
    CHECK(src->camera().width == 320);
    CHECK(src->camera().fx == Approx(262.5).epsilon(1e-5));
    Run r = readAll(*src, 3);
    REQUIRE(r.frames.size() == 3);
    CHECK(validateFrame(r.frames[2], 320, 240).empty());
  }
  SECTION("a camera preset overrides the field of view, depth_scale still follows the device") {
    SourceOptions opt;
    opt.camera_preset = "tum_fr1";
    auto src = makeOpenni2Source("", opt);
    CHECK(src->camera().fx == 517.3);
    CHECK(src->camera().depth_scale == 1000.0);
  }
  SECTION("a device without registration is opened and says so") {
    FakeEnv no_reg({{"RGBDVO_FAKE_NO_REGISTRATION", "1"}});
    auto src = makeOpenni2Source("", {});
    CHECK(src->describe().find("NOT registered") != std::string::npos);
  }
}

#ifdef RGBDVO_TEST_HAVE_SYNTH
TEST_CASE("The synthetic device serves the synthetic bench's scenario, frame for frame", "[openni2][synth]") {
  FakeEnv env({{"RGBDVO_FAKE_SCENARIO", "textured"}, {"RGBDVO_FAKE_FRAMES", "8"}});
  auto src = makeOpenni2Source("", {});
  const CameraIntrinsics cam = src->camera();
  Run r = readAll(*src, 20);
  src.reset();
  INFO(r.last.error);
  // 8 frames, then the scenario is over and the device stops delivering (a timeout).
  REQUIRE(r.frames.size() == 8);
  CHECK(r.last.kind == SourceItem::Kind::kFailed);
  CHECK(r.last.error.find("delivered no frame") != std::string::npos);
  synth::SequenceOptions so;
  so.frames = 8;
  so.camera = CameraIntrinsics{};  // the device's pinhole: 525, 525, 319.5, 239.5, 640x480
  so.camera.depth_scale = 1000.0;   // its DEPTH_1_MM
  CHECK(cam.fx == Approx(so.camera.fx).epsilon(1e-6));  // what the field of view says
  const synth::Sequence seq("textured", so);
  for (const Frame& f : r.frames) {
    const int tick = static_cast<int>(std::lround(f.utime * 30.0 / 1e6));
    INFO("tick " << tick);
    REQUIRE(f.utime == synth::frameUtime(tick) - synth::kStartUtime);
    const Frame want = seq.frame(tick);
    CHECK(cv::countNonZero(f.depth != want.depth) == 0);
    CHECK(cv::norm(f.rgb, want.rgb, cv::NORM_INF) == 0);
  }
  FakeEnv bad({{"RGBDVO_FAKE_SCENARIO", "nonesuch"}});
  const std::string e = openError("");
  CHECK(e.find("cannot open the first OpenNI2 device (OpenNI2: rgbdvo fake driver: RGBDVO_FAKE_SCENARIO=nonesuch: "
               "synthetic scenario 'nonesuch': unknown") != std::string::npos);
}
#endif

TEST_CASE("A recording of the synthetic device plays back the same frames, depth bit-exact", "[openni2]") {
  FakeEnv env;
  const auto dir = test::tempDir("oni_rec");
  const std::string oni = (dir / "rec.oni").string();
  std::vector<Frame> live;
  const int n = recordOni("openni2:", oni, 30, false, [&](const Frame& f) { live.push_back(f); });
  REQUIRE(n == 30);
  REQUIRE(live.size() == 30);

  SECTION("as fast as possible: every frame, in order, then kEnd") {
    auto src = makeOpenni2Source(oni + "?speed=0", {});
    CHECK_FALSE(src->isLive());
    INFO(src->describe());
    CHECK(src->camera().depth_scale == 1000.0);
    CHECK(src->camera().fx == Approx(525.0).epsilon(1e-5));  // the field of view was recorded
    Run r = readAll(*src, 1000);
    REQUIRE(r.last.kind == SourceItem::Kind::kEnd);
    REQUIRE(r.frames.size() >= live.size());  // the recorder may hold a frame or two more
    CHECK(r.frames.size() <= live.size() + 2);
    std::map<int64_t, const Frame*> by_time;
    for (const auto& f : r.frames) by_time[f.utime] = &f;
    CHECK(by_time.size() == r.frames.size());
    for (size_t i = 1; i < r.frames.size(); ++i) CHECK(r.frames[i].utime > r.frames[i - 1].utime);
    for (const Frame& l : live) {
      INFO("live frame " << l.seq << " utime " << l.utime);
      auto it = by_time.find(l.utime);  // tick 0 was recorded first: the file's clock is the device's
      REQUIRE(it != by_time.end());
      CHECK(cv::countNonZero(it->second->depth != l.depth) == 0);
      CHECK(cv::norm(it->second->rgb, l.rgb, cv::NORM_INF) == 0);
    }
    CHECK(src->next().kind == SourceItem::Kind::kEnd);
  }
  SECTION("at the recorded speed: paced like the device") {
    const auto t0 = std::chrono::steady_clock::now();
    auto src = makeOpenni2Source(oni, {});  // SourceOptions::playback_speed = 1
    CHECK(src->isLive());
    Run r = readAll(*src, 1000);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    REQUIRE(r.last.kind == SourceItem::Kind::kEnd);
    CHECK(r.frames.size() >= 25);  // at speed 1 a slow reader may lose a frame
    // 29 periods of 33 ms at least: the player slept between frames.
    CHECK(s > 0.7 * 29 / 30.0);
  }
  SECTION("a mode that differs from the recording is refused") {
    const std::string e = openError(oni + "?color=320x240@30");
    CHECK(e.find("color=320x240@30 requested, but the recording has color 640x480@30 rgb888") != std::string::npos);
  }
}

TEST_CASE("A device unplugged or stalled mid-run ends the stream with kFailed and a message", "[openni2]") {
  SECTION("unplugged: OpenNI's device-disconnected event") {
    FakeEnv env({{"RGBDVO_FAKE_DISCONNECT_AFTER", "10"}});
    auto src = makeOpenni2Source("", {});
    Run r = readAll(*src, 100);
    INFO(r.last.error);
    REQUIRE(r.last.kind == SourceItem::Kind::kFailed);
    CHECK(r.last.error.find("rgbdvo-fake://0' was unplugged") != std::string::npos);
    CHECK(r.last.error.find('\n') == std::string::npos);
    CHECK(r.frames.size() >= 5);
    CHECK(r.frames.size() <= 10);
    CHECK(src->next().kind == SourceItem::Kind::kFailed);  // stays failed, no crash
  }
  SECTION("stalled: no frame within timeout_ms") {
    FakeEnv env({{"RGBDVO_FAKE_STALL_AFTER", "6"}});
    auto src = makeOpenni2Source("?timeout_ms=400", {});
    const auto t0 = std::chrono::steady_clock::now();
    Run r = readAll(*src, 100);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    INFO(r.last.error);
    REQUIRE(r.last.kind == SourceItem::Kind::kFailed);
    CHECK(r.last.error.find("delivered no frame for 400 ms") != std::string::npos);
    CHECK(r.frames.size() <= 6);  // 6 served (a reader starved for a frame period loses one)
    CHECK(r.frames.size() >= 4);
    CHECK(s > 0.4);
  }
}

TEST_CASE("With reconnect on, an unplugged device that comes back is reopened and the stream goes on", "[openni2]") {
  SECTION("it comes back") {
    FakeEnv env({{"RGBDVO_FAKE_DISCONNECT_AFTER", "8"}, {"RGBDVO_FAKE_RECONNECT_AFTER_MS", "300"}});
    auto src = makeOpenni2Source("?reconnect=on&reconnect_timeout_s=10", {});
    Run r = readAll(*src, 20);  // each device instance serves 8 frames: at least two reconnects
    INFO(r.last.error);
    REQUIRE(r.frames.size() == 20);
    for (size_t i = 1; i < r.frames.size(); ++i) {
      CHECK(r.frames[i].seq == i);
      CHECK(r.frames[i].utime > r.frames[i - 1].utime);
    }
    CHECK(src->describe().find("reconnects") != std::string::npos);
  }
  SECTION("it does not come back within reconnect_timeout_s") {
    FakeEnv env({{"RGBDVO_FAKE_DISCONNECT_AFTER", "5"}});
    SourceOptions opt;
    opt.reconnect = true;
    auto src = makeOpenni2Source("?reconnect_timeout_s=1", opt);
    Run r = readAll(*src, 100);
    INFO(r.last.error);
    REQUIRE(r.last.kind == SourceItem::Kind::kFailed);
    CHECK(r.last.error.find("did not come back within 1 s") != std::string::npos);
  }
}

TEST_CASE("No device gives one line listing the drivers found and what to check, and a non-zero exit", "[openni2]") {
  FakeEnv env({{"RGBDVO_FAKE_DEVICES", "0"}});
  SECTION("first device") {
    const std::string e = openError("");
    INFO(e);
    CHECK(e.find("no OpenNI2 device found (OpenNI2: DeviceOpen using default: no devices found)") != std::string::npos);
    CHECK(e.find("RgbdvoFakeDevice (libRgbdvoFakeDevice.so.0)") != std::string::npos);
    CHECK(e.find("OniFile (libOniFile.so.0)") != std::string::npos);
    CHECK(e.find("udev rules for USB 1d27:*") != std::string::npos);
    CHECK(e.find("libFreenectDriver.so.0") != std::string::npos);
    CHECK(e.find('\n') == std::string::npos);
  }
  SECTION("a URI that is not there") {
    FakeEnv one;  // one device present, ask for another
    const std::string e = openError("rgbdvo-fake://7");
    INFO(e);
    CHECK(e.find("cannot open device 'rgbdvo-fake://7'") != std::string::npos);
    CHECK(e.find("devices present: rgbdvo-fake://0 (Synthetic RGB-D)") != std::string::npos);
  }
  SECTION("rgbdvo record-oni exits 1 with the message") {
    const std::string cmd = "env LD_LIBRARY_PATH=" + std::string(RGBDVO_OPENNI2_FAKE_ROOT) + " RGBDVO_FAKE_DEVICES=0 " +
                            test::binPath("rgbdvo") + " record-oni --source openni2: --out " +
                            (test::tempDir("nodev") / "x.oni").string();
    std::string out;
    const int rc = runChild(cmd, &out);
    INFO(out);
    CHECK(rc == 1);
    CHECK(out.find("no OpenNI2 device found") != std::string::npos);
    CHECK(out.find("RgbdvoFakeDevice") != std::string::npos);
  }
}

TEST_CASE("A stream mode the device lacks gives an error listing the modes it has", "[openni2]") {
  FakeEnv env;
  SECTION("colour") {
    const std::string e = openError("?color=1280x1024@30");
    INFO(e);
    CHECK(e.find("has no colour mode 1280x1024@30 rgb888; it has: 640x480@30 rgb888, 320x240@30 rgb888") != std::string::npos);
  }
  SECTION("depth") {
    const std::string e = openError("?depth=640x480@60&depth_format=100um");
    INFO(e);
    CHECK(e.find("has no depth mode 640x480@60 100um; it has: 640x480@30 1mm, 640x480@30 100um, 320x240@30 1mm") != std::string::npos);
  }
  SECTION("sizes that differ") {
    const std::string e = openError("?depth=320x240@30");
    CHECK(e.find("differ in size") != std::string::npos);
  }
}

TEST_CASE("Bad openni2 options are refused with the key and what was expected", "[openni2]") {
  CHECK(openError("?speed=fast").find("speed=fast: expected a number") != std::string::npos);
  CHECK(openError("?depth=640x480").find("depth=640x480: expected WIDTHxHEIGHT@FPS") != std::string::npos);
  CHECK(openError("?bogus=1").find("unknown option 'bogus' (known: depth,") != std::string::npos);
  CHECK(openError("?sync").find("option 'sync' has no value") != std::string::npos);
  CHECK(openError("/nonexistent/x.oni").find("no such recording '/nonexistent/x.oni'") != std::string::npos);
}

TEST_CASE("A file that is not an .oni recording is named with the reason", "[openni2]") {
  const auto dir = test::tempDir("notoni");
  const std::string path = (dir / "junk.oni").string();
  std::ofstream(path) << "this is not a recording, just text";
  const std::string e = openError(path);
  INFO(e);
  CHECK(e.find("OpenNI2 cannot open the recording") != std::string::npos);
  CHECK(e.find("not an .oni recording (magic 'this', expected 'NI10')") != std::string::npos);
}

TEST_CASE("The OpenNI 1.x Kinect recording 3DJ_Test/test.oni plays through OpenNI2", "[openni2][data]") {
  RGBDVO_REQUIRE_DATA(oni, "oni/3DJ_Test/test.oni");
  auto src = makeOpenni2Source(oni + "?speed=0", {});
  INFO(src->describe());
  const CameraIntrinsics cam = src->camera();
  CHECK(cam.width == 640);
  CHECK(cam.height == 480);
  CHECK(cam.depth_scale == 1000.0);  // recorded as DEPTH_1_MM
  CHECK(cam.fx > 400);
  CHECK(cam.fx < 700);
  Run r = readAll(*src, 100);
  REQUIRE(r.last.kind == SourceItem::Kind::kEnd);
  // 12 depth + 12 colour frames, colour 11.7 ms before its depth: 12 pairs.
  REQUIRE(r.frames.size() == 12);
  for (size_t i = 0; i < r.frames.size(); ++i) {
    const Frame& f = r.frames[i];
    CHECK(validateFrame(f, 640, 480).empty());
    if (i > 0) CHECK(f.utime - r.frames[i - 1].utime == Approx(33338).margin(50));
    const double valid = cv::countNonZero(f.depth) / (640.0 * 480.0);
    CHECK(valid > 0.5);
    double lo = 0, hi = 0;
    cv::minMaxLoc(f.depth, &lo, &hi, nullptr, nullptr, f.depth > 0);
    CHECK(lo > 300);    // mm: a Kinect sees nothing closer than ~0.4 m
    CHECK(hi < 10001);  // nor beyond 10 m
    CHECK(cv::mean(f.rgb)[0] > 5);  // decoded (JPEG in the file), not black
  }
}

TEST_CASE("The empty recording Kinect-Gesture-Recognition/recording.oni gives a clear message", "[openni2][data]") {
  RGBDVO_REQUIRE_DATA(oni, "oni/Kinect-Gesture-Recognition/recording.oni");
  const std::string e = openError(oni);
  INFO(e);
  CHECK(e.find("OpenNI2 cannot open the recording") != std::string::npos);
  CHECK(e.find("the recording is empty (header version 1.0.1.0, maxTimestamp 0: no frames were recorded)") != std::string::npos);
  CHECK(e.find('\n') == std::string::npos);
}

bool haveRunCommand() {
  std::string out;
  runChild(test::binPath("rgbdvo") + " --help", &out);
  return out.find("\n  run ") != std::string::npos;
}

size_t poseLines(const std::string& path) {
  std::ifstream in(path);
  size_t n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty() && line[0] != '#';
  return n;
}

TEST_CASE("rgbdvo run on the synthetic device: an unplug ends the run with the trajectory flushed, no device exits 1", "[openni2][run]") {
  if (!haveRunCommand()) {
    WARN("skipped: this build has no 'rgbdvo run'");
    return;
  }
  const auto dir = test::tempDir("run_unplug");
  const std::string traj = (dir / "traj.txt").string();
  const std::string env = "env LD_LIBRARY_PATH=" + std::string(RGBDVO_OPENNI2_FAKE_ROOT) + " ";
  SECTION("unplugged after 20 frames") {
    std::string out;
    const int rc = runChild(env + "RGBDVO_FAKE_DISCONNECT_AFTER=20 " + test::binPath("rgbdvo") + " run --source openni2: --trajectory " + traj + " --quiet", &out);
    INFO(out);
    CHECK(rc == 1);
    CHECK(out.find("unplugged") != std::string::npos);
    // Every frame the odometry took is in the file (live frames the VO was too slow for are
    // dropped by the runtime, so fewer than 20 may have been processed).
    const size_t n = poseLines(traj);
    CHECK(n >= 1);
    CHECK(n <= 20);
    const auto at = out.find(" processed");
    if (at != std::string::npos) {
      const auto b = out.find_last_not_of("0123456789", at - 1);
      CHECK(n == std::stoul(out.substr(b + 1, at - b - 1)));
    }
  }
  SECTION("no device") {
    std::string out;
    const int rc = runChild(env + "RGBDVO_FAKE_DEVICES=0 " + test::binPath("rgbdvo") + " run --source openni2: --trajectory " + traj, &out);
    INFO(out);
    CHECK(rc == 1);
    CHECK(out.find("no OpenNI2 device found") != std::string::npos);
  }
}

TEST_CASE("The odometry on a recording of the synthetic device tracks the device's known trajectory", "[openni2][vo]") {
  FakeEnv env;
  const auto dir = test::tempDir("oni_vo");
  const std::string oni = (dir / "rec.oni").string();
  std::vector<Frame> live;
  REQUIRE(recordOni("openni2:", oni, 30, false, [&](const Frame& f) { live.push_back(f); }) == 30);
  auto src = makeOpenni2Source(oni + "?speed=0", {});
  Odometry vo_oni(src->camera(), VoParams{});
  Odometry vo_live(src->camera(), VoParams{});
  Eigen::Isometry3d T_gt0 = Eigen::Isometry3d::Identity();
  double se = 0;
  int n = 0, ok = 0, compared = 0;
  bool same_stream = true;
  for (;;) {
    SourceItem it = src->next();
    if (it.kind != SourceItem::Kind::kFrame) {
      REQUIRE(it.kind == SourceItem::Kind::kEnd);
      break;
    }
    const FrameResult r = vo_oni.process(it.frame);
    if (same_stream && static_cast<size_t>(n) < live.size()) {
      // The same frames live and played back: the same poses, bit for bit. On a loaded machine the
      // live callback can miss a frame the recorder kept; the comparison stops there.
      if (live[n].utime != it.frame.utime) {
        WARN("live frame " << n << " at " << live[n].utime << " us, recording at " << it.frame.utime << " us: comparison stops");
        same_stream = false;
      } else {
        const FrameResult l = vo_live.process(live[n]);
        CHECK(l.T_world_cur.matrix() == r.T_world_cur.matrix());
        ++compared;
      }
    }
    const Eigen::Isometry3d T_gt = fake::fakeTrajectory(std::round(it.frame.utime * 30.0 / 1e6) / 30.0);
    if (n == 0) T_gt0 = T_gt;
    // Both start at the origin: compare positions relative to the first frame.
    se += ((T_gt0.inverse() * T_gt).translation() - r.T_world_cur.translation()).squaredNorm();
    ok += r.status == VoStatus::kSuccess;
    ++n;
  }
  const double rmse = std::sqrt(se / n);
  INFO("frames " << n << ", success " << ok << ", translation RMSE " << rmse << " m");
  REQUIRE(n >= 30);
  CHECK(compared >= 10);  // live and played back agreed bit for bit over at least these frames
  CHECK(ok >= n - 2);     // all but the first frame (and at most one more) succeed
  // Measured 1.2 mm; with fx and fy 10 % off it is 3.2 cm, with depth_scale 5000 for 1000 8.4 cm.
  CHECK(rmse < 0.02);
  WARN("odometry on the synthetic .oni: " << n << " frames, translation RMSE " << rmse << " m");
}

#endif  // RGBDVO_HAVE_OPENNI2
