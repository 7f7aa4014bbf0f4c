#include "tuner/job_outcome.hpp"

#include <cmath>

namespace rgbdvo {

bool passesApplyRule(const ApplyRule& rule, double fitness, double shortfall, double fitness_before,
                     double shortfall_before) {
  if (!(std::isfinite(fitness) && fitness < fitness_before - rule.min_gain)) return false;
  if (!rule.self_supervised || !std::isfinite(fitness_before)) return true;
  return shortfall <= shortfall_before - rule.min_shortfall_gain;
}

const char* toString(JobOutcome o) {
  switch (o) {
    case JobOutcome::kFailed: return "failed";
    case JobOutcome::kCancelled: return "cancelled";
    case JobOutcome::kDryRun: return "dry run";
    case JobOutcome::kApplied: return "applied";
    case JobOutcome::kAppliedEarly: return "applied early";
    case JobOutcome::kKeptEarly: return "kept early";
    case JobOutcome::kPassed: return "passed";
    case JobOutcome::kNoRecovery: return "no recovery";
    case JobOutcome::kNotBetter: return "not better";
  }
  return "?";
}

JobOutcome decideJobOutcome(const JobOutcomeInputs& in) {
  if (in.cancelled) return JobOutcome::kCancelled;
  const bool better =
      !in.passed && passesApplyRule(in.rule, in.best_fitness, in.best_shortfall, in.fitness_before, in.shortfall_before);
  if (better && !in.apply) return JobOutcome::kDryRun;
  if (better && !in.best_valid) return JobOutcome::kFailed;
  if (better) return in.early_handed && in.early_is_best ? JobOutcome::kAppliedEarly : JobOutcome::kApplied;
  if (in.early_handed) return JobOutcome::kKeptEarly;
  if (in.passed) return JobOutcome::kPassed;
  if (std::isfinite(in.best_fitness) && in.best_fitness < in.fitness_before - in.rule.min_gain)
    return JobOutcome::kNoRecovery;
  return JobOutcome::kNotBetter;
}

bool restoreApplies(double fitness, double shortfall_all, double max_shortfall, bool apply) {
  return std::isfinite(fitness) && shortfall_all <= max_shortfall && apply;
}

}  // namespace rgbdvo
