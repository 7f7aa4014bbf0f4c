/// The on-line tuner: when too few keypoints survive the RANSAC loops it tunes tau_A
/// (and optionally a second AKAZE knob and the RANSAC parameters) on a window of recent frames
/// with a seeded PSO within a time budget, and hands the best parameters to the VO, which swaps
/// them in between frames.
///
/// Threads and states. `onFrame()` is the runtime's frame hook: it runs on the VO thread after
/// each processed frame, copies shared pointers into the window, and returns in microseconds; it
/// never blocks and never waits for a job. A job runs on the tuner's own bounded pool (one job
/// thread, queue of one); candidate evaluations run inline on it when `threads` = 1, else on an
/// evaluation pool of `threads` workers. States of the tuner: idle -> running (one job) -> idle,
/// shut down (final). At most one job exists at a time: a trigger while one runs, or before the
/// cooldown since the last one ended has passed, is counted and ignored.
///
/// A job: (1) STARTED event; (2) scores the parameters in force on the window's frames with a
/// live detection (fitness_before); (3) PSO over the box with seeds: particle 0 = the off-line
/// best (the parameters the run started with), particle 1 = the bottom of the tau_A box,
/// particles 2.. = the bests of earlier jobs (most recent first, distinct), the rest random; a seed equal to the parameters in force reuses fitness_before instead of being
/// evaluated again (Seed::fitness); NEW_BEST events as the best improves; (4) at the deadline
/// (trigger time + budget, minus the time one VO frame and one candidate take, so the swap lands
/// within the budget) or when the PSO stops, the best found is applied through `apply` if it
/// beats fitness_before by more than `min_gain`; (5) FINISHED (theta_new = what was applied, or
/// theta_old) or ABORTED (an exception, or shutdown) event. A job that throws never takes the
/// tuner or the VO down: the exception is caught at the job boundary, ABORTED says why, nothing
/// is applied, and the tuner returns to idle.
///
/// Which parameters each frame used: the hook sees FrameResult::params_version and records the
/// parameters in force for each new version (paramsForVersion()), so a stats file's
/// params_version column maps to a full parameter set.
#pragma once

#include "rgbdvo/config/online_settings.hpp"
#include "rgbdvo/core/camera.hpp"
#include "rgbdvo/core/features.hpp"
#include "rgbdvo/core/frame.hpp"
#include "rgbdvo/core/odometry.hpp"
#include "rgbdvo/core/params.hpp"
#include "rgbdvo/tuner/job_outcome.hpp"
#include "rgbdvo/tuner/optimizer.hpp"
#include "rgbdvo/tuner/pso.hpp"
#include "rgbdvo/tuner/search_space.hpp"
#include "rgbdvo/tuner/thread_pool.hpp"
#include "rgbdvo/core/tuning_event.hpp"
#include "rgbdvo/tuner/window.hpp"
#include "rgbdvo/tuner/window_evaluator.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace rgbdvo {

/// The AKAZE knob searched besides tau_A. OpenCV 4.6's cv::AKAZE does not expose the paper's
/// contrast-factor percentile tau_P; see tuner/README_online.md for the measured substitute.
enum class SecondKnob { kNone, kSublevels, kDiffusivity, kOctaves };
const char* toString(SecondKnob k);
/// "none" | "sublevels" | "diffusivity" | "octaves"; throws std::invalid_argument otherwise.
SecondKnob parseSecondKnob(const std::string& s);
/// Parameter-table name of the knob ("akaze_sublevels", ...), "" for kNone.
const char* knobParam(SecondKnob k);

/// The tuner's options: the numeric settings (config/online_settings.hpp, declared once in a
/// table that the YAML loader and validate() read), the second knob, the CPU pin and the fitness.
struct OnlineTunerOptions : OnlineTunerSettings {
  SecondKnob knob = SecondKnob::kNone;
  int cpu = -1;                 ///< pin the tuner's threads to this CPU (Linux; -1 = not pinned)
  /// The window fitness; its demanding_below is set to trigger_survivors by the tuner.
  FitnessOptions fitness;

  /// Test instrumentation: called on the job thread right after STARTED (may sleep or throw).
  std::function<void(int64_t job_id)> job_probe;

  /// Empty when valid, else "field = value: rule": the settings' table bounds and rules, the
  /// knob box, the fitness options.
  std::string validate() const;
};

/// The knob's default box: sublevels 2..6, octaves 2..6, diffusivity 0..3.
std::pair<int, int> defaultKnobBox(SecondKnob k);

/// Parameters for the live VO when the on-line tuner is on: `p` with detect_floor_tau set to the
/// bottom of the tuner's tau box, so every detection process() makes (the frames a tuning job
/// scores) can serve any candidate tau_A; keyframe jobs detect at tau_A itself.
VoParams withDetectionFloor(const VoParams& p, const OnlineTunerOptions& opt);

