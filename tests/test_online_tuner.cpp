// The on-line tuner: its window evaluator against the live VO, seeding order, one job at a
// time, the swap only between frames, aborted jobs, shutdown, the trigger's cooldown.
//
// Frames are rendered here (a textured plane seen by a camera translating parallel to it, depth
// constant by construction), so the tests need no data folder; `contrast` scales the texture's
// deviation from grey: low contrast is the low-texture case (AKAZE responses scale with the
// square of the contrast), where few keypoints pass the default tau_A and the tuner must lower it.
#include "config/config.hpp"
#include "config/online_settings.hpp"
#include "core/features.hpp"
#include "core/odometry.hpp"
#include "tools/app/online_hook.hpp"
#include "tools/app/runtime.hpp"
#include "tuner/online_tuner.hpp"
#include "tuner/window.hpp"
#include "tuner/window_evaluator.hpp"
#include "test_support.hpp"

#include <opencv2/imgproc.hpp>

#include <atomic>
#include <fstream>
#include <sstream>
#include <variant>
#include <chrono>
#include <functional>
#include <mutex>
#include <random>
#include <thread>

using namespace rgbdvo;

namespace {

CameraIntrinsics smallCamera() {
  CameraIntrinsics c;
  c.fx = c.fy = 262.5;
  c.cx = 159.5;
  c.cy = 119.5;
  c.width = 320;
  c.height = 240;
  c.depth_scale = 5000;
  return c;
}

constexpr double kPlaneDepthM = 1.5;

// A blob texture: blurred noise plus random discs, values around 128.
cv::Mat makeTexture(uint64_t seed) {
  cv::Mat noise(480, 640, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.5);
  cv::normalize(noise, noise, -110, 110, cv::NORM_MINMAX);
  for (int k = 0; k < 150; ++k)
    cv::circle(noise, cv::Point(rng.uniform(0, 640), rng.uniform(0, 480)), rng.uniform(3, 12),
               cv::Scalar(rng.uniform(-110, 110)), cv::FILLED, cv::LINE_AA);
  return noise;  // deviation from grey
}

// Frame i of the stream: the camera moves 4 mm to the right per frame (image content shifts
// left by fx * 0.004 / Z pixels); frames with seq in [dark_from, dark_to) have `low` contrast.
struct PlaneStream {
  cv::Mat texture = makeTexture(7);
  CameraIntrinsics cam = smallCamera();
  double contrast = 1.0, low = 0.4;
  int dark_from = 1 << 30, dark_to = 1 << 30;

  Frame frame(int i) const {
    const double shift_px = cam.fx * 0.004 * i / kPlaneDepthM;
    const double c = (i >= dark_from && i < dark_to) ? low : contrast;
    cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, -(40 + shift_px), 0, 1, -40);
    cv::Mat dev;
    cv::warpAffine(texture, dev, m, cv::Size(cam.width, cam.height), cv::INTER_LINEAR, cv::BORDER_REFLECT);
    cv::Mat gray;
    dev.convertTo(gray, CV_8U, c, 128);
    Frame f;
    f.seq = static_cast<uint64_t>(i);
    f.utime = 1'000'000 + 33'333LL * i;
    cv::cvtColor(gray, f.rgb, cv::COLOR_GRAY2BGR);
    f.depth = cv::Mat(cam.height, cam.width, CV_16UC1, cv::Scalar(static_cast<int>(kPlaneDepthM * cam.depth_scale)));
    return f;
  }
};

// Delivers frames 0..n-1 of the stream; with `more`, keeps delivering past n while more(i) is
// true for the next frame i (capture thread), up to `cap` frames.
class StreamSource : public FrameSource {
 public:
  StreamSource(const PlaneStream& s, int n, std::function<bool(int)> more = {}, int cap = 0)
      : s_(s), n_(n), more_(std::move(more)), cap_(cap) {}
  SourceItem next() override {
    SourceItem it;
    if (i_ >= n_ && !(more_ && i_ < cap_ && more_(i_))) return it;
    it.kind = SourceItem::Kind::kFrame;
    it.frame = s_.frame(i_++);
    return it;
  }
  CameraIntrinsics camera() const override { return s_.cam; }
  std::string describe() const override { return "plane stream"; }
  int delivered() const { return i_; }

 private:
  const PlaneStream& s_;
  int n_;
  std::function<bool(int)> more_;
  int cap_;
  int i_ = 0;
};

VoParams testParams() {
  VoParams p;  // the keyframe method at its default tau_a
  p.min_depth_m = 0.3;
  // Detection on every frame: these tests follow the live detections into the window. The
  // optical-flow path (frames the live VO did not detect stay out of a job) has its own test at the end.
  p.track_flow = 0;
  // The low-contrast frames are the shortage the tuner is for; contrast normalisation would undo
  // it (it stretches them to grey_min_contrast before AKAZE), so it is off here.
  p.grey_min_contrast = 0;
  return p;
}

