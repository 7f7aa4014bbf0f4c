// LCM in one process: message types, field round trips, every frame of a replay reaching a memq
// subscriber, the non-blocking publisher queue, log files, and clear errors for bad URLs.
#ifdef RGBDVO_HAVE_LCM  // the whole file: a build with -DRGBDVO_WITH_LCM=OFF has no LCM tests
#include "fake_source.hpp"
#include "config/config.hpp"
#include "core/robust_motion.hpp"
#include "lcm/bus.hpp"
#include "lcm/wire_check.hpp"
#include "test_support.hpp"
#include "tools/app/runtime.hpp"
#include "tools/app/sinks.hpp"

#include "rgbdvo/info_t.hpp"
#include "rgbdvo/odometry_t.hpp"
#include "rgbdvo/pose_t.hpp"
#include "rgbdvo/tuning_event_t.hpp"

#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <thread>

using namespace rgbdvo;
using namespace rgbdvo::test;

namespace {

// Runs a listener's handle() loop on its own thread until destroyed.
struct ListenThread {
  LcmListener& l;
  std::atomic<bool> run{true};
  std::thread t;
  explicit ListenThread(LcmListener& listener) : l(listener), t([this] {
    while (run.load()) l.handle(20);
  }) {}
  ~ListenThread() {
    run.store(false);
    t.join();
  }
  void waitFor(uint64_t n_odometry, uint64_t n_pose, double timeout_s = 5) {
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(timeout_s)) {
      const ListenerStats s = l.stats();
      if (s.n_odometry >= n_odometry && s.n_pose >= n_pose) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
};

Cmd shell(const std::string& cmd) { return runCaptured(cmd + " 2>&1"); }

}  // namespace

TEST_CASE("rgbdvo.pose_t has bot_core.pose_t's fingerprint, so bot_core tools decode it") {
  // 0x170b77d82958082f: the base hash lcm-gen writes for bot_core/pose_t.lcm (utime, pos[3],
  // vel[3], orientation[4], rotation_rate[3], accel[3]); the package name is not part of it.
  // The fingerprint on the wire (getHash) is that rotated left by one bit.
  const uint64_t base = 0x170b77d82958082fULL;
  CHECK(static_cast<uint64_t>(rgbdvo::pose_t::getHash()) == ((base << 1) | (base >> 63)));
  CHECK(std::string(rgbdvo::pose_t::getTypeName()) == "pose_t");
  // Our other types must not collide with it.
  CHECK(rgbdvo::odometry_t::getHash() != rgbdvo::pose_t::getHash());
  CHECK(rgbdvo::tuning_event_t::getHash() != rgbdvo::odometry_t::getHash());
}

TEST_CASE("Every frame of a replay reaches a memq subscriber as one pose and one odometry message with consecutive seq") {
  FakeSourceOptions o;
  o.frames = 120;
  Runtime rt(std::make_unique<FakeSource>(o), o.camera, VoParams{}, {});
  auto bus = LcmBus::open("memq://");
  auto pub = std::make_shared<LcmPublisher>(bus, LcmChannels{});
  rt.addSink(std::make_shared<LcmSink>(pub));
  LcmListener listener(bus, LcmChannels{}, /*keep_history=*/true);
  RunSummary s;
  {
    ListenThread lt(listener);
    s = rt.run();
    REQUIRE(pub->flush(5));
    lt.waitFor(120, 120);
  }
  REQUIRE(s.counters.processed == 120);
  const auto seqs = listener.odometrySeqs();
  REQUIRE(seqs.size() == 120);
  for (size_t i = 0; i < seqs.size(); ++i) REQUIRE(seqs[i] == static_cast<int64_t>(i));
  const auto pose_ut = listener.poseUtimes(), odo_ut = listener.odometryUtimes();
  REQUIRE(pose_ut.size() == 120);
  for (size_t i = 0; i < 120; ++i) {
    CHECK(pose_ut[i] == o.utime0 + static_cast<int64_t>(i) * o.period_us);
    CHECK(odo_ut[i] == pose_ut[i]);
  }
  const ListenerStats st = listener.stats();
  CHECK(st.gaps == 0);
  CHECK(st.decode_errors == 0);
  const PublisherStats ps = pub->stats();
  CHECK(ps.published == 240);
  CHECK(ps.dropped_full == 0);
}

TEST_CASE("Published messages carry the frame result's fields, quaternions w-first, velocities by finite difference") {
  auto bus = LcmBus::open("memq://");
  rgbdvo::odometry_t got_o{};
  std::vector<rgbdvo::pose_t> got_p;
  struct H {
    rgbdvo::odometry_t* o;
    std::vector<rgbdvo::pose_t>* p;
    void odo(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::odometry_t* m) { *o = *m; }
    void pose(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::pose_t* m) { p->push_back(*m); }
  } h{&got_o, &got_p};
  bus->lcm().subscribe("RGBDVO_ODOMETRY", &H::odo, &h);
  bus->lcm().subscribe("RGBDVO_POSE", &H::pose, &h);
  {
    LcmPublisher pub(bus, LcmChannels{});
    pub.setBodyFrame(Eigen::Isometry3d::Identity());  // body = camera: the fields as computed (body frames: test_package)
    FrameResult r0;
    r0.seq = 6;
    r0.utime = 2'000'000;
    r0.status = VoStatus::kFirstFrame;
    REQUIRE(pub.publishFrame(r0, 0, 0));
    FrameResult r;
    r.seq = 7;
    r.utime = 2'100'000;  // 0.1 s later
    r.ref_seq = 6;
    r.status = VoStatus::kRansacFailed;
    r.n_detected = 500;
    r.n_with_depth = 400;
    r.n_matched = 200;
    r.n_loop1 = 120;
    r.n_loop2 = 90;
    r.residual_rms_m = 0.004;
    r.d_e1_used_m = 0.045;
    r.d_e2_used_m = 0.0045;
    r.raises1 = 1;
    r.raises2 = 2;
    r.params_version = 3;
    r.times.detect = 31.5;
    r.times.total = 40.25;
    const Eigen::AngleAxisd rot(0.2, Eigen::Vector3d::UnitZ());
    r.T_ref_cur = Eigen::Translation3d(0.01, -0.02, 0.03) * rot;
    r.T_world_cur = Eigen::Translation3d(0.05, 0, 0) * rot;
    REQUIRE(pub.publishFrame(r, 11, 2));
    REQUIRE(pub.flush(2));
  }
  for (int i = 0; i < 4; ++i) bus->lcm().handleTimeout(200);
  CHECK(got_o.seq == 7);
  CHECK(got_o.ref_seq == 6);
  CHECK(got_o.utime == 2'100'000);
  CHECK(got_o.status == rgbdvo::odometry_t::STATUS_RANSAC_FAILED);
  CHECK(got_o.n_detected == 500);
  CHECK(got_o.n_with_depth == 400);
  CHECK(got_o.n_matched == 200);
  CHECK(got_o.n_loop1 == 120);
  CHECK(got_o.n_loop2 == 90);
  CHECK(got_o.residual_rms_m == 0.004);
  CHECK(got_o.raises2 == 2);
  CHECK(got_o.params_version == 3);
  CHECK(got_o.dropped_frames == 11);
  CHECK(got_o.skipped_frames == 2);
  CHECK(got_o.t_detect_ms == Approx(31.5));
  CHECK(got_o.t_total_ms == Approx(40.25));
  CHECK(got_o.translation[1] == Approx(-0.02));
  CHECK(got_o.orientation[0] == Approx(std::cos(0.1)));  // w first
  CHECK(got_o.orientation[3] == Approx(std::sin(0.1)));
  REQUIRE(got_p.size() == 2);
  const rgbdvo::pose_t& p = got_p[1];
  CHECK(p.pos[0] == Approx(0.05));
  CHECK(p.vel[0] == Approx(0.5));                  // 0.05 m in 0.1 s
  CHECK(p.rotation_rate[2] == Approx(2.0));        // 0.2 rad in 0.1 s, about camera z
  CHECK(p.accel[0] == 0);
  CHECK(got_p[0].vel[0] == 0);                     // first message: no difference yet
}

TEST_CASE("odometry_t carries the frame's covariance in the body frame, and an odometry_t from before the covariance fields still decodes") {
  auto bus = LcmBus::open("memq://");
  std::vector<rgbdvo::odometry_t> got;
  struct H {
    std::vector<rgbdvo::odometry_t>* o;
    void odo(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::odometry_t* m) { o->push_back(*m); }
  } h{&got};
  bus->lcm().subscribe("RGBDVO_ODOMETRY", &H::odo, &h);
  Eigen::Matrix<double, 6, 6> C;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) C(i, j) = (i == j ? 1e-4 * (i + 1) : 1e-6 * (i + j));
  Eigen::Isometry3d T_body_cam = Eigen::Isometry3d::Identity();
  T_body_cam.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // camera z forward = body x
  T_body_cam.translation() = Eigen::Vector3d(0.1, 0, 0.3);
  {
    LcmPublisher pub(bus, LcmChannels{});
    pub.setBodyFrame(T_body_cam);
    FrameResult r;
    r.seq = 1;
    r.utime = 1000;
    r.status = VoStatus::kSuccess;
    r.cov_valid = true;
    r.cov_ref_cur = C;
    REQUIRE(pub.publishFrame(r, 0, 0));
    FrameResult first;
    first.seq = 2;
    first.utime = 2000;
    first.status = VoStatus::kFirstFrame;
    REQUIRE(pub.publishFrame(first, 0, 0));
    REQUIRE(pub.flush(2));
  }
  for (int i = 0; i < 4; ++i) bus->lcm().handleTimeout(200);
  REQUIRE(got.size() == 2);
  CHECK(got[0].covariance_valid);
  const Eigen::Matrix<double, 6, 6> expect = conjugateCovariance(C, T_body_cam);
  for (int i = 0; i < 36; ++i) CHECK(got[0].covariance[i] == Approx(expect(i / 6, i % 6)).margin(1e-15));
  // Independently of the conjugation: the rotation block is only re-axed (the lever arm moves
  // translation only), so the variance about body x (forward) is the camera's about z, about
  // body y (left) the camera's about -x.
  CHECK(got[0].covariance[3 * 6 + 3] == Approx(C(5, 5)));
  CHECK(got[0].covariance[4 * 6 + 4] == Approx(C(3, 3)));
  CHECK(got[0].covariance[3 * 6 + 4] == Approx(-C(5, 3)));
  CHECK_FALSE(got[1].covariance_valid);
  for (double v : got[1].covariance) CHECK(v == 0);