/// What one job did (for the benchmark and tests).
struct JobRecord {
  int64_t job_id = 0;
  uint64_t trigger_seq = 0;
  uint64_t window_first_seq = 0, window_last_seq = 0;
  int window_frames = 0;
  double start_delay_ms = 0;       ///< trigger to job start (pool pick-up)
  double duration_ms = 0;          ///< trigger to end of the job
  double trigger_to_applied_ms = -1;  ///< trigger to the start of the first frame with the new parameters (-1: none)
  int evaluations = 0;
  int skipped = 0;                 ///< candidates not started (deadline)
  double fitness_before = kInf, fitness_after = kInf;
  double survivors_before = 0, survivors_after = 0;  ///< mean window survivors of old / best parameters
  VoParams theta_old, theta_new;
  bool applied = false;
  bool aborted = false;
  bool restore = false;            ///< a restore check (one candidate: the off-line best)
  bool passed = false;             ///< ended early: the shortage passed (passed_frames) before it applied anything
  std::string message;             ///< stop reason or abort reason
  int redetections = 0;            ///< AKAZE runs for other knob values
  int tables_built = 0, tables_cached = 0;  ///< distance tables the job built / found prewarmed
  double redetect_ms = 0, tables_ms = 0;
  double before_eval_ms = 0;       ///< scoring the parameters in force (builds the caches)
  int expected_version = -1;       ///< params_version in force once the job's last hand-over is swapped in
  int base_version = 0;            ///< params_version in force at the trigger
  int handovers = 0;               ///< parameter sets handed to the VO (2 = an early one, then the final best)
  int handovers_replaced = 0;      ///< of those, replaced before the VO took them
  int early_evaluations = -1;      ///< evaluations when the early hand-over was made (-1: none)
  std::vector<VoParams> initial_swarm;  ///< the PSO's particles before the first move, in particle order
  int seeds_reused = 0;            ///< seeds not evaluated again (equal to the parameters in force)
  std::chrono::steady_clock::time_point trigger_time;  ///< when the hook saw the triggering frame
};

class OnlineTuner {
 public:
  /// Hands a set to the VO; returns true when it replaced a set the VO had not taken yet.
  using ApplyFn = std::function<bool(std::shared_ptr<const VoParams>)>;
  using PublishFn = std::function<void(TuningEvent)>;

  /// `offline_best`: the parameters the run started with (particle 0 of every job). `apply`
  /// hands a parameter set to the VO (Runtime::setPendingParams); `publish` an event
  /// (Runtime::postTuningEvent). Both must be thread-safe and must not block. Throws
  /// std::invalid_argument for invalid options or parameters.
  OnlineTuner(const CameraIntrinsics& camera, const VoParams& offline_best, OnlineTunerOptions options, ApplyFn apply,
              PublishFn publish);
  /// Calls shutdown().
  ~OnlineTuner();
  OnlineTuner(const OnlineTuner&) = delete;
  OnlineTuner& operator=(const OnlineTuner&) = delete;

  /// The frame hook (VO thread, after Odometry::process). `detection` = Odometry::lastDetection(),
  /// `in_force` = Odometry::params() (the parameters this frame used). Returns in microseconds.
  void onFrame(const FrameResult& r, std::shared_ptr<const FrameFeatures> detection, const Frame& frame,
               const VoParams& in_force);

  /// Stops taking triggers; a running job is told to stop (it publishes ABORTED "shutdown" and
  /// applies nothing) and joined. Idempotent. Call before the runtime's VO loop ends so that
  /// the ABORTED event is delivered.
  void shutdown();

  struct Counters {
    uint64_t frames = 0;          ///< frames seen by the hook
    uint64_t triggers = 0;        ///< frames below the trigger
    uint64_t launched = 0;        ///< jobs started
    uint64_t skipped_busy = 0;    ///< triggers while a job ran
    uint64_t skipped_cooldown = 0;
    uint64_t skipped_window = 0;  ///< too few frames in the window
    uint64_t applied = 0;         ///< jobs that applied new parameters
    uint64_t handovers = 0;       ///< parameter sets handed to the VO (a job may hand over an early best, then its final)
    uint64_t handovers_replaced = 0;  ///< of those, replaced by a later one before the VO took them
    uint64_t aborted = 0;
    uint64_t prewarmed = 0;       ///< distance tables built ahead of jobs
    uint64_t restore_checks = 0;  ///< jobs that checked the off-line best (counted in launched)
    uint64_t passed = 0;          ///< jobs ended early because the shortage passed (JobRecord::passed)
    double hook_max_ms = 0;       ///< slowest onFrame, wall clock (includes preemption)
    double hook_max_cpu_ms = 0;   ///< slowest onFrame in CPU time of the VO thread
    double hook_total_cpu_ms = 0; ///< all onFrame calls, CPU time
    int peak_jobs = 0;            ///< most jobs running at once (must stay 1)
  };
  Counters counters() const;
  std::vector<JobRecord> jobs() const;
  bool busy() const { return running_.load(); }
  /// Parameters of version v as the hook saw them in force (nullopt: not seen yet).
  std::optional<VoParams> paramsForVersion(int v) const;
  /// Every version seen so far with the seq of the first frame that used it.
  std::map<int, std::pair<uint64_t, VoParams>> versions() const;
  const OnlineTunerOptions& options() const { return opt_; }
  /// The search space of a job whose window floor is `floor_tau`.
  SearchSpace searchSpace(double floor_tau) const;
  /// Adds a best from elsewhere (e.g. an earlier run) as the most recent earlier best: it seeds
  /// the next jobs' particles after particle 0. Throws std::invalid_argument when invalid.
  void addPreviousBest(const VoParams& p);
  /// Seeds of a job (exposed for tests): particle 0 = off-line best, the box's floor, then earlier bests, each
  /// with Seed::fitness = `fitness_in_force` when it equals `in_force` on the searched dims.
  std::vector<Seed> buildSeeds(const SearchSpace& space, const VoParams& in_force, double fitness_in_force) const;

