#include "tuner/online_tuner.hpp"

#include "tuner/job_outcome.hpp"
#include "tuner/pso.hpp"

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <sstream>
#include <stdexcept>

#ifdef __linux__
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

namespace rgbdvo {

namespace {

using Clock = std::chrono::steady_clock;

double msBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

Clock::duration fromMs(double ms) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(ms));
}

// Lowers the calling thread's priority once (Linux: niceness is per thread), so that the VO
// thread wins a shared core, and pins it to CPU `cpu` when cpu >= 0 (and the CPU exists).
void lowerThreadPriority(int nice, int cpu) {
#ifdef __linux__
  thread_local bool done = false;
  if (done) return;
  done = true;
  const auto tid = static_cast<pid_t>(syscall(SYS_gettid));
  if (nice != 0) setpriority(PRIO_PROCESS, static_cast<id_t>(tid), nice);
  if (cpu >= 0 && cpu < CPU_SETSIZE) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    sched_setaffinity(tid, sizeof(set), &set);  // fails harmlessly when the CPU is not ours
  }
#else
  (void)nice;
  (void)cpu;
#endif
}

std::array<double, 5> thetaOf(const VoParams& p) {
  std::array<double, 5> t{};
  const auto& names = thetaNames();
  for (size_t i = 0; i < names.size(); ++i) t[i] = getParam(p, *findParam(names[i]));
  return t;
}

// Equal on the searched dimensions, compared in normalised coordinates (the log mapping of
// tau_a does not round-trip bit for bit).
bool sameOnDims(const SearchSpace& space, const VoParams& a, const VoParams& b) {
  return (space.fromParams(a) - space.fromParams(b)).cwiseAbs().maxCoeff() < 1e-9;
}

// The job's batch objective: scores candidates on the window, inline or on the evaluation pool,
// starting a candidate only if it can end before the search deadline (its expected time is the
// slowest recent candidate, plus the AKAZE runs it would need for a knob value not cached yet).
class JobObjective : public BatchObjective {
 public:
  JobObjective(const WindowEvaluator& ev, const SearchSpace& space, const VoParams& base, ThreadPool* pool,
               Clock::time_point search_end, const std::atomic<bool>& cancel, std::function<bool()> passed,
               double first_estimate_ms, double detect_ms_per_frame, int nice, int cpu)
      : ev_(ev), space_(space), base_(base), pool_(pool), end_(search_end), cancel_(cancel), passed_(std::move(passed)),
        est_ms_(first_estimate_ms), detect_ms_(detect_ms_per_frame), nice_(nice), cpu_(cpu) {}

  /// Called after each scored candidate (on the thread that scored it; may run concurrently).
  std::function<void(const Eigen::VectorXd& x, const WindowScore& s)> on_scored;

  std::vector<Evaluation> evaluate(const std::vector<Eigen::VectorXd>& xs, const Deadline& deadline) override {
    std::vector<Evaluation> out(xs.size());
    for (size_t i = 0; i < xs.size(); ++i) out[i].x = xs[i];
    if (!pool_ || xs.size() <= 1) {
      for (auto& e : out) runOne(e, deadline);
      return out;
    }
    std::mutex mu;
    std::condition_variable cv;
    size_t left = out.size();
    auto done = [&] {
      std::lock_guard<std::mutex> lk(mu);
      if (--left == 0) cv.notify_all();
    };
    for (auto& e : out) {
      Evaluation* pe = &e;
      const bool queued = pool_->submit(
          [this, pe, &deadline, &done] {
            lowerThreadPriority(nice_, cpu_);
            runOne(*pe, deadline);
            done();
          },
          [pe, &done] {
            pe->error = "cancelled (pool shut down)";
            done();
          });
      if (!queued) {
        e.error = "not run: the evaluation pool is not running";
        done();
      }
    }
    std::unique_lock<std::mutex> lk(mu);
    cv.wait(lk, [&] { return left == 0; });
    return out;
  }

  /// Best score seen (lowest fitness, first on ties); fitness +inf when none.
  WindowScore bestScore() const {
    std::lock_guard<std::mutex> lk(mu_);
    return best_;
  }
  int skipped() const {
    std::lock_guard<std::mutex> lk(mu_);
    return skipped_;
  }

 private:
  void runOne(Evaluation& e, const Deadline& deadline) {
    e.evaluated = false;
    e.fitness = kInf;
    const VoParams p = space_.apply(base_, e.x);
    double est;
    {
      std::lock_guard<std::mutex> lk(mu_);
      est = est_ms_;
    }
    const int missing = ev_.missingDetections(p);
    const auto now = Clock::now();
    const bool cancelled = cancel_.load(), passed = !cancelled && passed_();
    if (cancelled || passed || deadline.passed() || now + fromMs(est + missing * detect_ms_) > end_) {
      std::lock_guard<std::mutex> lk(mu_);
      ++skipped_;
      e.error = cancelled ? "skipped: job cancelled"
                : passed  ? "skipped: the shortage passed"
                          : "skipped: would end after the deadline";
      return;
    }
    e.evaluated = true;
    const auto t0 = Clock::now();
    try {
      WindowScore s = ev_.score(p);
      e.fitness = std::isnan(s.fitness) ? kInf : s.fitness;
      if (!std::isfinite(e.fitness)) e.error = s.error.empty() ? "fitness not finite" : s.error;
      if (on_scored && std::isfinite(e.fitness)) on_scored(e.x, s);
      std::lock_guard<std::mutex> lk(mu_);
      if (s.fitness < best_.fitness) best_ = std::move(s);
    } catch (const std::exception& ex) {
      e.fitness = kInf;
      e.error = ex.what();
    } catch (...) {
      e.fitness = kInf;
      e.error = "unknown exception";
    }
    const double ms = msBetween(t0, Clock::now());
    e.seconds = ms * 1e-3;
    if (missing == 0) {
      // Expected time of the next candidate: the slowest of the last four cache-only ones.
      std::lock_guard<std::mutex> lk(mu_);
      recent_[recent_n_++ % recent_.size()] = ms;
      const size_t k = std::min(recent_n_, recent_.size());
      est_ms_ = *std::max_element(recent_.begin(), recent_.begin() + static_cast<long>(k));
    }
  }