  // The bytes of the older type: the same fields up to params_version, its own fingerprint.
  rgbdvo::odometry_t m{};
  m.utime = 42;
  m.seq = 9;
  m.params_version = 5;
  m.translation[1] = 0.25;
  m.covariance_valid = true;
  std::vector<uint8_t> bytes(static_cast<size_t>(m.getEncodedSize()));
  REQUIRE(m.encode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()));
  bytes.resize(bytes.size() - 1 - 36 * 8 - 8);  // less covariance_valid, covariance, device_utime
  const uint64_t before = 0x1b505cace1f67883ULL;
  for (int i = 0; i < 8; ++i) bytes[i] = static_cast<uint8_t>(before >> (8 * (7 - i)));
  CHECK_FALSE(lcmwire::checkWire<rgbdvo::odometry_t>(bytes.data(), bytes.size()).ok);
  rgbdvo::odometry_t back{};
  back.covariance_valid = true;
  const lcmwire::WireCheck c = lcmwire::decodeChecked(bytes.data(), bytes.size(), back);
  INFO(c.why);
  REQUIRE(c.ok);
  CHECK(c.size == bytes.size());
  CHECK(back.utime == 42);
  CHECK(back.seq == 9);
  CHECK(back.params_version == 5);
  CHECK(back.translation[1] == 0.25);
  CHECK_FALSE(back.covariance_valid);
  // A truncated old message is refused, saying so.
  bytes.resize(100);
  const lcmwire::WireCheck bad = lcmwire::decodeChecked(bytes.data(), bytes.size(), back);
  CHECK_FALSE(bad.ok);
  CHECK_THAT(bad.why, Catch::Contains("before the covariance"));

  // An odometry_t from before device_utime (with the covariance): decoded with device_utime 0.
  m.device_utime = 77;
  m.covariance[7] = 0.5;
  std::vector<uint8_t> v2(static_cast<size_t>(m.getEncodedSize()));
  REQUIRE(m.encode(v2.data(), 0, static_cast<int>(v2.size())) == static_cast<int>(v2.size()));
  v2.resize(v2.size() - 8);
  const uint64_t before_device = 0x8c9ae8aee275d8c6ULL;
  for (int i = 0; i < 8; ++i) v2[i] = static_cast<uint8_t>(before_device >> (8 * (7 - i)));
  rgbdvo::odometry_t back2{};
  back2.device_utime = 5;
  const lcmwire::WireCheck c2 = lcmwire::decodeChecked(v2.data(), v2.size(), back2);
  INFO(c2.why);
  REQUIRE(c2.ok);
  CHECK(c2.size == v2.size());
  CHECK(back2.utime == 42);
  CHECK(back2.covariance_valid);
  CHECK(back2.covariance[7] == 0.5);
  CHECK(back2.device_utime == 0);
}