OnlineTunerOptions fastOptions() {
  OnlineTunerOptions o;
  o.window = 5;
  o.min_window = 3;
  o.particles = 4;
  o.iterations = 1;
  o.budget_ms = 60000;  // tests check behaviour, not speed: the deadline never cuts here
  o.cooldown_s = 0;
  o.tau_lo = 2e-4;
  o.swap_reserve_ms = 0;
  // Not niced: ctest runs two test processes on two cores, and a tuner at nice 19 can then be
  // starved for a whole 26-frame stream (seen once in CI: nothing swapped in). Scheduling is
  // measured by bench_online, not by these tests.
  o.nice = 0;
  return o;
}

// Collects events (thread-safe) in publish order.
struct EventLog {
  std::mutex mu;
  std::vector<TuningEvent> events;
  void add(TuningEvent e) {
    std::lock_guard<std::mutex> lk(mu);
    events.push_back(std::move(e));
  }
  std::vector<TuningEvent> copy() {
    std::lock_guard<std::mutex> lk(mu);
    return events;
  }
};

// Feeds a tuner directly (no runtime): frames processed by a live odometry, the hook called as
// the runtime would; pending parameters are applied between frames as the runtime does.
struct DirectLoop {
  PlaneStream stream;
  VoParams offline = testParams();
  OnlineTunerOptions opt = fastOptions();
  EventLog log;
  std::mutex pending_mu;
  std::shared_ptr<const VoParams> pending;
  std::vector<size_t> handed_at_events;  // events published when each set was handed over
  std::unique_ptr<Odometry> vo;
  std::unique_ptr<OnlineTuner> tuner;