  const WindowEvaluator& ev_;
  const SearchSpace& space_;
  const VoParams base_;
  ThreadPool* pool_;
  const Clock::time_point end_;
  const std::atomic<bool>& cancel_;
  const std::function<bool()> passed_;
  mutable std::mutex mu_;
  double est_ms_;
  const double detect_ms_;
  const int nice_;
  const int cpu_;
  std::array<double, 4> recent_{};
  size_t recent_n_ = 0;
  int skipped_ = 0;
  WindowScore best_;
};

}  // namespace

// ------------------------------------------------------------------------------------ options

const char* toString(SecondKnob k) {
  switch (k) {
    case SecondKnob::kNone: return "none";
    case SecondKnob::kSublevels: return "sublevels";
    case SecondKnob::kDiffusivity: return "diffusivity";
    case SecondKnob::kOctaves: return "octaves";
  }
  return "?";
}

SecondKnob parseSecondKnob(const std::string& s) {
  if (s == "none" || s.empty()) return SecondKnob::kNone;
  if (s == "sublevels" || s == "akaze_sublevels") return SecondKnob::kSublevels;
  if (s == "diffusivity" || s == "akaze_diffusivity") return SecondKnob::kDiffusivity;
  if (s == "octaves" || s == "akaze_octaves") return SecondKnob::kOctaves;
  throw std::invalid_argument("on-line knob '" + s + "': expected none, sublevels, diffusivity or octaves");
}

const char* knobParam(SecondKnob k) {
  switch (k) {
    case SecondKnob::kNone: return "";
    case SecondKnob::kSublevels: return "akaze_sublevels";
    case SecondKnob::kDiffusivity: return "akaze_diffusivity";
    case SecondKnob::kOctaves: return "akaze_octaves";
  }
  return "";
}

std::pair<int, int> defaultKnobBox(SecondKnob k) {
  switch (k) {
    case SecondKnob::kSublevels: return {2, 6};
    case SecondKnob::kOctaves: return {2, 6};
    case SecondKnob::kDiffusivity: return {0, 3};
    case SecondKnob::kNone: break;
  }
  return {0, 0};
}

std::string OnlineTunerOptions::validate() const {
  if (std::string e = rgbdvo::validate(static_cast<const OnlineTunerSettings&>(*this)); !e.empty()) return e;
  if (knob != SecondKnob::kNone) {
    auto box = (knob_lo == 0 && knob_hi == 0) ? defaultKnobBox(knob) : std::pair<int, int>{knob_lo, knob_hi};
    const ParamSpec* s = findParam(knobParam(knob));
    if (!(box.first >= s->lo && box.first < box.second && box.second <= s->hi)) {
      std::ostringstream os;
      os << knobParam(knob) << " box [" << box.first << ", " << box.second << "]: must satisfy " << s->lo
         << " <= lo < hi <= " << s->hi;
      return os.str();
    }
  }
  if (std::string e = fitness.validate(); !e.empty()) return "fitness: " + e;
  return {};
}

VoParams withDetectionFloor(const VoParams& p, const OnlineTunerOptions& opt) {
  VoParams q = p;
  q.detect_floor_tau = opt.tau_lo;
  return q;
}

// -------------------------------------------------------------------------------------- tuner

OnlineTuner::OnlineTuner(const CameraIntrinsics& camera, const VoParams& offline_best, OnlineTunerOptions options,
                         ApplyFn apply, PublishFn publish)
    : camera_(camera), offline_best_(offline_best), opt_(std::move(options)), apply_(std::move(apply)),
      publish_(std::move(publish)), window_(static_cast<size_t>(std::max(2, opt_.window))) {
  opt_.fitness.demanding_below = opt_.trigger_survivors;
  if (std::string e = opt_.validate(); !e.empty()) throw std::invalid_argument("online_tuner: " + e);
  if (std::string e = validate(offline_best_); !e.empty()) throw std::invalid_argument("online_tuner: off-line parameters: " + e);
  if (std::string e = camera_.validate(); !e.empty()) throw std::invalid_argument("online_tuner: camera: " + e);
  if (!apply_ || !publish_) throw std::invalid_argument("online_tuner: apply and publish callbacks are required");
  // Queue of 2: a job can wait behind one prewarm task (never behind more: see onFrame).
  job_pool_ = std::make_unique<ThreadPool>(1, 2);
  table_cache_ = std::make_shared<TableCache>(static_cast<size_t>(3 * opt_.window + 4));
  restore_space_ = std::make_unique<SearchSpace>(searchSpace(0));
  if (opt_.threads > 1) eval_pool_ = std::make_unique<ThreadPool>(opt_.threads, std::max(1, opt_.particles));
  recent_frame_ms_.reserve(30);
}

