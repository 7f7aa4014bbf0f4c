/// evaluations.csv as the journal of a tuning run, and the replay that makes a resumed run end
/// exactly where the uninterrupted one would.
///
/// One row per candidate: iteration, particle, theta in parameter units (9 digits, for people),
/// x0..x{n-1} normalised and the fitness and parts with 17 significant digits (exact round trip
/// of a double), seconds, evaluated, error. Rows are appended and flushed after every iteration.
///
/// Resume. Every random number of a search is drawn from its seed, and the objective is a
/// deterministic function of x; so a resumed run repeats the same proposals, and ReplayObjective
/// answers each candidate whose exact x the journal holds with the journal's result instead of
/// evaluating it. The run therefore reproduces the uninterrupted one bit for bit (fitness,
/// trajectory of the swarm, best), whatever point it was killed at: a row cut short by the kill
/// (no final newline, wrong field count, unparsable number) is dropped and evaluated again.
#pragma once

#include "rgbdvo/tuner/optimizer.hpp"
#include "rgbdvo/tuner/search_space.hpp"

#include <map>
#include <string>
#include <vector>

namespace rgbdvo {

/// Header line (no newline): iteration,particle,<theta>,x0..,fitness,<parts>,seconds,evaluated,error.
std::string journalHeader(const SearchSpace& space, const std::vector<std::string>& part_names);
/// One row (no newline); parts missing from `e` (a skipped candidate) are written as inf.
std::string journalRow(const Evaluation& e, const SearchSpace& space, int n_parts);

struct JournalRead {
  std::vector<Evaluation> rows;  ///< evaluated rows, in file order
  int dropped = 0;               ///< incomplete or malformed lines
  int skipped = 0;               ///< complete rows of candidates that were not evaluated
};
/// Reads a journal written with the same header. A missing file gives no rows. Throws
/// std::runtime_error when the header differs (another box or other sequences).
JournalRead readJournal(const std::string& path, const SearchSpace& space, const std::vector<std::string>& part_names);

/// Answers candidates the journal knows (exact x) from it and passes the others, as one batch,
/// to `inner`. Known results count as evaluated (evaluated = true), with their stored seconds.
class ReplayObjective : public BatchObjective {
 public:
  ReplayObjective(BatchObjective& inner, const std::vector<Evaluation>& known);
  std::vector<Evaluation> evaluate(const std::vector<Eigen::VectorXd>& xs, const Deadline& deadline) override;
  int replayed() const { return replayed_; }
  int known() const { return static_cast<int>(known_.size()); }

 private:
  BatchObjective& inner_;
  std::map<std::vector<double>, Evaluation> known_;
  int replayed_ = 0;
};

}  // namespace rgbdvo
