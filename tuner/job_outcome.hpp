/// What a finished on-line tuning job does with what it found (tuner/online_tuner.hpp): the
/// apply rule and the outcome decision, as pure functions of plain numbers and flags, so that
/// each outcome can be tested without running a job.
#pragma once

namespace rgbdvo {

/// The apply rule of a candidate: its fitness beats the parameters in force by more than
/// `min_gain` and, for the self-supervised fitness (when the parameters in force scored a finite
/// fitness), it lowers the demanding frames' survivor shortfall by at least `min_shortfall_gain`.
struct ApplyRule {
  double min_gain = 0;
  double min_shortfall_gain = 0;
  bool self_supervised = true;
};
bool passesApplyRule(const ApplyRule& rule, double fitness, double shortfall, double fitness_before,
                     double shortfall_before);

/// The outcomes of a tuning job (not a restore check).
enum class JobOutcome {
  kCancelled,     ///< shutdown stopped the job: ABORTED (an early hand-over stays in force)
  kFailed,        ///< the best passes the apply rule but is not a valid parameter set: ABORTED
  kDryRun,        ///< the best passes the apply rule, but `apply` is off: reported, not handed over
  kApplied,       ///< the best passes the apply rule and is handed to the VO at the end
  kAppliedEarly,  ///< the best passes the apply rule and is the one already handed over early
  kKeptEarly,     ///< the best does not pass (or the shortage passed), an early best stays in force
  kPassed,        ///< the shortage passed before anything was handed over: nothing changes
  kNoRecovery,    ///< the best's fitness is lower by min_gain, but its shortfall is no recovery
  kNotBetter,     ///< no candidate beat the parameters in force (or none was scored)
};
const char* toString(JobOutcome o);

/// Plain inputs of the decision, taken when the search has ended.
struct JobOutcomeInputs {
  bool cancelled = false;     ///< the tuner was shut down during the search
  bool passed = false;        ///< the shortage passed (passed_frames rich frames since the trigger)
  bool apply = true;          ///< false: dry run
  bool early_handed = false;  ///< a candidate was handed to the VO during the search
  bool early_is_best = false; ///< that candidate equals the final best on the searched dimensions
  bool best_valid = true;     ///< the final best passes validate(VoParams)
  double best_fitness = 0, best_shortfall = 1;      ///< the final best (fitness +inf: none scored)
  double fitness_before = 0, shortfall_before = 1;  ///< the parameters in force
  ApplyRule rule;
};

/// The outcome, first match wins: cancelled; then, when the shortage has not passed and the best
/// passes the apply rule, dry run / failed (an invalid best) / applied early / applied; else an
/// early best kept, the shortage passed, no recovery (fitness lower by more than min_gain), not
/// better. Any other failure is an exception that ends the job as ABORTED before this decision.
JobOutcome decideJobOutcome(const JobOutcomeInputs& in);

/// A restore check applies the off-line best when it scored a finite fitness, its survivor
/// shortfall over the frames checked is at most `max_shortfall`, and `apply` is on.
bool restoreApplies(double fitness, double shortfall_all, double max_shortfall, bool apply);

}  // namespace rgbdvo