OnlineTuner::~OnlineTuner() { shutdown(); }

void OnlineTuner::shutdown() {
  shut_.store(true);
  cancel_.store(true);
  job_pool_->shutdown(ThreadPool::ShutdownMode::kDrain);
  if (eval_pool_) eval_pool_->shutdown(ThreadPool::ShutdownMode::kDrain);
}

OnlineTuner::Counters OnlineTuner::counters() const {
  std::lock_guard<std::mutex> lk(mu_);
  return counters_;
}

std::vector<JobRecord> OnlineTuner::jobs() const {
  std::lock_guard<std::mutex> lk(mu_);
  return jobs_;
}

std::optional<VoParams> OnlineTuner::paramsForVersion(int v) const {
  std::lock_guard<std::mutex> lk(mu_);
  auto it = versions_.find(v);
  if (it == versions_.end()) return std::nullopt;
  return it->second.second;
}

std::map<int, std::pair<uint64_t, VoParams>> OnlineTuner::versions() const {
  std::lock_guard<std::mutex> lk(mu_);
  return versions_;
}

SearchSpace OnlineTuner::searchSpace(double floor_tau) const {
  std::vector<std::string> names{"tau_a"};
  std::vector<double> lo{std::max(opt_.tau_lo, floor_tau)}, hi{opt_.tau_hi};
  if (!(lo[0] < hi[0]))
    throw std::invalid_argument("tau box: the window's detection floor " + std::to_string(floor_tau) +
                                " is not below tau_hi = " + std::to_string(opt_.tau_hi));
  if (opt_.knob != SecondKnob::kNone) {
    auto box = (opt_.knob_lo == 0 && opt_.knob_hi == 0) ? defaultKnobBox(opt_.knob)
                                                       : std::pair<int, int>{opt_.knob_lo, opt_.knob_hi};
    names.push_back(knobParam(opt_.knob));
    // +-0.499 so that rounding gives every integer level the same share of the unit interval.
    lo.push_back(box.first - 0.499);
    hi.push_back(box.second + 0.499);
  }
  if (opt_.tune_ransac) {
    for (const char* n : {"d_e1_m", "gamma_o1", "d_e2_m", "gamma_o2"}) {
      names.push_back(n);
      lo.push_back(findParam(n)->lo);
      hi.push_back(findParam(n)->hi);
    }
  }
  return SearchSpace(names, lo, hi);
}

void OnlineTuner::addPreviousBest(const VoParams& p) {
  if (std::string e = validate(p); !e.empty()) throw std::invalid_argument("previous best: " + e);
  std::lock_guard<std::mutex> lk(mu_);
  previous_bests_.insert(previous_bests_.begin(), p);
  if (previous_bests_.size() > 64) previous_bests_.resize(64);
}

std::vector<Seed> OnlineTuner::buildSeeds(const SearchSpace& space, const VoParams& in_force,
                                          double fitness_in_force) const {
  std::vector<VoParams> prev;
  {
    std::lock_guard<std::mutex> lk(mu_);
    prev = previous_bests_;
  }
  std::vector<Seed> seeds;
  std::vector<VoParams> taken;
  auto add = [&](const VoParams& p) {
    // Rounded through the box (clamped, integer knobs rounded) so equality is what a candidate sees.
    const VoParams q = space.apply(in_force, space.fromParams(p));
    for (const VoParams& t : taken)
      if (sameOnDims(space, t, q)) return;
    Seed s;
    s.x = space.fromParams(q);
    if (sameOnDims(space, q, in_force) && std::isfinite(fitness_in_force)) s.fitness = fitness_in_force;
    seeds.push_back(std::move(s));
    taken.push_back(q);
  };
  add(offline_best_);  // particle 0, always
  // Particle 1: the bottom of the tau_A box (the other dimensions as in force). A shortage of
  // keypoints is what launches a job, and the lowest threshold is the candidate most likely to
  // recover them; a job whose budget holds only a few evaluations (the window's optical-flow
  // frames to detect first) then still scores it.
  if (opt_.particles > 1) {
    VoParams floor = in_force;
    floor.tau_a = space.dimensions()[0].lo;
    add(floor);
  }
  const int room = std::min(opt_.max_previous_bests, opt_.particles - 1);
  for (const VoParams& p : prev) {
    if (static_cast<int>(seeds.size()) - 1 >= room) break;
    add(p);
  }
  return seeds;
}

namespace {
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
}  // namespace

void OnlineTuner::onFrame(const FrameResult& r, std::shared_ptr<const FrameFeatures> detection, const Frame& frame,
                          const VoParams& in_force) {
  const auto now = Clock::now();
  const double cpu0 = threadCpuMs();
  // Timing of this call, recorded on every return path.
  struct HookTimer {
    OnlineTuner* t;
    Clock::time_point t0;
    double cpu0;
    ~HookTimer() {
      const double wall = msBetween(t0, Clock::now()), cpu = threadCpuMs() - cpu0;
      std::lock_guard<std::mutex> lk(t->mu_);
      t->counters_.hook_max_ms = std::max(t->counters_.hook_max_ms, wall);
      t->counters_.hook_max_cpu_ms = std::max(t->counters_.hook_max_cpu_ms, cpu);
      t->counters_.hook_total_cpu_ms += cpu;
    }
  } timer{this, now, cpu0};
  WindowFrame wf = windowFrame(r, std::move(detection), frame, in_force);
  prewarm(wf);
  if (wf.detection) prev_frame_ = wf;
  window_.push(std::move(wf));

  latest_utime_.store(r.utime);
  std::unique_lock<std::mutex> lk(mu_);
  noteFrameLocked(r, in_force, now);
  bool restore = false;
  if (!takesTriggerLocked(r, in_force, &restore)) return;
  Job job = makeJobLocked(r, in_force, now, restore);
  lk.unlock();
  launch(std::move(job), lk);
}