 private:
  struct Job {
    int64_t id = 0;
    uint64_t trigger_seq = 0;
    int64_t trigger_utime = 0;
    std::chrono::steady_clock::time_point trigger_time;
    std::vector<WindowFrame> window;
    VoParams in_force;
    int version = 0;
    double reserve_ms = 0;
    bool restore = false;
  };
  struct SearchState;
  // The frame hook's parts (VO thread); *Locked run with mu_ held.
  WindowFrame windowFrame(const FrameResult& r, std::shared_ptr<const FrameFeatures> detection, const Frame& frame,
                          const VoParams& in_force) const;
  void prewarm(const WindowFrame& wf);
  void noteFrameLocked(const FrameResult& r, const VoParams& in_force, std::chrono::steady_clock::time_point now);
  bool takesTriggerLocked(const FrameResult& r, const VoParams& in_force, bool* restore);
  Job makeJobLocked(const FrameResult& r, const VoParams& in_force, std::chrono::steady_clock::time_point now,
                    bool restore) const;
  void launch(Job job, std::unique_lock<std::mutex>& lk);  // lk: mu_, unlocked on entry, locked on return
  // A job's parts (job thread).
  void runJob(const Job& job);
  JobRecord startRecord(const Job& job, std::chrono::steady_clock::time_point t_start) const;
  void publishStarted(const Job& job);
  std::optional<VoParams> runRestore(const Job& job, JobRecord& rec);
  std::optional<VoParams> runSearch(const Job& job, JobRecord& rec, std::chrono::steady_clock::time_point search_end);
  PsoOptions psoOptions(const Job& job, const SearchSpace& space, double f_before,
                        std::chrono::steady_clock::time_point search_end) const;
  ApplyRule applyRule() const;
  void onScored(SearchState& st, const Eigen::VectorXd& x, const WindowScore& sc);
  bool onIteration(SearchState& st, const IterationInfo& info);
  std::optional<VoParams> concludeSearch(SearchState& st, const OptimResult& res, const WindowScore& best);
  std::string describeKept(SearchState& st, JobOutcome outcome, const OptimResult& res, const WindowScore& best) const;
  void abortJob(const Job& job, JobRecord rec);
  void finishJob(const Job& job, JobRecord rec, const std::optional<VoParams>& to_apply);
  void handOver(const Job& job, JobRecord& rec, const VoParams& theta);
  void storeRecord(JobRecord rec);
  void endJob(bool cooldown = true);  // cooldown: the next trigger waits cooldown_s
  TuningEvent eventBase(const Job& job, TuningEvent::Kind kind, const VoParams& theta_new) const;

  CameraIntrinsics camera_;
  VoParams offline_best_;
  OnlineTunerOptions opt_;
  ApplyFn apply_;
  PublishFn publish_;
  FrameWindow window_;
  std::unique_ptr<ThreadPool> job_pool_, eval_pool_;
  std::shared_ptr<TableCache> table_cache_;
  WindowFrame prev_frame_;  // VO thread only: the last frame pushed (for prewarming)
  int high_streak_ = 0;     // VO thread only: frames in a row with >= restore_survivors
  std::atomic<int> rich_streak_{0};  // written by the VO thread: frames in a row with >= trigger_survivors
  std::unique_ptr<SearchSpace> restore_space_;  // the searched dimensions, for comparisons

  std::atomic<bool> running_{false};
  std::atomic<bool> cancel_{false};
  std::atomic<bool> shut_{false};
  std::atomic<int> active_jobs_{0};
  std::atomic<int64_t> latest_utime_{0};  // utime of the latest frame the hook saw

  mutable std::mutex mu_;  // everything below
  Counters counters_;
  int64_t cooldown_until_utime_ = 0;  // stream time: frames before it do not trigger
  std::vector<JobRecord> jobs_;
  std::vector<VoParams> previous_bests_;  // most recent first
  std::map<int, std::pair<uint64_t, VoParams>> versions_;
  int last_version_ = -1;
  // The running job's first hand-over, timed by the hook when the VO swaps it in.
  struct Awaiting {
    int64_t job_id = 0;
    int base_version = 0;
    std::chrono::steady_clock::time_point trigger_time;
    double applied_ms = -1;
  };
  std::optional<Awaiting> awaiting_;
  int64_t next_job_id_ = 1;
  std::vector<double> recent_frame_ms_;  // ring of the last 30 VO frame times
  size_t recent_pos_ = 0;
};

}  // namespace rgbdvo
