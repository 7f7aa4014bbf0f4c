#include "tuner/shard.hpp"

#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace rgbdvo {

namespace {

class Writer {
 public:
  template <class T>
  void pod(T v) {
    buf_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void str(const std::string& s) {
    pod<uint64_t>(s.size());
    buf_.append(s);
  }
  std::string take() { return std::move(buf_); }

 private:
  std::string buf_;
};

class Reader {
 public:
  explicit Reader(const std::string& b) : b_(b) {}
  template <class T>
  T pod() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string str() {
    const uint64_t n = pod<uint64_t>();
    need(n);
    std::string s = b_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  void end() const {
    if (pos_ != b_.size()) throw std::runtime_error("score message: " + std::to_string(b_.size() - pos_) + " bytes left over");
  }

 private:
  void need(uint64_t n) const {
    if (n > b_.size() - pos_)
      throw std::runtime_error("score message truncated (" + std::to_string(b_.size()) + " bytes)");
  }
  const std::string& b_;
  size_t pos_ = 0;
};

}  // namespace

const char* toString(SetRef::Kind k) {
  switch (k) {
    case SetRef::kCandidate: return "candidate";
    case SetRef::kBase: return "base";
    case SetRef::kManual: return "manual";
    case SetRef::kOp1: return "op1";
    case SetRef::kOp2: return "op2";
  }
  return "?";
}

VoParams ParamResolver::resolve(const SetRef& s) const {
  switch (s.kind) {
    case SetRef::kCandidate: {
      if (static_cast<int>(s.x.size()) != space_.dims())
        throw std::invalid_argument("candidate has " + std::to_string(s.x.size()) + " coordinates, the box " +
                                    std::to_string(space_.dims()));
      return space_.apply(base_, Eigen::Map<const Eigen::VectorXd>(s.x.data(), static_cast<Eigen::Index>(s.x.size())));
    }
    case SetRef::kBase: return base_;
    case SetRef::kManual:
    case SetRef::kOp1:
    case SetRef::kOp2: return namedParams(toString(s.kind));
  }
  throw std::invalid_argument("parameter set kind " + std::to_string(static_cast<int>(s.kind)) + ": unknown");
}

SeqValue seedMean(const ScoreRequest& r, const ScoreTable& t, size_t set, size_t seq) {
  SeqValue v;
  v.evaluated = true;
  double sum = 0;
  bool failed = false;
  for (size_t s = 0; s < r.seeds.size(); ++s) {
    const RunScore& x = t[r.index(set, seq, s)];
    v.seconds += x.seconds;
    if (!x.evaluated) {
      v.evaluated = false;
      continue;
    }
    if (!std::isfinite(x.value)) {
      failed = true;
      if (v.error.empty()) v.error = x.error;
    }
    sum += x.value;
  }
  v.value = (failed || !v.evaluated) ? kInf : sum / static_cast<double>(r.seeds.size());
  return v;
}

LocalScorer::LocalScorer(std::map<int, std::shared_ptr<const SequenceCache>> caches, ParamResolver resolver,
                         ObjectiveOptions opt, ThreadPool* pool)
    : caches_(std::move(caches)), resolver_(std::move(resolver)), opt_(std::move(opt)), pool_(pool) {
  for (const auto& [i, c] : caches_)
    if (c->sequence().gt.empty())
      throw std::invalid_argument("sequence " + c->sequence().dir + ": no ground truth (groundtruth.txt)");
}

ScoreTable LocalScorer::score(const ScoreRequest& r) {
  ScoreTable out(r.tasks());
  std::optional<std::chrono::steady_clock::time_point> deadline;
  if (r.seconds_left >= 0)
    deadline = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                      std::chrono::duration<double>(r.seconds_left));
  std::vector<VoParams> params;
  std::vector<std::string> bad;  // a set that cannot be resolved fails all its runs
  for (const auto& s : r.sets) {
    try {
      params.push_back(resolver_.resolve(s));
      bad.emplace_back();
    } catch (const std::exception& e) {
      params.push_back(resolver_.base());
      bad.emplace_back(e.what());
    }
  }
  ObjectiveOptions raw_opt = opt_;
  raw_opt.budget.mode = BudgetMode::kPenalty;
  raw_opt.budget.penalty_weight = 0;
  const ObjectiveOptions* opt = r.raw ? &raw_opt : &opt_;
  TaskGroup group(pool_);
  for (size_t set = 0; set < r.sets.size(); ++set)
    for (size_t q = 0; q < r.sequences.size(); ++q) {
      auto it = caches_.find(r.sequences[q]);
      if (it == caches_.end()) continue;
      const SequenceCache* cache = it->second.get();
      for (size_t s = 0; s < r.seeds.size(); ++s) {
        RunScore* slot = &out[r.index(set, q, s)];
        const VoParams* p = &params[set];
        const std::string* why = &bad[set];
        const uint64_t seed = r.seeds[s];
        group.run([opt, deadline, slot, p, why, cache, seed] {
          if (deadline && std::chrono::steady_clock::now() >= *deadline) return;  // skipped
          if (!why->empty()) {
            slot->evaluated = true;
            slot->error = cache->sequence().name + ": " + *why;
            return;
          }
          *slot = scoreRun(*cache, *p, seed, *opt);
        });
      }
    }
  group.wait();
  return out;
}

std::string encodeRequest(const ScoreRequest& r) {
  Writer w;
  w.pod<uint8_t>((r.stop ? 1 : 0) | (r.raw ? 2 : 0));
  w.pod<double>(r.seconds_left);
  w.pod<uint64_t>(r.sets.size());
  for (const auto& s : r.sets) {
    w.pod<int32_t>(s.kind);
    w.pod<uint64_t>(s.x.size());
    for (double v : s.x) w.pod<double>(v);
  }
  w.pod<uint64_t>(r.sequences.size());
  for (int q : r.sequences) w.pod<int32_t>(q);
  w.pod<uint64_t>(r.seeds.size());
  for (uint64_t s : r.seeds) w.pod<uint64_t>(s);
  return w.take();
}

ScoreRequest decodeRequest(const std::string& bytes) {
  Reader rd(bytes);
  ScoreRequest r;
  const uint8_t flags = rd.pod<uint8_t>();
  r.stop = flags & 1;
  r.raw = flags & 2;
  r.seconds_left = rd.pod<double>();
  r.sets.resize(rd.pod<uint64_t>());
  for (auto& s : r.sets) {
    s.kind = static_cast<SetRef::Kind>(rd.pod<int32_t>());
    s.x.resize(rd.pod<uint64_t>());
    for (double& v : s.x) v = rd.pod<double>();
  }
  r.sequences.resize(rd.pod<uint64_t>());
  for (int& q : r.sequences) q = rd.pod<int32_t>();
  r.seeds.resize(rd.pod<uint64_t>());
  for (uint64_t& s : r.seeds) s = rd.pod<uint64_t>();
  rd.end();
  return r;
}

namespace {
template <class Fn>
void forShare(const ScoreRequest& r, const std::vector<int>& owner, int rank, Fn fn) {
  for (size_t set = 0; set < r.sets.size(); ++set)
    for (size_t q = 0; q < r.sequences.size(); ++q) {
      const int seq = r.sequences[q];
      if (seq < 0 || seq >= static_cast<int>(owner.size()))
        throw std::invalid_argument("score request: sequence " + std::to_string(seq) + " is not in the dataset");
      if (owner[seq] != rank) continue;
      for (size_t s = 0; s < r.seeds.size(); ++s) fn(r.index(set, q, s));
    }
}
}  // namespace

std::string encodeShare(const ScoreRequest& r, const ScoreTable& t, const std::vector<int>& owner, int rank) {
  Writer w;
  forShare(r, owner, rank, [&](size_t i) {
    const RunScore& x = t[i];
    w.pod<double>(x.value);
    w.pod<double>(x.seconds);
    w.pod<int32_t>(x.tracked);
    w.pod<int32_t>(x.failed);
    w.pod<double>(x.error_m);
    w.pod<double>(x.frame_ms);
    w.pod<uint8_t>((x.evaluated ? 1 : 0) | (x.cached ? 2 : 0));
    w.str(x.error);
  });
  return w.take();
}

void decodeShare(const std::string& bytes, const ScoreRequest& r, const std::vector<int>& owner, int rank, ScoreTable& t) {
  Reader rd(bytes);
  forShare(r, owner, rank, [&](size_t i) {
    RunScore& x = t.at(i);
    x.value = rd.pod<double>();
    x.seconds = rd.pod<double>();
    x.tracked = rd.pod<int32_t>();
    x.failed = rd.pod<int32_t>();
    x.error_m = rd.pod<double>();
    x.frame_ms = rd.pod<double>();
    const uint8_t f = rd.pod<uint8_t>();
    x.evaluated = f & 1;
    x.cached = f & 2;
    x.error = rd.str();
  });
  rd.end();
}

DistributedScorer::DistributedScorer(Transport& t, LocalScorer& local, std::vector<int> owner)
    : t_(t), local_(local), owner_(std::move(owner)) {
  if (t_.rank() != 0) throw std::logic_error("DistributedScorer runs on rank 0");
}

DistributedScorer::~DistributedScorer() {
  try {
    stop();
  } catch (...) {
  }
}

ScoreTable DistributedScorer::score(const ScoreRequest& r) {
  if (stopped_) throw std::logic_error("DistributedScorer: score() after stop()");
  std::string msg = encodeRequest(r);
  t_.broadcast(msg);
  ScoreTable table = local_.score(r);
  const std::vector<std::string> shares = t_.gather(std::string());
  for (int rank = 1; rank < static_cast<int>(shares.size()); ++rank) decodeShare(shares[rank], r, owner_, rank, table);
  return table;
}

void DistributedScorer::stop() {
  if (stopped_) return;
  stopped_ = true;
  ScoreRequest r;
  r.stop = true;
  std::string msg = encodeRequest(r);
  t_.broadcast(msg);
}

void serveScores(Transport& t, LocalScorer& local, const std::vector<int>& owner, const std::function<void(int)>& hook) {
  for (int k = 1;; ++k) {
    std::string msg;
    t.broadcast(msg);
    const ScoreRequest r = decodeRequest(msg);
    if (r.stop) return;
    if (hook) hook(k);
    const ScoreTable table = local.score(r);
    t.gather(encodeShare(r, table, owner, t.rank()));
  }
}

DatasetObjective::DatasetObjective(ScoreBackend& backend, std::vector<int> sequences, std::vector<double> weights,
                                   std::vector<double> baselines, Aggregate agg, std::vector<uint64_t> seeds)
    : backend_(backend),
      sequences_(std::move(sequences)),
      weights_(std::move(weights)),
      baselines_(std::move(baselines)),
      agg_(agg),
      seeds_(std::move(seeds)) {
  if (sequences_.empty()) throw std::invalid_argument("dataset objective: no sequences to search on");
  if (seeds_.empty()) throw std::invalid_argument("dataset objective: no VO seeds");
  if (weights_.size() != sequences_.size()) throw std::invalid_argument("dataset objective: one weight per sequence");
  if (needsBaseline(agg_) && baselines_.size() != sequences_.size())
    throw std::invalid_argument("dataset objective: one baseline per sequence");
}

std::vector<Evaluation> DatasetObjective::evaluate(const std::vector<Eigen::VectorXd>& xs, const Deadline& deadline) {
  std::vector<Evaluation> out(xs.size());
  if (xs.empty()) return out;
  ScoreRequest r;
  for (const auto& x : xs) r.sets.push_back({SetRef::kCandidate, std::vector<double>(x.data(), x.data() + x.size())});
  r.sequences = sequences_;
  r.seeds = seeds_;
  if (deadline.at)
    r.seconds_left = std::max(0.0, std::chrono::duration<double>(*deadline.at - std::chrono::steady_clock::now()).count());
  const ScoreTable t = backend_.score(r);
  for (size_t c = 0; c < xs.size(); ++c) {
    Evaluation& e = out[c];
    e.x = xs[c];
    e.evaluated = true;
    std::vector<double> values;
    for (size_t q = 0; q < sequences_.size(); ++q) {
      const SeqValue v = seedMean(r, t, c, q);
      e.seconds += v.seconds;
      if (!v.evaluated) e.evaluated = false;
      if (e.error.empty()) e.error = v.error;
      values.push_back(v.value);
    }
    if (!e.evaluated) {
      e.fitness = kInf;
      e.error.clear();
      continue;
    }
    e.parts = values;
    e.fitness = aggregate(agg_, values, weights_, baselines_);
    if (!std::isfinite(e.fitness) && e.error.empty()) e.error = "fitness not finite";
    if (std::isfinite(e.fitness)) e.error.clear();
  }
  return out;
}

}  // namespace rgbdvo