WindowFrame OnlineTuner::windowFrame(const FrameResult& r, std::shared_ptr<const FrameFeatures> detection,
                                     const Frame& frame, const VoParams& in_force) const {
  WindowFrame wf;
  wf.seq = r.seq;
  wf.utime = r.utime;
  wf.detection = std::move(detection);
  wf.akaze = akazeKey(in_force);
  if (opt_.knob != SecondKnob::kNone || !wf.detection) wf.frame = std::make_shared<const Frame>(frame);  // shares the pixels
  if (!wf.detection)  // an optical-flow frame: the tuning job detects it at the live floor
    wf.detect_tau = in_force.detect_floor_tau > 0 ? std::min(in_force.detect_floor_tau, in_force.tau_a) : in_force.tau_a;
  wf.status = r.status;
  wf.survivors = r.survivors();
  wf.params_version = r.params_version;
  return wf;
}

void OnlineTuner::prewarm(const WindowFrame& wf) {
  if (!(opt_.prewarm_tables && wf.detection && prev_frame_.detection && !running_.load() && !shut_.load() &&
        job_pool_->queued() == 0 && wf.akaze == prev_frame_.akaze))
    return;
  // Copies of two shared pointers and a few numbers; the table is built on the tuner's thread.
  auto a = prev_frame_.detection, b = wf.detection;
  const uint64_t sa = prev_frame_.seq, sb = wf.seq;
  const AkazeKey key = wf.akaze;
  const int cap = opt_.fitness.max_keypoints;
  auto cache = table_cache_;
  const int nice = opt_.nice, cpu = opt_.cpu;
  job_pool_->trySubmit([this, a, b, sa, sb, key, cap, cache, nice, cpu] {
    lowerThreadPriority(nice, cpu);
    if (cancel_.load() || cache->find(sa, sb, key, cap)) return;
    auto t = std::make_shared<const DistanceTable>(*strongest(a, cap), *strongest(b, cap));
    cache->put(sa, sb, key, cap, std::move(t));
    std::lock_guard<std::mutex> lk(mu_);
    ++counters_.prewarmed;
  });
}

void OnlineTuner::noteFrameLocked(const FrameResult& r, const VoParams& in_force, Clock::time_point now) {
  ++counters_.frames;
  if (recent_frame_ms_.size() < 30) recent_frame_ms_.push_back(r.times.total);
  else recent_frame_ms_[recent_pos_++ % 30] = r.times.total;
  if (r.params_version == last_version_) return;
  last_version_ = r.params_version;
  versions_.emplace(r.params_version, std::make_pair(r.seq, in_force));
  // The swap happened just before this frame started: frame start ~ now - its processing time.
  // A running job's first hand-over (an early best), or a finished job's.
  if (awaiting_ && awaiting_->applied_ms < 0 && r.params_version > awaiting_->base_version)
    awaiting_->applied_ms = msBetween(awaiting_->trigger_time, now - fromMs(r.times.total));
  for (auto it = jobs_.rbegin(); it != jobs_.rend(); ++it) {
    if (it->applied && it->trigger_to_applied_ms < 0 && r.params_version > it->base_version) {
      it->trigger_to_applied_ms = msBetween(it->trigger_time, now - fromMs(r.times.total));
      break;
    }
  }
}

bool OnlineTuner::takesTriggerLocked(const FrameResult& r, const VoParams& in_force, bool* restore) {
  if (shut_.load() || r.status == VoStatus::kFirstFrame || r.status == VoStatus::kBadFrame ||
      r.status == VoStatus::kRepeatedFrame)
    return false;
  rich_streak_.store(r.survivors() >= opt_.trigger_survivors ? rich_streak_.load() + 1 : 0);
  high_streak_ = r.survivors() >= opt_.restore_survivors ? high_streak_ + 1 : 0;
  if (r.survivors() >= opt_.trigger_survivors) {
    // Plenty of survivors for a whole window with parameters the tuner changed: check whether
    // the off-line best would do again (a one-candidate job).
    if (!opt_.restore || high_streak_ < opt_.restore_frames || running_.load() ||
        sameOnDims(*restore_space_, in_force, offline_best_))
      return false;
    *restore = true;
    return true;
  }
  ++counters_.triggers;
  if (running_.load()) {
    ++counters_.skipped_busy;
    return false;
  }
  if (r.utime < cooldown_until_utime_) {
    ++counters_.skipped_cooldown;
    return false;
  }
  return true;
}

OnlineTuner::Job OnlineTuner::makeJobLocked(const FrameResult& r, const VoParams& in_force, Clock::time_point now,
                                            bool restore) const {
  Job job;
  job.id = next_job_id_;
  job.trigger_seq = r.seq;
  job.trigger_utime = r.utime;
  job.trigger_time = now;
  job.in_force = in_force;
  job.version = r.params_version;
  job.restore = restore;
  if (opt_.swap_reserve_ms >= 0) {
    job.reserve_ms = opt_.swap_reserve_ms;
  } else {
    std::vector<double> v = recent_frame_ms_;
    const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.9 * (v.size() - 1))));
    std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
    job.reserve_ms = v[k];
  }
  return job;
}

