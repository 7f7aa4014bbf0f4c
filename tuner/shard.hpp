/// Scoring parameter sets on a dataset whose sequences may be spread over several processes.
///
/// A ScoreRequest names parameter sets (SetRef: a candidate's normalised x, or a named set),
/// dataset sequences and VO seeds; its result is one RunScore per (set, sequence, seed), flat
/// in ScoreRequest::index order. LocalScorer scores the sequences this process holds (one pool
/// task per run). DistributedScorer, on the root of a job, broadcasts the request over a
/// Transport, scores its own share, gathers the others' and merges them by index, so that the
/// table (and everything computed from it in a fixed order) is bit-identical to the one a single
/// process holding every sequence produces: each run is deterministic and does not depend on
/// where it ran. serveScores() is the other processes' loop.
///
/// Every random number of the search is drawn on the root (the optimizer); the workers only
/// resolve SetRefs with the same ParamResolver (same base, same box) and run the VO.
/// The wire format is raw native-endian bytes: all processes must share the CPU architecture.
#pragma once

#include "rgbdvo/tuner/dataset.hpp"
#include "rgbdvo/tuner/objective.hpp"
#include "rgbdvo/tuner/optimizer.hpp"
#include "rgbdvo/tuner/search_space.hpp"

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace rgbdvo {

/// Which parameter set a request means.
struct SetRef {
  enum Kind : int32_t { kCandidate = 0, kBase, kManual, kOp1, kOp2 };
  Kind kind = kCandidate;
  std::vector<double> x;  ///< normalised coordinates, for kCandidate
};
const char* toString(SetRef::Kind k);

/// SetRef -> VoParams: kCandidate = space.apply(base, x), kBase = base, the others the paper's sets.
class ParamResolver {
 public:
  ParamResolver(SearchSpace space, VoParams base) : space_(std::move(space)), base_(base) {}
  VoParams resolve(const SetRef& s) const;
  const SearchSpace& space() const { return space_; }
  const VoParams& base() const { return base_; }

 private:
  SearchSpace space_;
  VoParams base_;
};

struct ScoreRequest {
  std::vector<SetRef> sets;
  std::vector<int> sequences;   ///< dataset indices
  std::vector<uint64_t> seeds;  ///< VO seeds (common random numbers)
  double seconds_left = -1;     ///< >= 0: runs not started within this many seconds are skipped
  bool stop = false;            ///< ends serveScores()
  /// Score the error alone: no frame budget (the baselines and the report, which print the
  /// frame time beside the error).
  bool raw = false;

  size_t tasks() const { return sets.size() * sequences.size() * seeds.size(); }
  size_t index(size_t set, size_t seq, size_t seed) const { return (set * sequences.size() + seq) * seeds.size() + seed; }
};
using ScoreTable = std::vector<RunScore>;

/// One (set, sequence) over the request's seeds: the mean in seed order, +inf when any run
/// failed (error = the first failure), evaluated = every run ran, seconds = their sum.
struct SeqValue {
  double value = kInf;
  bool evaluated = false;
  double seconds = 0;
  std::string error;
};
SeqValue seedMean(const ScoreRequest& r, const ScoreTable& t, size_t set, size_t seq);

class ScoreBackend {
 public:
  virtual ~ScoreBackend() = default;
  virtual ScoreTable score(const ScoreRequest& r) = 0;
};

/// Scores the sequences this process holds, one run per pool task.
class LocalScorer : public ScoreBackend {
 public:
  LocalScorer(std::map<int, std::shared_ptr<const SequenceCache>> caches, ParamResolver resolver, ObjectiveOptions opt,
              ThreadPool* pool);
  /// Runs of sequences not held here stay evaluated = false. Never throws for a failing run.
  ScoreTable score(const ScoreRequest& r) override;
  bool holds(int sequence) const { return caches_.count(sequence) > 0; }
  const std::map<int, std::shared_ptr<const SequenceCache>>& caches() const { return caches_; }

 private:
  std::map<int, std::shared_ptr<const SequenceCache>> caches_;
  ParamResolver resolver_;
  ObjectiveOptions opt_;
  ThreadPool* pool_;
};

/// Byte transport between the processes of one job; rank 0 is the root. Collective: every
/// process calls the same operations in the same order.
class Transport {
 public:
  virtual ~Transport() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  /// The root's `bytes` replace `bytes` on every other process.
  virtual void broadcast(std::string& bytes) = 0;
  /// Every process's `bytes`, in rank order, on the root (empty elsewhere).
  virtual std::vector<std::string> gather(const std::string& bytes) = 0;
};

/// On the root: scores over all processes; `owner[i]` is the rank holding sequence i.
class DistributedScorer : public ScoreBackend {
 public:
  DistributedScorer(Transport& t, LocalScorer& local, std::vector<int> owner);
  ~DistributedScorer() override;
  ScoreTable score(const ScoreRequest& r) override;
  /// Ends the workers' serveScores(). Idempotent; also done by the destructor.
  void stop();

 private:
  Transport& t_;
  LocalScorer& local_;
  std::vector<int> owner_;
  bool stopped_ = false;
};

/// On ranks > 0: answers the root's requests until it stops them. `hook(k)` (optional) is called
/// before the k-th request (1-based) is scored.
void serveScores(Transport& t, LocalScorer& local, const std::vector<int>& owner,
                 const std::function<void(int)>& hook = {});

/// Wire format (exposed for tests).
std::string encodeRequest(const ScoreRequest& r);
ScoreRequest decodeRequest(const std::string& bytes);
/// The runs of `t` whose sequence `owner` assigns to `rank`, in index order.
std::string encodeShare(const ScoreRequest& r, const ScoreTable& t, const std::vector<int>& owner, int rank);
/// Writes the runs encoded by encodeShare(r, ., owner, rank) into `t` (sized r.tasks()).
void decodeShare(const std::string& bytes, const ScoreRequest& r, const std::vector<int>& owner, int rank, ScoreTable& t);

/// The optimizers' objective on the dataset: each candidate x becomes SetRef{kCandidate, x},
/// scored on `sequences` (dataset indices) with `seeds`; fitness = aggregate(agg, per-sequence
/// seed means, weights, baselines). Evaluation::parts = the per-sequence means (metres), in
/// the order of `sequences`; seconds = the sum of the runs' times; a candidate is evaluated
/// only when all its runs ran; error = its first failure in sequence, seed order.
class DatasetObjective : public BatchObjective {
 public:
  DatasetObjective(ScoreBackend& backend, std::vector<int> sequences, std::vector<double> weights,
                   std::vector<double> baselines, Aggregate agg, std::vector<uint64_t> seeds);
  std::vector<Evaluation> evaluate(const std::vector<Eigen::VectorXd>& xs, const Deadline& deadline) override;

 private:
  ScoreBackend& backend_;
  std::vector<int> sequences_;
  std::vector<double> weights_, baselines_;
  Aggregate agg_;
  std::vector<uint64_t> seeds_;
};

}  // namespace rgbdvo
