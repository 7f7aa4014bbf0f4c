/// The on-line tuner's numeric settings, declared once in a table (name, unit, bounds, doc; the
/// defaults are the initialisers below), like the VO parameters in core/params.hpp.
///
/// The table drives the `online_tuner:` section of a run configuration (config/config.hpp),
/// OnlineTunerOptions::validate (tuner/online_tuner.hpp, whose options derive from this struct)
/// and the listing in config/rgbdvo.yaml (test_package checks that it names every row). It lives
/// here, not in tuner/, because the YAML loader may not depend on the tuner. The settings that
/// are names rather than numbers (knob, fitness, cpu) and the run-level ones (enabled,
/// opencv_threads) are RunConfig fields of their own.
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace rgbdvo {

struct OnlineTunerSettings {
  int trigger_survivors = 50;   ///< a frame with fewer survivors of both RANSAC loops triggers (paper: 50)
  int window = 10;              ///< frames kept for a job
  int min_window = 4;           ///< a tuning job needs at least this many frames with a live detection in the window
  double budget_ms = 1000;      ///< trigger to applied, milliseconds
  /// No trigger is taken until this long after the last job ended, seconds of stream time (frame
  /// utimes: the wall clock for a live camera; for a replay, recorded time, so the frames
  /// between jobs do not depend on how fast this machine replays). A job that ended because its
  /// shortage passed (passed_frames) and handed nothing over starts no cooldown.
  double cooldown_s = 2.0;
  int threads = 1;              ///< threads evaluating candidates (1 = inline on the job thread)
  int particles = 12;
  int iterations = 5;           ///< PSO iterations after the initial swarm
  int stall_iterations = 3;     ///< stop after this many iterations without improvement (0 = never)
  double tau_lo = 3e-4;         ///< tau_A search box; tau_lo is also the live VO's detection floor
  double tau_hi = 4e-3;
  int knob_lo = 0, knob_hi = 0; ///< knob box (integers); 0/0 = the knob's default box (defaultKnobBox)
  bool tune_ransac = false;     ///< also search d_e1_m, gamma_o1, d_e2_m, gamma_o2 (table bounds)
  int max_previous_bests = 11;  ///< seeds from earlier jobs (paper: 11), at most particles - 1
  double min_gain = 0;          ///< apply only when best < fitness_before - min_gain
  /// Self-supervised fitness: apply only when the best also lowers the demanding frames'
  /// survivor shortfall S by at least this much (0.02 = 5 survivors per frame at N* = 250).
  /// A job exists to recover keypoints; when no candidate does (a bare wall), the other terms
  /// alone are not a reason to change the parameters.
  double min_shortfall_gain = 0.02;
  uint64_t seed = 1;            ///< PSO seed of job k is seed + k
  int nice = 19;                ///< niceness of the tuner's threads (Linux; 0 = unchanged; see README_online.md)
  /// Extra wait reserved for the swap: the VO applies new parameters before its next frame.
  /// < 0: estimate from recent frame times (p90 of the last 30), else this many milliseconds.
  double swap_reserve_ms = -1;
  /// Between jobs, build each new frame's distance table to the previous frame on the tuner's
  /// thread (one table per frame, a few milliseconds), so that a job starts with its window's
  /// consecutive tables ready instead of spending most of its budget on them.
  bool prewarm_tables = true;
  /// false = dry run: jobs run and publish their events, but nothing is handed to the VO (to
  /// watch what the tuner would do, and to measure its load on unchanged parameters).
  bool apply = true;
  /// After each job, give the allocator's free pages back to the system (glibc malloc_trim, on
  /// the job's thread): a job's images and tables are freed into malloc's arenas, which keep
  /// the pages resident, so without it RSS creeps up with the jobs while the heap in use is flat.
  bool trim_heap = true;
  /// Hand a candidate to the VO as soon as it is scored and passes the apply rule (min_gain and,
  /// for the self-supervised fitness, min_shortfall_gain) while the latest frame is still short
  /// of trigger_survivors, then go on searching; at the end the final best replaces it when it differs. Every frame the job
  /// spends on the old parameters is a frame tracked on too few keypoints: on the darkened fr1_xyz
  /// frames, applying after ~70 ms instead of ~250 ms took the ATE from 0.083 to 0.028 m
  /// (README_online.md). false = apply once, at the end of the job.
  bool apply_early = true;

  /// Return to the off-line best when the scene is rich again: after `restore_frames` frames in
  /// a row with at least `restore_survivors` survivors under parameters the tuner changed (not
  /// held back by the cooldown: it is one cheap candidate, and a lowered tau_A on rich frames
  /// costs the VO time on every frame), a one-candidate job scores the off-line best on those
  /// frames and applies it when its survivor shortfall there is at most restore_max_shortfall.
  bool restore = true;
  int restore_survivors = 500;
  int restore_frames = 4;       ///< 2..window
  double restore_max_shortfall = 0.05;

  /// A shortage that passes on its own ends the job: once this many frames in a row after the
  /// trigger have at least trigger_survivors survivors, the job starts no more candidates and
  /// applies nothing (an early best already handed over stays). A blur of a few frames then
  /// costs a short job, not a lowered tau_A on the rich frames that follow. 0 = never.
  int passed_frames = 5;
};

/// One row of the table.
struct OnlineSettingSpec {
  const char* name;   ///< key under `online_tuner:`
  const char* unit;   ///< "ms", "s", "frames", ... ("" if none)
  double lo, hi;      ///< valid bounds, inclusive (bool rows: 0, 1)
  std::variant<int OnlineTunerSettings::*, double OnlineTunerSettings::*, bool OnlineTunerSettings::*,
               uint64_t OnlineTunerSettings::*>
      field;
  const char* doc;
};

const std::vector<OnlineSettingSpec>& onlineSettingTable();
/// Row by name, or nullptr.
const OnlineSettingSpec* findOnlineSetting(const std::string& name);
double getOnlineSetting(const OnlineTunerSettings& s, const OnlineSettingSpec& spec);

/// Empty when every row is inside its bounds and min_window, restore_frames <= window and
/// tau_lo < tau_hi, else one message naming the field, its value and the rule
/// ("window = 1: must be in [2, 1000]").
std::string validate(const OnlineTunerSettings& s);

}  // namespace rgbdvo