void OnlineTuner::launch(Job job, std::unique_lock<std::mutex>& lk) {
  const bool restore = job.restore;
  job.window = window_.snapshot();
  if (!restore) {
    // A tuning job scores the frames the live VO detected (keyframes, and the frames whose flow
    // failed, which are the short ones): tau_A acts only through a detection, and the frames
    // the VO tracked by optical flow would have to be detected by the job first, at the floor,
    // 30-60 ms each beside a VO that keeps both cores busy. Until min_window such frames are in
    // the window the trigger waits (the next short frame adds one).
    job.window.erase(std::remove_if(job.window.begin(), job.window.end(), [](const WindowFrame& f) { return !f.detection; }),
                     job.window.end());
    if (job.window.size() < static_cast<size_t>(opt_.min_window)) {
      lk.lock();
      ++counters_.skipped_window;
      return;
    }
  }
  running_.store(true);
  auto shared_job = std::make_shared<Job>(std::move(job));
  if (!job_pool_->trySubmit([this, shared_job] { runJob(*shared_job); })) {
    running_.store(false);
    lk.lock();
    ++counters_.skipped_busy;
    return;
  }
  lk.lock();
  ++next_job_id_;
  ++counters_.launched;
  if (restore) ++counters_.restore_checks;
  high_streak_ = 0;
}

TuningEvent OnlineTuner::eventBase(const Job& job, TuningEvent::Kind kind, const VoParams& theta_new) const {
  TuningEvent e;
  e.kind = kind;
  e.utime = std::max(job.trigger_utime, latest_utime_.load());
  e.job_id = job.id;
  e.trigger_seq = job.trigger_seq;
  e.window_first_seq = job.window.empty() ? 0 : job.window.front().seq;
  e.window_last_seq = job.window.empty() ? 0 : job.window.back().seq;
  e.duration_ms = msBetween(job.trigger_time, Clock::now());
  e.theta_old = thetaOf(job.in_force);
  e.theta_new = thetaOf(theta_new);
  if (opt_.knob != SecondKnob::kNone) {
    const ParamSpec* s = findParam(knobParam(opt_.knob));
    e.extra_names.push_back(s->name);
    e.extra_old.push_back(getParam(job.in_force, *s));
    e.extra_new.push_back(getParam(theta_new, *s));
  }
  e.params_version = job.version;
  return e;
}

// The state a tuning job's search shares with its callbacks (scoring threads and the PSO loop).
struct OnlineTuner::SearchState {
  const Job& job;
  JobRecord& rec;
  const SearchSpace& space;
  double f_before;        // fitness of the parameters in force
  WindowScore s_before;   // their score
  std::function<bool()> passed;  // the shortage passed: frames since the trigger are rich again
  double published_best;  // the best a NEW_BEST event has reported
  std::optional<VoParams> early_theta;  // handed over during the search
  std::mutex early_mu;    // the hand-over state above, shared with the scoring threads
  int scored = 0;         // candidates scored so far
};

void OnlineTuner::runJob(const Job& job) {
  lowerThreadPriority(opt_.nice, opt_.cpu);
  const int now_active = ++active_jobs_;
  {
    std::lock_guard<std::mutex> lk(mu_);
    counters_.peak_jobs = std::max(counters_.peak_jobs, now_active);
  }
  const auto t_start = Clock::now();
  const auto hard_end = job.trigger_time + fromMs(opt_.budget_ms);
  // Leave room for the swap: the VO applies the set before its next frame, and the "applied"
  // clock stops when that frame starts, so the search must end one frame time early.
  const auto search_end = hard_end - fromMs(job.reserve_ms + 2.0);
  JobRecord rec = startRecord(job, t_start);
  publishStarted(job);

  std::optional<VoParams> to_apply;
  try {
    if (opt_.job_probe) opt_.job_probe(job.id);
    if (cancel_.load()) throw std::runtime_error("shutdown: job stopped before it started, nothing applied");
    to_apply = job.restore ? runRestore(job, rec) : runSearch(job, rec, search_end);
  } catch (const std::exception& e) {
    rec.aborted = true;
    rec.message = e.what();
  } catch (...) {
    rec.aborted = true;
    rec.message = "unknown exception";
  }
  rec.duration_ms = msBetween(job.trigger_time, Clock::now());
  if (rec.aborted) abortJob(job, std::move(rec));
  else finishJob(job, std::move(rec), to_apply);
#ifdef __GLIBC__
  if (opt_.trim_heap) ::malloc_trim(0);
#endif
}

JobRecord OnlineTuner::startRecord(const Job& job, Clock::time_point t_start) const {
  JobRecord rec;
  rec.job_id = job.id;
  rec.trigger_seq = job.trigger_seq;
  rec.window_first_seq = job.window.empty() ? 0 : job.window.front().seq;
  rec.window_last_seq = job.window.empty() ? 0 : job.window.back().seq;
  rec.window_frames = static_cast<int>(job.window.size());
  rec.start_delay_ms = msBetween(job.trigger_time, t_start);
  rec.theta_old = rec.theta_new = job.in_force;
  rec.base_version = job.version;
  rec.trigger_time = job.trigger_time;
  rec.restore = job.restore;
  return rec;
}