TEST_CASE("With setHostUtime, pose_t and odometry_t carry the host's receipt time, odometry_t the device stamp beside it, the rates stay on the capture clock") {
  auto bus = LcmBus::open("memq://");
  std::vector<rgbdvo::pose_t> poses;
  std::vector<rgbdvo::odometry_t> odos;
  struct H {
    std::vector<rgbdvo::pose_t>* p;
    std::vector<rgbdvo::odometry_t>* o;
    void pose(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::pose_t* m) { p->push_back(*m); }
    void odo(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::odometry_t* m) { o->push_back(*m); }
  } h{&poses, &odos};
  bus->lcm().subscribe("RGBDVO_POSE", &H::pose, &h);
  bus->lcm().subscribe("RGBDVO_ODOMETRY", &H::odo, &h);
  {
    LcmPublisher pub(bus, LcmChannels{});
    pub.setBodyFrame(Eigen::Isometry3d::Identity());
    pub.setHostUtime(true);
    for (int k = 0; k < 3; ++k) {
      FrameResult r;
      r.seq = static_cast<uint64_t>(k);
      r.utime = 100000 * k;                                   // device clock, 10 Hz from 0
      r.host_utime = k < 2 ? 1'700'000'000'000'000 + 130000 * k : 0;  // receipt, jittered; the last unset
      r.T_world_cur = Eigen::Translation3d(0.1 * k, 0, 0) * Eigen::Isometry3d::Identity();
      REQUIRE(pub.publishFrame(r, 0, 0));
    }
    REQUIRE(pub.flush(2));
  }
  for (int i = 0; i < 6 && odos.size() < 3; ++i) bus->lcm().handleTimeout(200);
  REQUIRE(poses.size() == 3);
  REQUIRE(odos.size() == 3);
  CHECK(poses[0].utime == 1'700'000'000'000'000);
  CHECK(poses[1].utime == 1'700'000'000'130'000);
  CHECK(odos[1].utime == poses[1].utime);
  CHECK(odos[1].device_utime == 100000);       // the device's stamp kept alongside the host's
  CHECK(poses[2].utime == 200000);             // no receipt time: the capture time
  CHECK(odos[2].device_utime == 200000);
  CHECK(poses[1].vel[0] == Approx(1.0));       // 0.1 m in the capture clock's 0.1 s, not the receipt's 0.13 s
}

TEST_CASE("A tuning event round-trips every field, extras included") {
  auto bus = LcmBus::open("memq://");
  rgbdvo::tuning_event_t got{};
  int n = 0;
  struct H {
    rgbdvo::tuning_event_t* g;
    int* n;
    void on(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::tuning_event_t* m) {
      *g = *m;
      ++*n;
    }
  } h{&got, &n};
  bus->lcm().subscribe("MY_TUNING", &H::on, &h);
  LcmChannels ch;
  ch.tuning = "MY_TUNING";
  {
    LcmPublisher pub(bus, ch);
    TuningEvent e;
    e.kind = TuningEvent::Kind::kFinished;
    e.utime = 123456789;
    e.job_id = 4;
    e.trigger_seq = 77;
    e.window_first_seq = 68;
    e.window_last_seq = 77;
    e.evaluations = 60;
    e.duration_ms = 950.5;
    e.theta_old = {0.03, 0.8, 0.003, 0.8, 0.002};
    e.theta_new = {0.05, 0.6, 0.01, 0.7, 0.0015};
    e.extra_names = {"max_hamming"};
    e.extra_old = {120};
    e.extra_new = {90};
    e.fitness_before = 0.4;
    e.fitness_after = 0.1;
    e.params_version = 2;
    e.message = "applied";
    REQUIRE(pub.publishTuning(e));
    REQUIRE(pub.flush(2));
  }
  bus->lcm().handleTimeout(500);
  REQUIRE(n == 1);
  CHECK(got.kind == rgbdvo::tuning_event_t::KIND_FINISHED);
  CHECK(got.utime == 123456789);
  CHECK(got.job_id == 4);
  CHECK(got.trigger_seq == 77);
  CHECK(got.window_first_seq == 68);
  CHECK(got.window_last_seq == 77);
  CHECK(got.evaluations == 60);
  CHECK(got.duration_ms == 950.5);
  CHECK(got.theta_old[4] == 0.002);
  CHECK(got.theta_new[0] == 0.05);
  REQUIRE(got.n_extra == 1);
  CHECK(got.extra_names[0] == "max_hamming");
  CHECK(got.extra_new[0] == 90);
  CHECK(got.fitness_after == 0.1);
  CHECK(got.params_version == 2);
  CHECK(got.message == "applied");
}

TEST_CASE("A full publisher queue drops and counts instead of blocking the caller") {
  auto bus = LcmBus::open("memq://");
  LcmListener listener(bus, LcmChannels{});
  ListenThread lt(listener);
  LcmPublisher pub(bus, LcmChannels{}, /*capacity=*/2);
  FrameResult r;
  const int n = 20000;
  int refused = 0;
  for (int i = 0; i < n; ++i) {
    r.seq = static_cast<uint64_t>(i);
    r.utime = i;
    refused += pub.publishFrame(r, 0, 0) ? 0 : 1;
  }
  REQUIRE(pub.flush(5));
  const PublisherStats ps = pub.stats();
  INFO("refused " << refused << " of " << n);
  CHECK(refused > 0);  // a tight loop outruns the sending thread; nothing waited for it
  CHECK(ps.dropped_full == 2u * static_cast<uint64_t>(refused));
  CHECK(ps.queued + ps.dropped_full == 2u * n);
  CHECK(ps.published == ps.queued);  // what was accepted was sent
}

TEST_CASE("Listeners come and go while another thread dispatches on the same bus") {
  // lcm-cpp's unsubscribe deletes the subscription (and so the listener's handler object) at
  // once, even while another thread is inside that handler; liblcm 1.3.1 also shortens the
  // handler list that a dispatch is walking. LcmBus::handle and the listener's constructor and
  // destructor share one lock, so a listener never dies under a dispatch in flight: under ASan,
  // a use-after-free here is a report, not luck.
  auto bus = LcmBus::open("memq://");
  LcmListener keeper(bus, LcmChannels{});
  LcmPublisher pub(bus, LcmChannels{}, /*capacity=*/4096, /*poll_ms=*/0.5);
  std::atomic<bool> run{true};
  std::thread dispatcher([&] {
    while (run.load()) {
      bus->handle(2);
      std::this_thread::yield();
    }
  });
  std::thread producer([&] {
    FrameResult r;
    for (int64_t i = 0; run.load(); ++i) {
      r.seq = i;
      pub.publishFrame(r, 0, 0);
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  int made = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (made < 100 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
    LcmListener l(bus, LcmChannels{});
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ++made;
  }
  run.store(false);
  producer.join();
  dispatcher.join();
  INFO(made << " listeners made and destroyed");
  CHECK(made >= 20);
  const ListenerStats st = keeper.stats();
  CHECK(st.n_odometry > 0);
  CHECK(st.decode_errors == 0);
}

TEST_CASE("A file:// log written by the publisher decodes frame by frame") {
  const auto dir = tempDir("lcm_file");
  const std::string log = (dir / "run.lcmlog").string();
  {
    FakeSourceOptions o;
    o.frames = 25;
    Runtime rt(std::make_unique<FakeSource>(o), o.camera, VoParams{}, {});
    auto pub = std::make_shared<LcmPublisher>(LcmBus::open("file://" + log + "?mode=w"), LcmChannels{});
    rt.addSink(std::make_shared<LcmSink>(pub));
    rt.run();
  }
  lcm::LogFile f(log, "r");
  REQUIRE(f.good());
  int poses = 0;
  std::vector<int64_t> seqs;
  while (const lcm::LogEvent* ev = f.readNextEvent()) {
    if (ev->channel == "RGBDVO_POSE") {
      rgbdvo::pose_t p;
      REQUIRE(p.decode(ev->data, 0, ev->datalen) == ev->datalen);
      ++poses;
    } else if (ev->channel == "RGBDVO_ODOMETRY") {
      rgbdvo::odometry_t m;
      REQUIRE(m.decode(ev->data, 0, ev->datalen) == ev->datalen);
      seqs.push_back(m.seq);
    }
  }
  CHECK(poses == 25);
  REQUIRE(seqs.size() == 25);
  for (size_t i = 0; i < seqs.size(); ++i) CHECK(seqs[i] == static_cast<int64_t>(i));
  // The same log through `rgbdvo listen` (file provider, as fast as possible).
  const Cmd c = shell(binPath("rgbdvo") + " listen --quiet --lcm 'file://" + log + "?mode=r&speed=0'");
  INFO(c.out);
  CHECK(c.rc == 0);
  CHECK(c.out.find("pose=25 odometry=25 ") != std::string::npos);
  CHECK(c.out.find("first_seq=0 last_seq=24 gaps=0 missing=0") != std::string::npos);
}

TEST_CASE("rgbdvo run's info_t names the method and every knob that ran, the paper's theta first") {
  const auto dir = tempDir("lcm_info");
  const std::string log = (dir / "run.lcmlog").string();
  for (const std::string set : {"op2", "keyframe"}) {
    CAPTURE(set);
    const Cmd c = shell(binPath("rgbdvo") + " run --quiet --source synth:textured --frames 3 --params " + set + " --trajectory " +
                        (dir / "t.txt").string() + " --lcm 'file://" + log + "?mode=w'");
    INFO(c.out);
    REQUIRE(c.rc == 0);
    lcm::LogFile f(log, "r");
    REQUIRE(f.good());
    std::string params;
    while (const lcm::LogEvent* ev = f.readNextEvent())
      if (ev->channel == "RGBDVO_INFO") {
        rgbdvo::info_t m;
        REQUIRE(m.decode(ev->data, 0, ev->datalen) == ev->datalen);
        params = m.params;
        break;
      }
    INFO(params);
    const VoParams p = resolveParams(set);
    CHECK(params.rfind("d_e1_m=", 0) == 0);  // theta first, as before
    CHECK_THAT(params, Catch::Contains(set == "op2" ? " method=paper " : " method=keyframe "));
    // Every row of the table appears once, as name=value.
    for (const ParamSpec& s : paramTable()) CHECK_THAT(params, Catch::Contains(std::string(s.name) + "="));
    std::ostringstream tau;
    tau << "tau_a=" << std::setprecision(10) << p.tau_a << " ";
    CHECK_THAT(params, Catch::Contains(tau.str()));
  }
}

TEST_CASE("Malformed or unreachable LCM URLs fail at open with a message saying what is wrong") {
  SECTION("empty") { CHECK_THROWS_WITH(LcmBus::open(""), Catch::Contains("empty")); }
  SECTION("no provider") { CHECK_THROWS_WITH(LcmBus::open("localhost:7667"), Catch::Contains("expected PROVIDER://")); }
  SECTION("unknown provider") {
    CHECK_THROWS_WITH(LcmBus::open("bogus://x"), Catch::Contains("unknown provider 'bogus'") && Catch::Contains("memq, udpm, file or tcpq"));
  }
  SECTION("log file in a missing folder") {
    CHECK_THROWS_WITH(LcmBus::open("file:///nonexistent-dir/run.lcmlog?mode=w"),
                      Catch::Contains("cannot open log file '/nonexistent-dir/run.lcmlog' for writing"));
  }
  SECTION("log file to read that does not exist") {
    CHECK_THROWS_WITH(LcmBus::open("file:///nonexistent-dir/run.lcmlog?mode=r"), Catch::Contains("for reading"));
  }
  SECTION("tcpq with no server (LCM itself says good())") {
    CHECK_THROWS_WITH(LcmBus::open("tcpq://127.0.0.1:1"), Catch::Contains("cannot connect to an lcm tcpq server"));
  }
  SECTION("rgbdvo run exits 1 before reading any frame") {
    const auto dir = tempDir("lcm_badurl");
    const std::string traj = (dir / "t.txt").string();
    const Cmd c = shell(binPath("rgbdvo") + " run --source synth:textured --frames 5 --trajectory " + traj + " --lcm bogus://x");
    CHECK(c.rc == 1);
    CHECK(c.out.find("rgbdvo run: error: LCM URL 'bogus://x': unknown provider 'bogus'") != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(traj));
  }
  SECTION("rgbdvo listen refuses memq:// as a usage error") {
    const Cmd c = shell(binPath("rgbdvo") + " listen --lcm memq://");
    CHECK(c.rc == 2);
    CHECK(c.out.find("in-process only") != std::string::npos);
  }
}
#endif  // RGBDVO_HAVE_LCM
