// The on-line tuner's outcome decision (tuner/job_outcome.hpp): every outcome from plain inputs.
#include <catch2/catch.hpp>

#include "tuner/job_outcome.hpp"

#include <limits>

using namespace rgbdvo;

namespace {

const double kInfinity = std::numeric_limits<double>::infinity();

// A finished search whose best beats the parameters in force on fitness and shortfall.
JobOutcomeInputs improving() {
  JobOutcomeInputs in;
  in.best_fitness = 1.0;
  in.best_shortfall = 0.5;
  in.fitness_before = 2.0;
  in.shortfall_before = 0.9;
  in.rule.min_gain = 0.1;
  in.rule.min_shortfall_gain = 0.02;
  return in;
}

}  // namespace

TEST_CASE("The apply rule: fitness lower by more than min_gain, and for the self-supervised fitness a shortfall recovery", "[online][outcome]") {
  ApplyRule r;
  r.min_gain = 0.1;
  r.min_shortfall_gain = 0.02;
  CHECK(passesApplyRule(r, 1.0, 0.5, 2.0, 0.9));
  CHECK_FALSE(passesApplyRule(r, 1.95, 0.5, 2.0, 0.9));    // gain 0.05 <= min_gain
  CHECK_FALSE(passesApplyRule(r, kInfinity, 0.5, 2.0, 0.9));
  CHECK_FALSE(passesApplyRule(r, 1.0, 0.89, 2.0, 0.9));    // shortfall down by 0.01 < 0.02
  CHECK(passesApplyRule(r, 1.0, 0.88, 2.0, 0.9));          // down by exactly 0.02
  CHECK(passesApplyRule(r, 1.0, 0.95, kInfinity, 0.9));    // nothing scored before: fitness alone
  r.self_supervised = false;
  CHECK(passesApplyRule(r, 1.0, 0.95, 2.0, 0.9));          // RPE fitness: no shortfall rule
}

TEST_CASE("Each outcome of a finished tuning job follows from its inputs", "[online][outcome]") {
  JobOutcomeInputs in = improving();
  CHECK(decideJobOutcome(in) == JobOutcome::kApplied);

  SECTION("cancelled comes first") {
    in.cancelled = true;
    CHECK(decideJobOutcome(in) == JobOutcome::kCancelled);
    in.best_valid = false;
    CHECK(decideJobOutcome(in) == JobOutcome::kCancelled);
  }
  SECTION("failed: the best to apply is not a valid parameter set") {
    in.best_valid = false;
    CHECK(decideJobOutcome(in) == JobOutcome::kFailed);
    in.apply = false;  // a dry run hands nothing over, so nothing to validate
    CHECK(decideJobOutcome(in) == JobOutcome::kDryRun);
    in = improving();
    in.best_valid = false;
    in.best_fitness = 1.95;  // not better: an invalid best is not applied anyway
    CHECK(decideJobOutcome(in) == JobOutcome::kNotBetter);
  }
  SECTION("dry run: the best passes, nothing is handed over") {
    in.apply = false;
    CHECK(decideJobOutcome(in) == JobOutcome::kDryRun);
  }
  SECTION("an early hand-over that is the final best, or is followed by another") {
    in.early_handed = true;
    in.early_is_best = true;
    CHECK(decideJobOutcome(in) == JobOutcome::kAppliedEarly);
    in.early_is_best = false;
    CHECK(decideJobOutcome(in) == JobOutcome::kApplied);
  }
  SECTION("an early best stays when the final one does not pass, or the shortage passed") {
    in.early_handed = true;
    in.best_shortfall = 0.9;  // no recovery
    CHECK(decideJobOutcome(in) == JobOutcome::kKeptEarly);
    in = improving();
    in.early_handed = true;
    in.passed = true;
    CHECK(decideJobOutcome(in) == JobOutcome::kKeptEarly);
  }
  SECTION("the shortage passed before anything was handed over") {
    in.passed = true;
    CHECK(decideJobOutcome(in) == JobOutcome::kPassed);
  }
  SECTION("a lower fitness without a shortfall recovery is rejected") {
    in.best_shortfall = 0.9;
    CHECK(decideJobOutcome(in) == JobOutcome::kNoRecovery);
    in.rule.self_supervised = false;  // the RPE fitness has no shortfall rule
    CHECK(decideJobOutcome(in) == JobOutcome::kApplied);
  }
  SECTION("not better: no gain beyond min_gain, or nothing scored") {
    in.best_fitness = 1.95;
    CHECK(decideJobOutcome(in) == JobOutcome::kNotBetter);
    in.best_fitness = kInfinity;
    CHECK(decideJobOutcome(in) == JobOutcome::kNotBetter);
    in.fitness_before = kInfinity;
    CHECK(decideJobOutcome(in) == JobOutcome::kNotBetter);
  }
}

TEST_CASE("A restore check applies the off-line best only when it scored, falls short by at most the bound, and apply is on", "[online][outcome]") {
  CHECK(restoreApplies(0.5, 0.05, 0.05, true));
  CHECK_FALSE(restoreApplies(0.5, 0.06, 0.05, true));
  CHECK_FALSE(restoreApplies(kInfinity, 0.0, 0.05, true));
  CHECK_FALSE(restoreApplies(0.5, 0.0, 0.05, false));
}