void OnlineTuner::publishStarted(const Job& job) {
  TuningEvent started = eventBase(job, TuningEvent::Kind::kStarted, job.in_force);
  started.message = job.restore ? "restore check: " + std::to_string(opt_.restore_frames) + " frames with at least " +
                                      std::to_string(opt_.restore_survivors) + " survivors"
                                : "trigger: " + std::to_string(job.window.empty() ? 0 : job.window.back().survivors) +
                                      " survivors < " + std::to_string(opt_.trigger_survivors);
  publish_(started);
}

std::optional<VoParams> OnlineTuner::runRestore(const Job& job, JobRecord& rec) {
  // One candidate: the off-line best on the searched dimensions, over the rich frames that
  // launched the check (the window's last restore_frames).
  const size_t k = std::min(job.window.size(), static_cast<size_t>(opt_.restore_frames));
  WindowEvaluator ev(std::vector<WindowFrame>(job.window.end() - static_cast<long>(k), job.window.end()), camera_,
                     opt_.fitness, table_cache_);
  const SearchSpace space = searchSpace(ev.floorTau());
  const VoParams cand = space.apply(job.in_force, space.fromParams(offline_best_));
  const auto tb = Clock::now();
  const WindowScore now_s = ev.score(job.in_force);
  const WindowScore off_s = ev.score(cand);
  rec.before_eval_ms = msBetween(tb, Clock::now());
  rec.evaluations = 2;
  rec.fitness_before = now_s.fitness;
  rec.fitness_after = now_s.fitness;
  rec.survivors_before = rec.survivors_after = now_s.mean_survivors;
  std::ostringstream msg;
  msg.precision(3);
  std::optional<VoParams> to_apply;
  if (restoreApplies(off_s.fitness, off_s.shortfall_all, opt_.restore_max_shortfall, opt_.apply)) {
    to_apply = cand;
    rec.theta_new = cand;
    rec.fitness_after = off_s.fitness;
    rec.survivors_after = off_s.mean_survivors;
    msg << "restored the off-line parameters (their survivor shortfall over the window " << off_s.shortfall_all
        << " <= " << opt_.restore_max_shortfall << ")";
  } else {
    msg << "kept the parameters in force (the off-line ones would fall short: shortfall " << off_s.shortfall_all
        << " > " << opt_.restore_max_shortfall << (opt_.apply ? "" : "; dry run") << ")";
  }
  rec.message = msg.str();
  return to_apply;
}

ApplyRule OnlineTuner::applyRule() const {
  ApplyRule rule;
  rule.min_gain = opt_.min_gain;
  rule.min_shortfall_gain = opt_.min_shortfall_gain;
  rule.self_supervised = opt_.fitness.kind == WindowFitness::kSelfSupervised;
  return rule;
}

std::optional<VoParams> OnlineTuner::runSearch(const Job& job, JobRecord& rec, Clock::time_point search_end) {
  WindowEvaluator ev(job.window, camera_, opt_.fitness, table_cache_);
  const SearchSpace space = searchSpace(ev.floorTau());
  // fitness_before: the parameters in force; this also builds the consecutive distance tables.
  const auto tb = Clock::now();
  double f_before = kInf;
  WindowScore s_before;
  try {
    s_before = ev.score(job.in_force);
    f_before = s_before.fitness;
  } catch (const std::exception& e) {
    s_before.error = e.what();
  }
  rec.before_eval_ms = msBetween(tb, Clock::now());
  rec.fitness_before = f_before;
  rec.survivors_before = s_before.mean_survivors;

  // The slowest detection of a window frame: the live one, or the job's own for frames the live VO
  // tracked by optical flow.
  const WindowEvaluator::Stats st0 = ev.stats();
  double detect_ms = st0.detections > 0 ? st0.detect_ms / static_cast<double>(st0.detections) : 0.0;
  for (const auto& f : job.window)
    if (f.detection) detect_ms = std::max(detect_ms, f.detection->detect_ms + f.detection->depth_ms);
  // First guess of a candidate's time: the scoring above without the tables it built (later
  // candidates reuse them), with a margin; replaced by measured times after the first candidate.
  const double first_estimate_ms = 1.5 * std::max(1.0, rec.before_eval_ms - st0.tables_ms - st0.detect_ms);
  // The shortage passed: frames since the trigger (the trigger frame reset the streak) are rich again.
  auto passed = [this] { return opt_.passed_frames > 0 && rich_streak_.load() >= opt_.passed_frames; };
  JobObjective objective(ev, space, job.in_force, eval_pool_.get(), search_end, cancel_, passed, first_estimate_ms,
                         detect_ms, opt_.nice, opt_.cpu);
  PsoOptions pso = psoOptions(job, space, f_before, search_end);
  for (const auto& sd : pso.common.seeds) rec.seeds_reused += sd.fitness.has_value();
  SearchState st{job, rec, space, f_before, std::move(s_before), passed, f_before, std::nullopt, {}, 0};
  objective.on_scored = [this, &st](const Eigen::VectorXd& x, const WindowScore& sc) { onScored(st, x, sc); };
  pso.common.on_iteration = [this, &st](const IterationInfo& info) { return onIteration(st, info); };
  const OptimResult res = optimizePso(space.dims(), objective, pso);
  const WindowEvaluator::Stats s = ev.stats();
  rec.evaluations = res.evaluations + 1;  // + fitness_before
  rec.skipped = objective.skipped();
  rec.redetections = s.detections;
  rec.redetect_ms = s.detect_ms;
  rec.tables_ms = s.tables_ms;
  rec.tables_built = s.tables;
  rec.tables_cached = s.cached_tables;
  return concludeSearch(st, res, objective.bestScore());
}

