#include "config/online_settings.hpp"

#include "core/params.hpp"

#include <sstream>

namespace rgbdvo {

const std::vector<OnlineSettingSpec>& onlineSettingTable() {
  using S = OnlineTunerSettings;
  static const double tau_lo = findParam("tau_a")->lo, tau_hi = findParam("tau_a")->hi;
  static const std::vector<OnlineSettingSpec> k{
      {"trigger_survivors", "", 1, 100000, &S::trigger_survivors, "launch a job when fewer keypoints survive both RANSAC loops"},
      {"window", "frames", 2, 1000, &S::window, "recent frames a job evaluates on (those the VO detected)"},
      {"min_window", "frames", 2, 1000, &S::min_window, "a job needs this many detected frames in the window (at most window; default min(4, window))"},
      {"budget_ms", "ms", 1, 600000, &S::budget_ms, "a job's time budget; the best found by then is applied"},
      {"cooldown_s", "s", 0, 3600, &S::cooldown_s, "no new job until this long (stream time) after the last one ended"},
      {"threads", "", 1, 64, &S::threads, "tuner workers scoring candidates (1 = inline on the job thread)"},
      {"particles", "", 1, 1000, &S::particles, "PSO particles"},
      {"iterations", "", 0, 1000, &S::iterations, "PSO iterations after the initial swarm"},
      {"stall_iterations", "", 0, 1000, &S::stall_iterations, "stop after this many iterations without improvement (0 = never)"},
      {"tau_lo", "", tau_lo, tau_hi, &S::tau_lo, "tau_A search box, bottom; also the live VO's detection floor (below tau_hi)"},
      {"tau_hi", "", tau_lo, tau_hi, &S::tau_hi, "tau_A search box, top"},
      {"knob_lo", "", 0, 8, &S::knob_lo, "second knob's box, bottom (0 with knob_hi 0 = the knob's default box)"},
      {"knob_hi", "", 0, 8, &S::knob_hi, "second knob's box, top"},
      {"tune_ransac", "", 0, 1, &S::tune_ransac, "also search d_e1_m, gamma_o1, d_e2_m, gamma_o2"},
      {"max_previous_bests", "", 0, 1000, &S::max_previous_bests, "seeds from earlier jobs (paper: 11), at most particles - 1"},
      {"min_gain", "", 0, 1000, &S::min_gain, "apply only when the best's fitness is lower by more than this"},
      {"min_shortfall_gain", "ratio", 0, 1, &S::min_shortfall_gain, "self fitness: apply only when the demanding frames' shortfall drops by this much"},
      {"seed", "", 0, 1.8e19, &S::seed, "PSO seed of job k is seed + k"},
      {"nice", "", -20, 19, &S::nice, "niceness of the tuner threads (Linux; 0 = unchanged; the VO thread wins a shared core)"},
      {"swap_reserve_ms", "ms", -1, 600000, &S::swap_reserve_ms, "time kept for the swap at the end of the budget (< 0: p90 of recent frame times)"},
      {"prewarm_tables", "", 0, 1, &S::prewarm_tables, "build consecutive frames' distance tables between jobs"},
      {"apply", "", 0, 1, &S::apply, "false = dry run: jobs run and report, nothing is handed to the VO"},
      {"trim_heap", "", 0, 1, &S::trim_heap, "after each job, return the allocator's free pages to the system (malloc_trim)"},
      {"apply_early", "", 0, 1, &S::apply_early, "hand the first improving best to the VO at once, then refine it"},
      {"restore", "", 0, 1, &S::restore, "check the off-line parameters again when the scene is rich"},
      {"restore_survivors", "", 0, 100000, &S::restore_survivors, "a rich frame for the restore check has at least this many survivors"},
      {"restore_frames", "frames", 2, 1000, &S::restore_frames, "rich frames in a row that launch a restore check (at most window; default min(4, window))"},
      {"restore_max_shortfall", "ratio", 0, 1, &S::restore_max_shortfall, "the off-line parameters are restored when their shortfall is at most this"},
      {"passed_frames", "frames", 0, 1000, &S::passed_frames, "a job ends, applying nothing, once this many frames in a row kept trigger_survivors (0 = never)"},
  };
  return k;
}

const OnlineSettingSpec* findOnlineSetting(const std::string& name) {
  for (const auto& s : onlineSettingTable())
    if (name == s.name) return &s;
  return nullptr;
}

double getOnlineSetting(const OnlineTunerSettings& s, const OnlineSettingSpec& spec) {
  return std::visit([&](auto m) { return static_cast<double>(s.*m); }, spec.field);
}

std::string validate(const OnlineTunerSettings& s) {
  std::ostringstream os;
  for (const auto& spec : onlineSettingTable()) {
    const double v = getOnlineSetting(s, spec);
    if (!(v >= spec.lo && v <= spec.hi)) {
      os << spec.name << " = " << v << ": must be in [" << spec.lo << ", " << spec.hi << "]";
      return os.str();
    }
  }
  if (s.min_window > s.window) os << "min_window = " << s.min_window << ": must be in [2, window = " << s.window << "]";
  else if (s.restore_frames > s.window)
    os << "restore_frames = " << s.restore_frames << ": must be in [2, window = " << s.window << "]";
  else if (!(s.tau_lo < s.tau_hi)) os << "tau box [" << s.tau_lo << ", " << s.tau_hi << "]: must satisfy tau_lo < tau_hi";
  return os.str();
}

}  // namespace rgbdvo