  void start() {
    vo = std::make_unique<Odometry>(stream.cam, withDetectionFloor(offline, opt));
    tuner = std::make_unique<OnlineTuner>(
        stream.cam, offline, opt,
        [this](std::shared_ptr<const VoParams> p) {
          std::lock_guard<std::mutex> lk(pending_mu);
          const bool replaced = pending != nullptr;
          pending = std::move(p);
          handed_at_events.push_back(log.copy().size());
          return replaced;
        },
        [this](TuningEvent e) { log.add(std::move(e)); });
  }
  FrameResult step(int i) {
    {
      std::lock_guard<std::mutex> lk(pending_mu);
      if (pending) vo->setParams(*pending);
      pending.reset();
    }
    const Frame f = stream.frame(i);
    const FrameResult r = vo->process(f);
    tuner->onFrame(r, vo->lastDetection(), f, vo->params());
    return r;
  }
  void waitIdle() {
    for (int k = 0; k < 6000 && tuner->busy(); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
};

bool sameTheta(const VoParams& a, const VoParams& b) {
  for (const auto& n : thetaNames())
    if (getParam(a, *findParam(n)) != getParam(b, *findParam(n))) return false;
  return true;
}

}  // namespace

TEST_CASE("The rendered low-texture frames lose their survivors at the default tau_A and regain them lower", "[online]") {
  // Guards the fixture: every test below relies on it.
  PlaneStream s;
  Odometry hi(s.cam, testParams());
  VoParams lo_p = testParams();
  lo_p.tau_a = 2e-4;
  Odometry lo(s.cam, lo_p);
  s.contrast = s.low;
  int hi_surv = 0, lo_surv = 0;
  for (int i = 0; i < 4; ++i) {
    hi_surv = hi.process(s.frame(i)).survivors();
    lo_surv = lo.process(s.frame(i)).survivors();
  }
  INFO("survivors at tau 0.002: " << hi_surv << ", at 2e-4: " << lo_surv);
  CHECK(hi_surv < 50);
  CHECK(lo_surv >= 50);
}

TEST_CASE("The window evaluator reproduces the live odometry's survivors for the parameters in force", "[online]") {
  PlaneStream s;
  s.dark_from = 3;  // frames 3.. low texture: some frames fail at the default tau_A
  s.dark_to = 8;
  const OnlineTunerOptions opt = fastOptions();
  const VoParams live = withDetectionFloor(testParams(), opt);
  Odometry vo(s.cam, live);
  FrameWindow window(8);
  std::vector<int> live_surv;
  for (int i = 0; i < 8; ++i) {
    const Frame f = s.frame(i);
    const FrameResult r = vo.process(f);
    WindowFrame w;
    w.seq = r.seq;
    w.utime = r.utime;
    w.detection = vo.lastDetection();
    window.push(w);
    if (i > 0) live_surv.push_back(r.status == VoStatus::kSuccess ? r.n_loop2 : 0);
  }
  FitnessOptions fo;
  fo.max_keypoints = 0;  // no cap: exact
  WindowEvaluator ev(window.snapshot(), s.cam, fo);
  REQUIRE(ev.frames() == 8);
  CHECK(ev.floorTau() == Approx(opt.tau_lo));
  const WindowScore sc = ev.score(live);
  CHECK(sc.survivors == live_surv);
  // A lower tau_A keeps more on the low-texture frames, from the same cache (no detection).
  VoParams lower = live;
  lower.tau_a = 3e-4;
  const WindowScore sl = ev.score(lower);
  CHECK(sl.mean_survivors > sc.mean_survivors);
  CHECK(sl.shortfall < sc.shortfall);
  CHECK(ev.stats().detections == 0);
  SECTION("below the detection floor is refused") {
    VoParams below = live;
    below.tau_a = 1e-4;
    CHECK_THROWS_AS(ev.score(below), std::invalid_argument);
  }
  SECTION("another AKAZE setting needs the raw frames") {
    VoParams other = live;
    other.akaze_sublevels = 3;
    CHECK(ev.missingDetections(other) == 8);
    CHECK_THROWS_AS(ev.score(other), std::invalid_argument);
  }
}

TEST_CASE("strongest() keeps the k best responses as a fresh set", "[online]") {
  PlaneStream s;
  VoParams p = testParams();
  p.tau_a = 2e-4;
  auto all = std::make_shared<const FrameFeatures>(extractFeatures(s.frame(0), s.cam, p));
  REQUIRE(all->size() > 60);
  auto top = strongest(all, 50);
  CHECK(top->size() >= 50);
  CHECK(top->size() < all->size());
  float min_top = 1e9f;
  for (const auto& k : top->keypoints) min_top = std::min(min_top, k.response);
  int above = 0;
  for (const auto& k : all->keypoints) above += k.response >= min_top;
  CHECK(above == top->size());
  for (int i = 0; i < top->size(); ++i) CHECK(top->source_index[i] == i);
  CHECK(strongest(all, 0) == all);
  CHECK(strongest(all, all->size()) == all);
}

TEST_CASE("A job seeds particle 0 with the off-line best, particle 1 with the floor, then the bests of earlier jobs, most recent first", "[online]") {
  DirectLoop L;
  L.stream.contrast = L.stream.low;
  L.opt.trigger_survivors = 100000;  // every tracked frame triggers
  L.opt.particles = 6;
  L.start();
  // Bests carried over from an earlier run (oldest first), then what this run's jobs find.
  VoParams a = L.offline, b = L.offline;
  a.tau_a = 9e-4;
  b.tau_a = 6e-4;
  L.tuner->addPreviousBest(a);
  L.tuner->addPreviousBest(b);
  int i = 0;
  for (; i < 40 && L.tuner->counters().launched < 2; ++i) {
    L.step(i);
    L.waitIdle();
  }
  const auto jobs = L.tuner->jobs();
  REQUIRE(jobs.size() >= 2);
  REQUIRE(jobs[0].applied);  // low texture: a lower tau_A is far better than the off-line one
  REQUIRE(jobs[0].theta_new.tau_a != Approx(L.offline.tau_a));
  for (const auto& j : jobs) {
    REQUIRE(static_cast<int>(j.initial_swarm.size()) == L.opt.particles);
    CHECK(j.initial_swarm[0].tau_a == Approx(L.offline.tau_a).epsilon(1e-9));  // particle 0
  }
  // Job 1: particle 0 off-line, the bottom of the box, then b (most recent), then a; the rest random.
  const double floor_tau = L.opt.tau_lo;  // the window's detection floor is tau_lo here
  CHECK(jobs[0].initial_swarm[1].tau_a == Approx(floor_tau).epsilon(1e-9));
  CHECK(jobs[0].initial_swarm[2].tau_a == Approx(b.tau_a).epsilon(1e-9));
  CHECK(jobs[0].initial_swarm[3].tau_a == Approx(a.tau_a).epsilon(1e-9));
  CHECK(jobs[0].seeds_reused == 1);  // the off-line best is in force: scored once, reused
  // Job 2: the floor, then job 1's best, then b, then a (a seed equal to one before it is not
  // repeated: job 1 may have found the floor or b itself).
  std::vector<double> expect{floor_tau};
  for (double t : {jobs[0].theta_new.tau_a, b.tau_a, a.tau_a})
    if (std::none_of(expect.begin(), expect.end(), [&](double e) { return std::abs(e - t) <= 1e-9 * t; })) expect.push_back(t);
  INFO("job 1's best tau_a " << jobs[0].theta_new.tau_a);
  for (size_t k = 0; k < expect.size(); ++k) CHECK(jobs[1].initial_swarm[k + 1].tau_a == Approx(expect[k]).epsilon(1e-9));
  CHECK(jobs[1].seeds_reused == 1);  // job 1's best is in force now: not evaluated again
  // The random particles are inside the box and differ from the seeds.
  for (size_t k = 1 + expect.size(); k < jobs[1].initial_swarm.size(); ++k) {
    const double t = jobs[1].initial_swarm[k].tau_a;
    CHECK(t >= L.opt.tau_lo * (1 - 1e-9));
    CHECK(t <= L.opt.tau_hi * (1 + 1e-9));
  }
}

TEST_CASE("At most one job runs at a time, and triggers meanwhile are counted and ignored", "[online]") {
  DirectLoop L;
  L.opt.trigger_survivors = 100000;  // every tracked frame triggers
  std::atomic<int> active{0}, peak{0};
  L.opt.job_probe = [&](int64_t) {
    const int a = ++active;
    int p = peak.load();
    while (a > p && !peak.compare_exchange_weak(p, a)) {
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    --active;
  };
  L.start();
  for (int i = 0; i < 14; ++i) L.step(i);
  L.waitIdle();
  L.tuner->shutdown();
  const auto c = L.tuner->counters();
  CHECK(peak.load() == 1);
  CHECK(c.peak_jobs == 1);
  CHECK(c.launched >= 1);
  CHECK(c.skipped_busy >= 1);
  CHECK(c.triggers == c.launched + c.skipped_busy + c.skipped_cooldown + c.skipped_window);
  // Events of two jobs never interleave: STARTED k ... FINISHED/ABORTED k, then STARTED k+1.
  int64_t open = 0;
  int started = 0;
  for (const auto& e : L.log.copy()) {
    if (e.kind == TuningEvent::Kind::kStarted) {
      CHECK(open == 0);
      open = e.job_id;
      ++started;
    } else {
      CHECK(e.job_id == open);
      if (e.kind == TuningEvent::Kind::kFinished || e.kind == TuningEvent::Kind::kAborted) open = 0;
    }
  }
  CHECK(open == 0);
  CHECK(started == static_cast<int>(c.launched));
}

TEST_CASE("A job that throws publishes ABORTED, applies nothing, and the next job runs", "[online]") {
  DirectLoop L;
  L.stream.contrast = L.stream.low;
  L.opt.job_probe = [](int64_t id) {
    if (id == 1) throw std::runtime_error("injected failure in job 1");
  };
  L.start();
  int i = 0;
  for (; i < 40 && L.tuner->counters().launched < 2; ++i) {
    L.step(i);
    L.waitIdle();
  }
  L.step(i);  // the odometry goes on after the failed job
  L.waitIdle();
  const auto c = L.tuner->counters();
  REQUIRE(c.launched >= 2);
  CHECK(c.aborted == 1);
  const auto jobs = L.tuner->jobs();
  CHECK(jobs[0].aborted);
  CHECK(!jobs[0].applied);
  CHECK(jobs[0].message.find("injected failure in job 1") != std::string::npos);
  CHECK(!jobs[1].aborted);
  bool saw_abort = false;
  for (const auto& e : L.log.copy())
    if (e.kind == TuningEvent::Kind::kAborted && e.job_id == 1) {
      saw_abort = true;
      CHECK(e.message.find("injected failure") != std::string::npos);
      CHECK(e.theta_new == e.theta_old);
    }
  CHECK(saw_abort);
}

TEST_CASE("An early best is handed to the VO during the search, and the versions add up", "[online]") {
  for (const bool early : {true, false}) {
    DYNAMIC_SECTION("apply_early " << early) {
      DirectLoop L;
      L.stream.contrast = L.stream.low;
      L.opt.particles = 6;
      L.opt.iterations = 3;
      L.opt.stall_iterations = 0;
      L.opt.apply_early = early;
      L.opt.restore = false;
      L.start();
      int i = 0;
      for (; i < 20 && L.tuner->counters().launched < 1; ++i) L.step(i);
      L.waitIdle();
      L.step(i++);  // takes whatever is pending
      const auto jobs = L.tuner->jobs();
      REQUIRE(jobs.size() == 1);
      const JobRecord& j = jobs[0];
      REQUIRE(j.applied);
      const auto ev = L.log.copy();
      size_t finished_at = ev.size();
      for (size_t k = 0; k < ev.size(); ++k)
        if (ev[k].job_id == 1 && ev[k].kind == TuningEvent::Kind::kFinished) finished_at = k;
      REQUIRE(finished_at < ev.size());
      REQUIRE(!L.handed_at_events.empty());
      if (early) {
        // Handed over after the first improving iteration, while the search went on.
        CHECK(j.early_evaluations > 0);
        CHECK(j.early_evaluations < j.evaluations);
        CHECK(L.handed_at_events.front() < finished_at);
        bool told = false;
        for (const auto& e : ev)
          told = told || (e.kind == TuningEvent::Kind::kNewBest && e.message.find("handed to the VO") != std::string::npos);
        CHECK(told);
      } else {
        CHECK(j.handovers == 1);
        CHECK(j.early_evaluations == -1);
        CHECK(L.handed_at_events.front() >= finished_at);  // only after the search
      }
      CHECK(j.handovers == static_cast<int>(L.handed_at_events.size()));
      // The version the record announces is the odometry's once every hand-over is taken, and
      // the parameters in force are the job's final theta.
      CHECK(j.expected_version == L.vo->paramsVersion());
      CHECK(ev[finished_at].params_version == j.expected_version);
      CHECK(sameTheta(L.vo->params(), j.theta_new));
    }
  }
}

TEST_CASE("Candidates that cannot be scored make the job keep the parameters in force", "[online]") {
  DirectLoop L;
  L.stream.contrast = L.stream.low;
  L.opt.fitness.kind = WindowFitness::kRpe;
  // Ground truth far from the stream's stamps: no window pose associates, every score is +inf.
  L.opt.fitness.ground_truth = {{5000.0, Eigen::Isometry3d::Identity()},
                                {5001.0, Eigen::Isometry3d::Identity()},
                                {5002.0, Eigen::Isometry3d::Identity()}};
  L.start();
  for (int i = 0; i < 12 && L.tuner->counters().launched < 1; ++i) L.step(i);
  L.waitIdle();
  const auto jobs = L.tuner->jobs();
  REQUIRE(!jobs.empty());
  CHECK(!jobs[0].aborted);
  CHECK(!jobs[0].applied);
  CHECK(std::isinf(jobs[0].fitness_before));
  CHECK(jobs[0].message.find("RPE over the window") != std::string::npos);
}

TEST_CASE("Shutdown during a job publishes ABORTED and applies nothing", "[online]") {
  DirectLoop L;
  L.stream.contrast = L.stream.low;
  std::atomic<bool> in_job{false};
  L.opt.job_probe = [&](int64_t) {
    in_job = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  };
  L.start();
  for (int i = 0; i < 10 && !in_job.load(); ++i) L.step(i);
  REQUIRE(in_job.load());
  L.tuner->shutdown();
  CHECK(!L.tuner->busy());
  const auto c = L.tuner->counters();
  CHECK(c.applied == 0);
  CHECK(c.aborted == 1);
  const auto ev = L.log.copy();
  REQUIRE(!ev.empty());
  CHECK(ev.back().kind == TuningEvent::Kind::kAborted);
  CHECK(ev.back().message.find("shutdown") != std::string::npos);
  // No trigger is taken after shutdown.
  const uint64_t launched = c.launched;
  L.step(20);
  CHECK(L.tuner->counters().launched == launched);
}

TEST_CASE("A job whose shortage passes on its own before it applies ends without applying anything", "[online]") {
  // Frames 0..5 are low-texture (a job triggers there), the rest rich. The job is held until
  // the VO has tracked enough rich frames in a row; with passed_frames 0 the same job applies.
  for (const int passed_frames : {5, 0}) {
    DYNAMIC_SECTION("passed_frames " << passed_frames) {
      DirectLoop L;
      L.stream.dark_from = 0;
      L.stream.dark_to = 6;
      L.opt.passed_frames = passed_frames;
      L.opt.restore = false;
      L.opt.particles = 6;
      L.opt.iterations = 3;
      L.opt.stall_iterations = 0;
      std::atomic<bool> release{false};
      L.opt.job_probe = [&](int64_t) {
        for (int k = 0; k < 3000 && !release.load(); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      };
      L.start();
      int i = 0;
      for (; i < L.stream.dark_to && L.tuner->counters().launched < 1; ++i) L.step(i);
      REQUIRE(L.tuner->counters().launched == 1);
      int rich_run = 0;
      for (; i < 30 && rich_run < 7; ++i)
        rich_run = L.step(i).survivors() >= L.opt.trigger_survivors ? rich_run + 1 : 0;
      REQUIRE(rich_run >= 7);
      release = true;
      L.waitIdle();
      L.step(i);
      const auto jobs = L.tuner->jobs();
      REQUIRE(jobs.size() >= 1);
      const JobRecord& j = jobs[0];
      INFO(j.message);
      if (passed_frames > 0) {
        CHECK(j.passed);
        CHECK(!j.applied);
        CHECK(j.message.find("the shortage passed") != std::string::npos);
        CHECK(L.handed_at_events.empty());
        CHECK(L.tuner->counters().passed == 1);
        CHECK(L.vo->params().tau_a == L.offline.tau_a);
        for (const auto& e : L.log.copy())
          if (e.job_id == 1 && e.kind == TuningEvent::Kind::kFinished) CHECK(e.theta_new == e.theta_old);
      } else {
        CHECK(!j.passed);
        CHECK(j.applied);
        CHECK(L.vo->params().tau_a < L.offline.tau_a);
      }
    }
  }
}

TEST_CASE("The run configuration's on-line defaults are the tuner's own", "[online]") {
  const OnlineTunerOptions d, c = onlineOptions(RunConfig{});
  CHECK(c.trigger_survivors == d.trigger_survivors);
  CHECK(c.window == d.window);
  CHECK(c.budget_ms == d.budget_ms);
  CHECK(c.cooldown_s == d.cooldown_s);
  CHECK(c.particles == d.particles);
  CHECK(c.iterations == d.iterations);
  CHECK(c.tau_lo == d.tau_lo);
  CHECK(c.tau_hi == d.tau_hi);
  CHECK(c.nice == d.nice);
  CHECK(c.apply_early == d.apply_early);
  CHECK(c.passed_frames == d.passed_frames);
}

TEST_CASE("Every numeric on-line setting is read from online_tuner: within the bounds the tuner validates with", "[online][config]") {
  const auto dir = test::tempDir("online_settings");
  auto load = [&](const std::string& text) {
    const auto p = dir / "o.yaml";
    std::ofstream(p) << text;
    return loadRunConfig(p.string());
  };
  for (const auto& spec : onlineSettingTable()) {
    INFO("online_tuner." << spec.name);
    const bool is_bool = std::holds_alternative<bool OnlineTunerSettings::*>(spec.field);
    const bool is_double = std::holds_alternative<double OnlineTunerSettings::*>(spec.field);
    const bool is_u64 = std::holds_alternative<uint64_t OnlineTunerSettings::*>(spec.field);
    auto number = [&](std::ostream& os, double x) {
      if (is_double) os << x;
      else if (is_u64) os << static_cast<unsigned long long>(x);
      else os << static_cast<long long>(x);
    };
    // A bound away from the default, so that reading it shows; window 1000 admits min_window and
    // restore_frames up to their top, and tau_lo at its bottom keeps the tau box ordered.
    const std::string name = spec.name;
    const double d = getOnlineSetting(OnlineTunerSettings{}, spec);
    const double v = is_bool ? 1 - d : (name == "tau_lo" || d == spec.hi) ? spec.lo : spec.hi;
    std::ostringstream text;
    text.precision(17);
    text << "online_tuner:\n  window: 1000\n";
    if (name != "window") {
      text << "  " << name << ": ";
      if (is_bool) text << (v != 0 ? "true" : "false");
      else number(text, v);
      text << "\n";
    }
    const RunConfig rc = load(text.str());
    CHECK(getOnlineSetting(rc.online, spec) == (name == "window" ? 1000 : v));
    OnlineTunerOptions o = onlineOptions(rc);
    CHECK(o.validate().empty());
    if (is_bool) continue;
    // One step beyond the top: refused by the loader and by validate().
    const double over = spec.hi + (is_double ? std::max(1.0, spec.hi) : 1);
    std::ostringstream bad;
    bad.precision(17);
    bad << "online_tuner:\n  " << name << ": ";
    if (is_u64) bad << static_cast<unsigned long long>(spec.hi) + 1ULL;
    else number(bad, over);
    bad << "\n";
    CHECK_THROWS_WITH(load(bad.str()), Catch::Contains("online_tuner." + name) && Catch::Contains("must be"));
    if (is_u64) continue;  // 1.8e19 + 1 is no step in a double
    std::visit([&](auto m) { o.*m = static_cast<std::remove_reference_t<decltype(o.*m)>>(over); }, spec.field);
    CHECK_THAT(o.validate(), Catch::Contains(name + " = "));
  }
}

TEST_CASE("The cooldown counts stream time from the end of the last job", "[online]") {
  DirectLoop L;
  L.stream.contrast = L.stream.low;
  L.opt.cooldown_s = 0.3;  // 9 frames at 30 Hz
  L.opt.trigger_survivors = 100000;  // every tracked frame triggers, whatever a job applied
  L.start();
  for (int i = 0; i < 30; ++i) {
    L.step(i);
    L.waitIdle();  // the job ends before the next frame: its end is the current frame's utime
  }
  const auto jobs = L.tuner->jobs();
  REQUIRE(jobs.size() >= 2);
  for (size_t k = 1; k < jobs.size(); ++k) {
    // Job k-1 ended while frame trigger_seq(k-1) was the latest; the next may start 0.3 s later.
    const int64_t gap_us = 33'333LL * static_cast<int64_t>(jobs[k].trigger_seq - jobs[k - 1].trigger_seq);
    CHECK(gap_us >= 300'000);
    CHECK(gap_us <= 300'000 + 33'334);
  }
  CHECK(L.tuner->counters().skipped_cooldown > 0);
}

TEST_CASE("In the runtime, new parameters take effect only between frames, and every version maps to its parameters", "[online]") {
  PlaneStream s;
  s.dark_from = 4;
  s.dark_to = 1 << 30;
  OnlineTunerOptions opt = fastOptions();
  const VoParams offline = testParams();
  // The stream runs at the VO's pace, the jobs on their own thread: how many frames a job
  // spans depends on the machine's load (under ASan on two busy cores, more than 26). So the
  // source goes on past 26 frames until the VO has processed 5 frames after the first handover
  // (the swap is then exercised against a VO processing frames), up to 2000 frames; a tuner
  // that never hands anything over still fails below. The VO thread alone writes `seen`;
  // `processed` is what the capture thread may read of it.
  std::atomic<OnlineTuner*> tuner_ptr{nullptr};
  std::atomic<int> processed{0};
  std::atomic<int> first_handover_at{-1};
  auto more = [&](int) {
    const OnlineTuner* tu = tuner_ptr.load();
    if (first_handover_at.load() < 0 && tu && tu->counters().handovers > 0)
      first_handover_at.store(processed.load());  // only this thread writes it
    const int at = first_handover_at.load();
    if (at >= 0 && processed.load() >= at + 5) return false;
    // Bounded queue, blocking: no need to run far ahead of the VO.
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return true;
  };
  auto source = std::make_unique<StreamSource>(s, 26, more, 2000);
  const StreamSource* src = source.get();
  Runtime rt(std::move(source), s.cam, withDetectionFloor(offline, opt));
  auto tuner = attachOnlineTuner(rt, offline, opt);
  tuner_ptr = tuner.get();
  struct Seen {
    int version, odo_version;
    int n_with_depth, expected_with_depth;
    bool params_match;
  };
  std::vector<Seen> seen;
  OnlineTuner* t = tuner.get();
  rt.addFrameHook([&](const FrameResult& r, const FrameFeatures*, const Frame&) {
    Seen x;
    x.version = r.params_version;
    x.odo_version = rt.odometry().paramsVersion();
    x.n_with_depth = r.n_with_depth;
    const auto p = t->paramsForVersion(r.params_version);
    x.params_match = p && sameTheta(*p, rt.odometry().params());
    // The frame's keypoints are exactly the floor detection's at the tau_a its version names.
    int expect = 0;
    const float tau = p ? static_cast<float>(p->tau_a) : 0.f;
    for (const auto& k : rt.odometry().lastDetection()->keypoints) expect += k.response >= tau;
    x.expected_with_depth = expect;
    seen.push_back(x);
    processed.store(static_cast<int>(seen.size()));
  });
  auto log = std::make_shared<EventLog>();
  struct Collect : TuningEventSink {
    std::shared_ptr<EventLog> log;
    void onTuningEvent(const TuningEvent& e) override { log->add(e); }
  };
  auto collect = std::make_shared<Collect>();
  collect->log = log;
  rt.addTuningEventSink(collect);
  const RunSummary sum = rt.run();
  REQUIRE(!sum.failed);
  REQUIRE(seen.size() == static_cast<size_t>(src->delivered()));
  REQUIRE(seen.size() >= 26);
  INFO(seen.size() << " frames, first handover after frame " << first_handover_at.load());
  int versions = 0;
  for (size_t i = 0; i < seen.size(); ++i) {
    CHECK(seen[i].version == seen[i].odo_version);
    CHECK(seen[i].params_match);
    CHECK(seen[i].n_with_depth == seen[i].expected_with_depth);
    if (i > 0 && seen[i].version != seen[i - 1].version) ++versions;
  }
  CHECK(versions >= 1);  // the tuner did swap something in
  // Every set handed over was swapped in, except those replaced before the VO took them and
  // possibly one handed over after the last frame.
  const auto tc = tuner->counters();
  CHECK(tc.handovers >= tc.applied);
  CHECK(sum.counters.params_applied <= tc.handovers - tc.handovers_replaced);
  CHECK(sum.counters.params_applied + 1 >= tc.handovers - tc.handovers_replaced);
  CHECK(sum.counters.params_rejected == 0);
  // Every job's events reached the sinks, ending with FINISHED or ABORTED.
  const auto ev = log->copy();
  REQUIRE(!ev.empty());
  CHECK((ev.back().kind == TuningEvent::Kind::kFinished || ev.back().kind == TuningEvent::Kind::kAborted));
}


TEST_CASE("When no threshold recovers the demanding frames, the job keeps the parameters in force", "[online]") {
  DirectLoop L;
  L.stream.dark_from = 4;  // frames 4.. blank: nothing to detect at any tau_A
  L.stream.low = 0.0;
  L.start();
  for (int i = 0; i < 12 && L.tuner->counters().launched < 1; ++i) {
    L.step(i);
    L.waitIdle();
  }
  const auto jobs = L.tuner->jobs();
  REQUIRE(!jobs.empty());
  CHECK(!jobs[0].aborted);
  CHECK(!jobs[0].applied);
  CHECK(jobs[0].theta_new.tau_a == jobs[0].theta_old.tau_a);
  // Some candidate scored better on the textured frames (residual, consistency, cost), yet
  // without a recovery of survivors on the blank frame that is no reason to change.
  INFO(jobs[0].message);
  CHECK(jobs[0].message.find("kept the parameters in force") != std::string::npos);
  CHECK(L.tuner->counters().applied == 0);
}

TEST_CASE("When the scene is rich again, a restore check brings back the off-line parameters", "[online]") {
  DirectLoop L;
  // The survivor counts below are the paper method's (every frame its own reference); the
  // keyframe method's refined inliers against an older keyframe run lower on these frames.
  L.offline.method = static_cast<int>(VoMethod::kPaper);
  L.stream.dark_from = 3;  // low texture on frames 3..9, then textured again
  L.stream.dark_to = 10;
  L.opt.fitness.target_survivors = 100;  // the off-line tau_A keeps ~118 on the textured frames
  L.opt.restore_survivors = 300;         // the lowered tau_A keeps ~700 there
  L.opt.particles = 8;
  L.opt.iterations = 2;
  L.start();
  for (int i = 0; i < 30; ++i) {
    L.step(i);
    L.waitIdle();
  }
  const auto jobs = L.tuner->jobs();
  REQUIRE(jobs.size() >= 2);
  INFO("job 1: " << jobs[0].message << "; trigger " << jobs[0].trigger_seq);
  CHECK(!jobs[0].restore);
  CHECK(jobs[0].applied);
  CHECK(jobs[0].theta_new.tau_a < L.offline.tau_a);
  const auto it = std::find_if(jobs.begin(), jobs.end(), [](const JobRecord& j) { return j.restore; });
  REQUIRE(it != jobs.end());
  INFO(it->message);
  CHECK(it->applied);
  CHECK(it->theta_new.tau_a == Approx(L.offline.tau_a));
  CHECK(it->trigger_seq >= 10 + static_cast<uint64_t>(L.opt.window) - 1);  // a whole window of rich frames first
  CHECK(L.vo->params().tau_a == Approx(L.offline.tau_a));
  CHECK(L.tuner->counters().restore_checks >= 1);
}

TEST_CASE("A tuning job scores only the frames the live VO detected, and waits for enough of them", "[online]") {
  // Optical flow on every frame; a frame whose flow keeps fewer than flow_min_inliers inliers
  // is checked by a detection (on this stream: the low-texture frames from frame 10 on).
  DirectLoop L;
  L.offline.track_flow = 1;
  L.offline.flow_min_inliers = 300;
  L.stream.dark_from = 10;
  L.opt.trigger_survivors = 100000;  // every tracked frame triggers
  L.opt.restore = false;
  L.start();
  int undetected = 0;
  std::vector<uint64_t> detected;
  for (int i = 0; i < 40; ++i) {
    L.step(i);
    if (L.vo->lastDetection()) detected.push_back(static_cast<uint64_t>(i));
    else ++undetected;
    L.waitIdle();
  }
  L.tuner->shutdown();
  REQUIRE(undetected > 0);  // the live VO skipped detection on tracked frames
  const auto c = L.tuner->counters();
  CHECK(c.skipped_window > 0);  // triggers whose window held fewer than min_window detected frames
  INFO("detected frames: " << detected.size() << ", jobs: " << c.launched);
  CHECK(c.launched > 0);
  for (const auto& j : L.tuner->jobs()) {
    INFO("job " << j.job_id << ": " << j.window_frames << " frames, " << j.evaluations << " evaluations, " << j.message);
    CHECK_FALSE(j.aborted);
    CHECK(j.window_frames >= L.opt.min_window);
    CHECK(j.redetections == 0);  // nothing detected by the job: every window frame had its live detection
    // The window's frames are all detected frames, within the last `window` frames of the trigger.
    CHECK(std::count_if(detected.begin(), detected.end(), [&](uint64_t s) {
            return s >= j.window_first_seq && s <= j.window_last_seq;
          }) == j.window_frames);
    CHECK(j.trigger_seq - j.window_first_seq < static_cast<uint64_t>(L.opt.window));
  }
}