PsoOptions OnlineTuner::psoOptions(const Job& job, const SearchSpace& space, double f_before,
                                   Clock::time_point search_end) const {
  PsoOptions pso;
  pso.particles = opt_.particles;
  pso.common.max_iterations = opt_.iterations;
  pso.common.stall_iterations = opt_.stall_iterations;
  pso.common.seed = opt_.seed + static_cast<uint64_t>(job.id);
  pso.common.seeds = buildSeeds(space, job.in_force, f_before);
  const double left_s = std::chrono::duration<double>(search_end - Clock::now()).count();
  pso.common.budget.max_seconds = std::max(1e-6, left_s);
  return pso;
}

// Early hand-over: the first candidate that passes the rule goes to the VO as soon as it is
// scored, not at the end of its PSO iteration (a slow job may never finish one), while the
// shortage is still on (the latest frame short too): a job triggered by a few blurred frames
// that the VO has since left behind waits, and ends when the shortage has passed.
void OnlineTuner::onScored(SearchState& st, const Eigen::VectorXd& x, const WindowScore& sc) {
  std::lock_guard<std::mutex> lk(st.early_mu);
  ++st.scored;
  if (!opt_.apply_early || !opt_.apply || st.rec.handovers > 0 || cancel_.load() || rich_streak_.load() > 0 ||
      !passesApplyRule(applyRule(), sc.fitness, sc.shortfall, st.f_before, st.s_before.shortfall))
    return;
  const VoParams theta = st.space.apply(st.job.in_force, x);
  if (!validate(theta).empty()) return;
  st.early_theta = theta;
  handOver(st.job, st.rec, theta);
  st.rec.early_evaluations = st.scored;
  st.published_best = sc.fitness;
  TuningEvent nb = eventBase(st.job, TuningEvent::Kind::kNewBest, theta);
  nb.evaluations = st.scored;
  nb.fitness_before = st.f_before;
  nb.fitness_after = sc.fitness;
  nb.message = "candidate " + std::to_string(st.scored) + "; handed to the VO at once (the search goes on)";
  publish_(nb);
}

bool OnlineTuner::onIteration(SearchState& st, const IterationInfo& info) {
  std::lock_guard<std::mutex> lk(st.early_mu);
  if (info.iteration == 0 && info.population)
    for (const auto& x : *info.population) st.rec.initial_swarm.push_back(st.space.apply(st.job.in_force, x));
  if (info.best_fitness < st.published_best) {
    st.published_best = info.best_fitness;
    TuningEvent nb = eventBase(st.job, TuningEvent::Kind::kNewBest, st.space.apply(st.job.in_force, info.best_x));
    nb.evaluations = info.evaluations;
    nb.fitness_before = st.f_before;
    nb.fitness_after = info.best_fitness;
    nb.message = "iteration " + std::to_string(info.iteration);
    publish_(nb);
  }
  return !cancel_.load() && !st.passed();
}

std::optional<VoParams> OnlineTuner::concludeSearch(SearchState& st, const OptimResult& res, const WindowScore& best) {
  JobRecord& rec = st.rec;
  JobOutcomeInputs in;
  in.cancelled = cancel_.load();
  in.passed = !in.cancelled && st.passed();
  in.apply = opt_.apply;
  in.early_handed = st.early_theta.has_value();
  in.best_fitness = res.best_fitness;
  in.best_shortfall = best.shortfall;
  in.fitness_before = st.f_before;
  in.shortfall_before = st.s_before.shortfall;
  in.rule = applyRule();
  std::optional<VoParams> theta;  // the final best, when one was scored
  if (std::isfinite(res.best_fitness)) theta = st.space.apply(st.job.in_force, res.best_x);
  const std::string invalid = theta ? validate(*theta) : std::string();
  in.best_valid = invalid.empty();
  in.early_is_best = in.early_handed && theta && sameOnDims(st.space, *st.early_theta, *theta);
  const JobOutcome outcome = decideJobOutcome(in);
  if (outcome == JobOutcome::kCancelled)
    throw std::runtime_error(st.early_theta ? "shutdown: job stopped; the early best handed over stays in force"
                                            : "shutdown: job stopped, nothing applied");
  rec.passed = in.passed;
  const bool better = outcome == JobOutcome::kDryRun || outcome == JobOutcome::kFailed ||
                      outcome == JobOutcome::kApplied || outcome == JobOutcome::kAppliedEarly;
  rec.fitness_after = better ? res.best_fitness : st.f_before;
  if (outcome == JobOutcome::kFailed) throw std::runtime_error("best candidate invalid: " + invalid);
  std::ostringstream msg;
  msg << toString(res.stop) << ", " << res.iterations << " iterations";
  if (rec.skipped > 0)
    msg << ", " << rec.skipped << (rec.passed ? " candidates not started" : " candidates skipped at the deadline");
  std::optional<VoParams> to_apply;
  if (better) {
    rec.theta_new = *theta;
    rec.survivors_after = best.mean_survivors;
    if (outcome == JobOutcome::kDryRun) {
      msg << "; dry run: best not applied";
    } else if (outcome == JobOutcome::kAppliedEarly) {
      msg << "; applied (handed over early, after " << rec.early_evaluations << " evaluations)";
    } else {
      to_apply = *theta;
      msg << (st.early_theta ? "; applied (an early best after " + std::to_string(rec.early_evaluations) +
                                   " evaluations, then this final one)"
                             : std::string("; applied"));
    }
  } else {
    msg << describeKept(st, outcome, res, best);
  }
  rec.message = msg.str();
  return to_apply;
}

// The message (and the record's survivors) of a job that keeps what is in force.
std::string OnlineTuner::describeKept(SearchState& st, JobOutcome outcome, const OptimResult& res,
                                      const WindowScore& best) const {
  JobRecord& rec = st.rec;
  std::ostringstream msg;
  if (outcome == JobOutcome::kKeptEarly) {
    // The early best passed the rule; the final one did not (or the shortage passed): keep the early one.
    rec.theta_new = *st.early_theta;
    rec.fitness_after = st.f_before;
    msg << "; applied the best handed over early (after " << rec.early_evaluations << " evaluations); "
        << (rec.passed ? "then the shortage passed" : "the final best did not pass the apply rule");
    return msg.str();
  }
  rec.survivors_after = rec.survivors_before;
  if (outcome == JobOutcome::kPassed) {
    msg << "; the shortage passed (" << opt_.passed_frames << " frames in a row with at least "
        << opt_.trigger_survivors << " survivors since the trigger): kept the parameters in force";
  } else if (outcome == JobOutcome::kNoRecovery) {
    std::ostringstream sf;
    sf.precision(3);
    sf << "; kept the parameters in force (best fitness " << res.best_fitness << " < " << st.f_before
       << ", but the demanding frames' shortfall " << best.shortfall << " vs " << st.s_before.shortfall
       << " is no recovery)";
    msg << sf.str();
  } else {
    msg << "; kept the parameters in force (no candidate beat them" << (std::isfinite(st.f_before) ? "" : ": none scored")
        << ")";
    if (!std::isfinite(st.f_before) && !st.s_before.error.empty()) msg << ": " << st.s_before.error;
  }
  return msg.str();
}

void OnlineTuner::abortJob(const Job& job, JobRecord rec) {
  // An early best already handed over stays in force (the VO may have taken it).
  const bool handed = rec.handovers > 0;
  rec.applied = handed;
  if (handed) rec.expected_version = rec.base_version + rec.handovers - rec.handovers_replaced;
  TuningEvent ab = eventBase(job, TuningEvent::Kind::kAborted, handed ? rec.theta_new : job.in_force);
  ab.evaluations = rec.evaluations;
  ab.fitness_before = rec.fitness_before;
  ab.fitness_after = rec.fitness_before;
  ab.message = rec.message;
  if (handed) ab.params_version = rec.expected_version;
  storeRecord(std::move(rec));
  publish_(ab);
  endJob();
}

void OnlineTuner::finishJob(const Job& job, JobRecord rec, const std::optional<VoParams>& to_apply) {
  // The final hand-over goes out before the record is stored: the hook times the first swap of
  // the job (awaiting_) until storeRecord moves it into the record. The job counts as running
  // until its last event is out, so events of two jobs never interleave.
  if (to_apply) handOver(job, rec, *to_apply);
  TuningEvent fin = eventBase(job, TuningEvent::Kind::kFinished, rec.theta_new);
  fin.evaluations = rec.evaluations;
  fin.fitness_before = rec.fitness_before;
  fin.fitness_after = rec.fitness_after;
  fin.message = rec.message;
  if (rec.handovers > 0) {
    rec.applied = true;
    rec.expected_version = rec.base_version + rec.handovers - rec.handovers_replaced;
    fin.params_version = rec.expected_version;
  }
  // A job that found the shortage gone changed nothing: the next shortage may start one at once.
  const bool cooldown = !(rec.passed && rec.handovers == 0);
  storeRecord(std::move(rec));
  publish_(fin);
  endJob(cooldown);
}

void OnlineTuner::handOver(const Job& job, JobRecord& rec, const VoParams& theta) {
  {
    std::lock_guard<std::mutex> lk(mu_);
    if (rec.handovers == 0) awaiting_ = Awaiting{job.id, job.version, job.trigger_time, -1};
  }
  rec.theta_new = theta;
  const bool replaced = apply_(std::make_shared<const VoParams>(theta));
  ++rec.handovers;
  rec.handovers_replaced += replaced ? 1 : 0;
  std::lock_guard<std::mutex> lk(mu_);
  ++counters_.handovers;
  counters_.handovers_replaced += replaced ? 1 : 0;
}

void OnlineTuner::storeRecord(JobRecord rec) {
  std::lock_guard<std::mutex> lk(mu_);
  if (awaiting_ && awaiting_->job_id == rec.job_id) {
    if (awaiting_->applied_ms >= 0) rec.trigger_to_applied_ms = awaiting_->applied_ms;
    awaiting_.reset();
  }
  if (rec.aborted) ++counters_.aborted;
  if (rec.passed) ++counters_.passed;
  if (rec.applied) {
    ++counters_.applied;
    previous_bests_.insert(previous_bests_.begin(), rec.theta_new);
    if (previous_bests_.size() > 64) previous_bests_.resize(64);
  }
  jobs_.push_back(std::move(rec));
}

void OnlineTuner::endJob(bool cooldown) {
  std::lock_guard<std::mutex> lk(mu_);
  if (cooldown) cooldown_until_utime_ = latest_utime_.load() + static_cast<int64_t>(std::llround(opt_.cooldown_s * 1e6));
  --active_jobs_;
  running_.store(false);
}

}  // namespace rgbdvo
