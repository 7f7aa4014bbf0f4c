#include "tuner/tuning_run.hpp"

#include "core/text.hpp"
#include "tuner/cluster/cluster.hpp"
#include "tuner/frame_model.hpp"
#include "tuner/journal.hpp"
#include "tuner/shard.hpp"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <set>
#include <sstream>
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

namespace rgbdvo {

namespace fs = std::filesystem;

namespace {

std::string fmt(double v, int prec = 6) {
  std::ostringstream os;
  os << std::setprecision(prec) << v;
  return os.str();
}

std::string exact(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// `error`: why no run was scored, printed instead of the figures when none was.
std::string spreadLine(const std::string& name, const Spread& s, const std::string& error = {}) {
  std::ostringstream os;
  os << std::left << std::setw(8) << name << std::right;
  if (s.n == 0 && !error.empty()) {
    os << "  not scored: " << error;
    return os.str();
  }
  os << std::fixed << std::setprecision(4) << "  mean " << s.mean
     << "  sd " << s.sd << "  min " << s.min << "  max " << s.max << "  (n " << s.n;
  if (s.failed) os << ", failed " << s.failed;
  os << ")";
  return os.str();
}

std::string sanitize(const std::string& s) {
  std::string o;
  for (char c : s) o += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return o;
}

std::string entryName(const DatasetEntry& e) {
  if (e.spec.rfind("synth:", 0) == 0) return e.spec;
  std::string n = fs::path(e.spec).filename().string();
  return n.empty() ? fs::path(e.spec).parent_path().filename().string() : n;
}

// A whole text file, every line written and checked, then renamed into place.
void writeFileAtomic(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  {
    CheckedLineWriter w(tmp.string(), "tuning output");
    std::istringstream is(text);
    for (std::string line; std::getline(is, line);) w.writeLine(line);
    w.close();
  }
  fs::rename(tmp, p);
}

std::string readWholeFile(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

std::string tuningFingerprint(const TuningSetup& s) {
  const SearchSpace& space = *s.space;
  std::ostringstream os;
  os << "objective " << toString(s.oo.metric) << " rpe_frames " << s.oo.rpe_delta_frames << " rpe_s "
     << exact(s.oo.rpe_delta_s) << " max_dt " << exact(s.oo.max_dt_s) << " cache " << s.oo.use_cache << "\n";
  // The frame costs the budget is applied with are in frame_costs.txt (measured once, reused on resume).
  if (s.oo.budget.enabled)
    os << "frame_budget_ms " << exact(s.oo.budget.budget_ms) << " mode " << toString(s.oo.budget.mode) << "\n";
  os << "aggregate " << toString(s.agg) << "\nvo_seeds";
  for (auto v : s.oo.vo_seeds) os << " " << v;
  os << "\nbox " << s.strategy;
  for (const auto& d : space.dimensions()) os << " " << d.spec->name << "=[" << exact(d.lo) << "," << exact(d.hi) << "]";
  os << "\ncamera " << s.so.camera_preset << s.so.camera_file << "\nbase";
  for (const auto& p : paramTable()) os << " " << p.name << "=" << exact(getParam(s.base, p));
  os << "\n";
  for (int i : s.search)
    os << "sequence " << s.entries[i].spec << " weight " << exact(s.entries[i].weight) << " frames " << s.entries[i].max_frames << "\n";
  return os.str();
}

// ------------------------------------------------------------------------------ test seam

void TuningFault::atRequest(int k) const {
  if (kill_before_request > 0 && k == kill_before_request) std::raise(SIGKILL);
}

TuningFault tuningFaultFromEnvironment(int rank) {
  TuningFault f;
  const char* e = std::getenv("RGBDVO_TUNE_DIE");
  if (!e) return f;
  int r = -1, k = 0;
  if (std::sscanf(e, "%d:%d", &r, &k) != 2 || r != rank) return f;
  f.kill_before_request = k;
  return f;
}

// The root's backend with the test seam in front.
class TuningRun::HookedBackend : public ScoreBackend {
 public:
  HookedBackend(ScoreBackend& inner, TuningFault fault) : inner_(inner), fault_(fault) {}
  ScoreTable score(const ScoreRequest& r) override {
    fault_.atRequest(++calls_);
    return inner_.score(r);
  }

 private:
  ScoreBackend& inner_;
  TuningFault fault_;
  int calls_ = 0;
};

// ------------------------------------------------------------------------------ folder lock

// One `tune` per output folder: OUT/.lock held with flock(2) for the life of the run, with the
// holder's pid written in it. The kernel releases the lock when the holder exits (however it
// ends), so a lock file left by a dead process is simply taken over. A usage error when held.
class TuningRun::FolderLock {
 public:
  explicit FolderLock(const fs::path& dir) {
    const fs::path p = dir / ".lock";
    fd_ = ::open(p.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw std::runtime_error("tuning folder lock " + p.string() + ": cannot open: " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      char buf[32] = {0};
      const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
      ::close(fd_);
      fd_ = -1;
      if (err != EWOULDBLOCK)
        throw std::runtime_error("tuning folder lock " + p.string() + ": flock failed: " + std::strerror(err));
      std::string pid = n > 0 ? std::string(buf, static_cast<size_t>(n)) : "";
      while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
      throw TuningUsageError("--out " + dir.string() + ": the folder is in use by another rgbdvo tune (pid " +
                             (pid.empty() ? std::string("unknown") : pid) + ", lock " + p.string() +
                             "); wait for it to end or choose another --out");
    }
    const std::string me = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
      // The lock itself holds; only the pid shown to a second run is missing.
    }
  }
  ~FolderLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

// ------------------------------------------------------------------------------ TuningRun

TuningRun::TuningRun(TuningSetup setup, cluster::Job* job, TuningFault fault,
                     std::function<void(const std::string&)> on_outputs_owned)
    : s_(std::move(setup)), job_(job), fault_(fault), on_outputs_owned_(std::move(on_outputs_owned)) {
  rank_ = job_ ? job_->rank() : 0;
  ranks_ = job_ ? job_->size() : 1;
  root_ = rank_ == 0;
  who_ = job_ ? "rgbdvo tune [rank " + std::to_string(rank_) + "/" + std::to_string(ranks_) + " on " + job_->host() + "]"
              : "rgbdvo tune";
}

TuningRun::~TuningRun() = default;

int TuningRun::fail(const std::string& msg) {
  std::cerr << who_ << ": error: " << msg << "\n";
  if (job_) job_->abort(1);
  return 1;
}

template <class Step>
int TuningRun::guarded(Step&& step) {
  try {
    step();
  } catch (const TuningUsageError& e) {
    if (!job_) throw;
    std::cerr << who_ << ": " << e.what() << "\n";
    job_->abort(2);
  } catch (const std::exception& e) {
    if (!job_) throw;
    return fail(e.what());
  }
  return 0;
}

int TuningRun::run() {
  // The output folder is locked before any work (a second run on it refuses at once).
  if (root_)
    if (const int rc = guarded([&] { lockOutput(); })) return rc;
  chooseImages();
  cv::setNumThreads(1);  // parallelism comes from the pool; nested OpenCV threads would oversubscribe
  pool_ = std::make_unique<ThreadPool>(s_.threads, 2 * s_.threads);
  t_start_ = std::chrono::steady_clock::now();
  std::vector<int> cost;
  for (const auto& e : s_.entries) cost.push_back(estimateFrames(e));
  owner_ = shardByCost(cost, ranks_);
  if (const int rc = guarded([&] { loadSequences(); })) return rc;
  oo_ = s_.oo;
  if (oo_.budget.enabled || replay_)
    if (const int rc = guarded([&] { modelFrameCosts(); })) return rc;
  local_ = std::make_unique<LocalScorer>(caches_, ParamResolver(*s_.space, s_.base), oo_, pool_.get());
  if (!root_) return serve();

  return guarded([&] {
    try {
      if (job_) dist_ = std::make_unique<DistributedScorer>(*job_, *local_, owner_);
      ScoreBackend& inner = dist_ ? static_cast<ScoreBackend&>(*dist_) : static_cast<ScoreBackend&>(*local_);
      backend_ = std::make_unique<HookedBackend>(inner, fault_);
      ownOutputs();
      scoreBaselines();
      const std::vector<Evaluation> known = readJournal();
      int replayed = 0;
      const OptimResult r = search(known, &replayed);
      report(r, replayed);
    } catch (...) {
      // As the scorer would on leaving its scope: the other ranks are stopped before the error ends the job.
      backend_.reset();
      dist_.reset();
      throw;
    }
  });
}

void TuningRun::lockOutput() {
  fs::create_directories(s_.out);
  lock_ = std::make_unique<FolderLock>(s_.out);
}

// A box the cache cannot serve (a dimension that changes detection) needs the images for full
// re-runs of every candidate.
// The keyframe method replays every candidate from the frames in memory (bit-identical to a
// plain run): no floor detection, images kept. The paper's method uses the feature cache.
void TuningRun::chooseImages() {
  const SearchSpace& space = *s_.space;
  replay_ = s_.base.vo_method() == VoMethod::kKeyframe;
  keep_images_ = !s_.oo.use_cache || replay_ || s_.budget_given;
  for (int d = 0; d < space.dims() && !replay_; ++d)
    for (double x : {0.0, 1.0}) {
      VoParams p = s_.base;
      setParam(p, *space.dimensions()[d].spec, space.toValue(d, x));
      std::string why;
      if (!cacheServes(s_.base, s_.tau_lo, p, &why) && !keep_images_) {
        keep_images_ = true;
        if (rank_ == 0 && !s_.quiet)
          std::cerr << "rgbdvo tune: the box includes " << space.dimensions()[d].spec->name
                    << ", which the feature cache cannot serve (" << why << "): such candidates are full re-runs (slow)\n";
      }
    }
}

// Every process loads and caches its own sequences, once.
void TuningRun::loadSequences() {
  std::string info;
  for (size_t i = 0; i < s_.entries.size(); ++i) {
    if (owner_[i] != rank_) continue;
    const LoadedSequence ls = loadEntry(s_.entries[i], s_.so, s_.base, s_.tau_lo, pool_.get(), keep_images_, !replay_);
    if (ls.cache->sequence().gt.empty()) throw std::runtime_error("sequence " + s_.entries[i].spec + ": no groundtruth.txt");
    const auto st = ls.cache->stats();
    std::ostringstream os;
    os << who_ << ": " << entryName(s_.entries[i]) << (s_.entries[i].holdout ? " (holdout)" : "") << ": ";
    if (replay_)
      os << ls.cache->frames() << " frames in memory (every candidate is a plain run replayed from them); load "
         << fmt(ls.build_s, 3) << " s\n";
    else
      os << ls.cache->frames() << " frames, " << st.keypoints_total << " keypoints at tau_A " << s_.tau_lo
         << "; load + detection " << fmt(ls.build_s, 3) << " s, tables " << fmt(ls.tables_s, 3) << " s, "
         << fmt(st.bytes / 1e6, 3) << " MB\n";
    info += os.str();
    caches_[static_cast<int>(i)] = ls.cache;
  }
  const std::vector<std::string> infos = job_ ? job_->gather(info) : std::vector<std::string>{info};
  if (root_ && !s_.quiet)
    for (const auto& t : infos) std::cerr << t;
}

// The frame-time model's costs: measured once (on this process's first sequence) and kept in
// OUT/frame_costs.txt, which --resume reads back so that a resumed search scores as the first.
void TuningRun::modelFrameCosts() {
  const fs::path cf = s_.out / "frame_costs.txt";
  if (s_.resume && fs::exists(cf)) {
    oo_.budget.costs = parseFrameCosts(readWholeFile(cf), cf.string());
  } else {
    for (const auto& [i, c] : caches_)
      if (c->sequence().images && !s_.entries[i].holdout) {
        oo_.budget.costs = measureFrameCosts(c->sequence(), s_.base);
        break;
      }
  }
  costs_text_ = formatFrameCosts(oo_.budget.costs);
  if (root_ && !s_.quiet && oo_.budget.costs.valid())
    std::cerr << who_ << ": frame-time model: optical flow " << fmt(oo_.budget.costs.point_us, 3) << " us per keypoint, AKAZE "
              << fmt(oo_.budget.costs.detect_ms, 3) << " ms per detection, keyframe job +" << fmt(oo_.budget.costs.anchor_ms, 3)
              << " ms; budget "
              << (oo_.budget.budget_ms > 0 ? fmt(oo_.budget.budget_ms, 4) + " ms" : std::string("the frame interval"))
              << (oo_.budget.enabled ? std::string(", ") + toString(oo_.budget.mode) : std::string(" (not applied)")) << "\n";
}

int TuningRun::serve() {
  try {
    serveScores(*job_, *local_, owner_, [&](int k) { fault_.atRequest(k); });
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  return 0;
}

void TuningRun::ownOutputs() {
  journal_ = s_.out / "evaluations.csv";
  journal_prev_ = s_.out / "evaluations.resume.csv";
  if (on_outputs_owned_)
    on_outputs_owned_("\nrgbdvo tune: stopped by a signal" +
                      std::string(job_ ? " (the MPI job was ended: did a process die?)" : "") +
                      "; the evaluations of the completed iterations are in " + journal_.string() +
                      "; continue with: rgbdvo tune --resume " + s_.out.string() + "\n");
  const std::string fp = tuningFingerprint(s_);
  if (s_.resume) {
    const std::string old = readWholeFile(s_.out / "objective.txt");
    if (old != fp)
      throw TuningUsageError("--resume " + s_.out.string() + ": objective.txt differs from this run's objective (" +
                             (old.empty() ? std::string("missing") : "changed") + "); cannot reuse its evaluations");
  } else {
    std::string args;
    for (const auto& t : s_.saved_args) args += t + "\n";
    writeFileAtomic(s_.out / "args.txt", args);
    writeFileAtomic(s_.out / "objective.txt", fp);
    if (!costs_text_.empty()) writeFileAtomic(s_.out / "frame_costs.txt", costs_text_);
    fs::remove(journal_prev_);
  }
}

// Baseline: the --base set on every search sequence, same VO seeds.
void TuningRun::scoreBaselines() {
  ScoreRequest breq;
  breq.sets = {{SetRef::kBase, {}}};
  breq.sequences = s_.search;
  breq.seeds = s_.oo.vo_seeds;
  breq.raw = true;
  const ScoreTable btab = backend_->score(breq);
  std::set<std::string> used;
  for (size_t q = 0; q < s_.search.size(); ++q) {
    const DatasetEntry& e = s_.entries[s_.search[q]];
    const SeqValue v = seedMean(breq, btab, 0, q);
    if (needsBaseline(s_.agg) && !(std::isfinite(v.value) && v.value > 0))
      throw std::runtime_error("the baseline (--base " + s_.base_name + ") cannot be scored on " + entryName(e) + ": " +
                               (v.error.empty() ? "error 0" : v.error) + "; choose another --base or --aggregate mean");
    baselines_.push_back(v.value);
    weights_.push_back(e.weight);
    std::string n = std::string(toString(s_.oo.metric)) + "_" + sanitize(entryName(e));
    if (used.count(n)) n += "_" + std::to_string(q);
    used.insert(n);
    part_names_.push_back(n);
    if (!s_.quiet)
      std::cerr << "rgbdvo tune: baseline " << s_.base_name << " on " << entryName(e) << ": " << fmt(v.value, 5) << " m\n";
  }
}

// The journal: what an earlier (killed) run evaluated answers the same candidates now.
std::vector<Evaluation> TuningRun::readJournal() {
  std::vector<Evaluation> known;
  if (!s_.resume) return known;
  const SearchSpace& space = *s_.space;
  std::set<std::vector<double>> seen;
  int dropped = 0;
  for (const fs::path& p : {journal_prev_, journal_}) {
    const JournalRead jr = rgbdvo::readJournal(p.string(), space, part_names_);
    dropped += jr.dropped;
    for (const auto& e : jr.rows)
      if (seen.insert(std::vector<double>(e.x.data(), e.x.data() + e.x.size())).second) known.push_back(e);
  }
  // Kept aside until this run has completed, so a kill during the resume loses nothing.
  std::string text = journalHeader(space, part_names_) + "\n";
  for (const auto& e : known) text += journalRow(e, space, static_cast<int>(part_names_.size())) + "\n";
  writeFileAtomic(journal_prev_, text);
  if (!s_.quiet)
    std::cerr << "rgbdvo tune: resuming " << s_.out.string() << ": " << known.size() << " evaluations in the journal"
              << (dropped ? " (" + std::to_string(dropped) + " incomplete lines dropped)" : "") << "\n";
  return known;
}

OptimResult TuningRun::search(const std::vector<Evaluation>& known, int* replayed) {
  const SearchSpace& space = *s_.space;
  DatasetObjective objective(*backend_, s_.search, weights_, baselines_, s_.agg, s_.oo.vo_seeds);
  ReplayObjective batch(objective, known);
  // Every write is checked (a full disk ends the run naming the file) and flushed per line.
  CheckedLineWriter evals(journal_.string(), "tuning output");
  evals.writeLine(journalHeader(space, part_names_));
  CheckedLineWriter iters((s_.out / "iterations.csv").string(), "tuning output");
  {
    std::string h = "iteration,evaluations,best_fitness,elapsed_s";
    for (const auto& d : space.dimensions()) h += std::string(",best_") + d.spec->name;
    iters.writeLine(h);
  }
  CommonOptions common = s_.common;
  common.on_iteration = [&](const IterationInfo& info) {
    for (const auto& e : *info.batch) evals.writeLine(journalRow(e, space, static_cast<int>(part_names_.size())));
    std::ostringstream row;
    row << info.iteration << "," << info.evaluations << "," << fmt(info.best_fitness, 9) << "," << fmt(info.elapsed_s, 4);
    for (int d = 0; d < space.dims(); ++d) row << "," << fmt(space.toValue(d, info.best_x[d]), 9);
    iters.writeLine(row.str());
    if (!s_.quiet) {
      const double per_iter = info.elapsed_s / (info.iteration + 1);
      const double left = per_iter * std::max(0, s_.iterations - info.iteration);
      std::cerr << "rgbdvo tune: iteration " << info.iteration << "/" << s_.iterations << "  best "
                << fmt(info.best_fitness, 5) << (s_.agg == Aggregate::kNorm || s_.agg == Aggregate::kNormMax ? "" : " m")
                << "  evaluations " << info.evaluations << "  elapsed " << fmt(info.elapsed_s, 3) << " s  left <= "
                << fmt(left, 3) << " s\n";
    }
    return true;
  };
  const OptimResult r = runMethod(s_.method, space.dims(), batch, common, s_.particles);
  // The keyframe method's shared AKAZE (DetectionMemo) on this process's sequences.
  if (replay_ && !s_.quiet)
    for (const auto& [i, c] : caches_)
      if (const DetectionMemo* m = c->detectionMemo(); m && m->served() > 0)
        std::cerr << "rgbdvo tune: " << entryName(s_.entries[i]) << ": AKAZE shared across candidates: " << m->detected()
                  << " frames detected once at tau_A " << s_.tau_lo << ", " << m->served() << " detections served\n";
  if (!std::isfinite(r.best_fitness))
    throw std::runtime_error("no candidate could be scored (every VO run failed or was over the frame budget; --budget-mode penalty or a larger "
                             "--frame-budget-ms relaxes the budget); see the error column of " + journal_.string());
  evals.close();
  iters.close();
  *replayed = batch.replayed();
  return r;
}

void TuningRun::report(const OptimResult& r, int replayed) {
  const SearchSpace& space = *s_.space;
  const VoParams best = space.apply(s_.base, r.best_x);
  const std::vector<std::string> on_bound = space.onBound(r.best_x);
  const std::string unit = needsBaseline(s_.agg) ? " (x baseline)" : " m";
  // Is the winner better than the base set? First on the search's own objective (the base's
  // fitness from the baselines, scored on the error alone), then, with --report-seeds, on the
  // report's seeds over the search sequences and over the holdouts.
  {
    const double base_fitness = aggregate(s_.agg, baselines_, weights_, baselines_);
    if (!(r.best_fitness < base_fitness))
      verdict_.push_back("the tuned set is not better than the base (" + s_.base_name + ") on the search objective: " +
                         fmt(r.best_fitness, 6) + " against " + fmt(base_fitness, 6) + unit + "; keep the base set");
  }
  std::ostringstream sum;
  sum << "method " << s_.method << "  objective " << toString(s_.oo.metric) << "  params " << s_.strategy << "  base "
      << s_.base_name << "  aggregate " << toString(s_.agg) << "  processes " << ranks_ << " x " << s_.threads
      << " threads\nsearch on:";
  for (int i : s_.search) sum << " " << entryName(s_.entries[i]) << " (w " << s_.entries[i].weight << ")";
  if (!s_.holdout.empty()) {
    sum << "\nholdout:";
    for (int i : s_.holdout) sum << " " << entryName(s_.entries[i]);
  }
  sum << "\nbest fitness " << fmt(r.best_fitness, 6) << unit << "  evaluations " << r.evaluations << " ("
      << replayed << " from the journal)  iterations " << r.iterations << "  stop: " << toString(r.stop)
      << "  wall " << fmt(r.elapsed_s, 4) << " s (total "
      << fmt(std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start_).count(), 4) << " s)\n";
  sum << "best theta:";
  for (const auto& d : space.dimensions()) sum << " " << d.spec->name << "=" << fmt(getParam(best, *d.spec), 5);
  sum << "\n";
  for (const auto& w : on_bound) sum << "warning: " << w << "\n";
  if (s_.report_seeds > 0) sum << reportSets(r);
  writeBest(r, on_bound);
  for (const auto& w : verdict_) sum << "warning: " << w << "\n";
  if (dist_) dist_->stop();
  writeFileAtomic(s_.out / "summary.txt", sum.str());
  std::cout << sum.str();
  for (const auto& w : on_bound) std::cerr << "rgbdvo tune: warning: " << w << "\n";
  // Exit status stays 0: the search itself succeeded; the warning (stderr, summary.txt and
  // best.yaml's header) says the base set should be kept.
  for (const auto& w : verdict_) std::cerr << "rgbdvo tune: warning: " << w << "\n";
  fs::remove(journal_prev_);
}

// Winner against the baseline and the paper's sets, on every sequence (holdout too), over VO
// seeds 1..N (those the search used and others).
std::string TuningRun::reportSets(const OptimResult& r) {
  std::ostringstream sum;
  ScoreRequest rq;
  rq.sets = {{SetRef::kCandidate, std::vector<double>(r.best_x.data(), r.best_x.data() + r.best_x.size())},
             {SetRef::kManual, {}}, {SetRef::kOp1, {}}, {SetRef::kOp2, {}}};
  std::vector<std::string> names{"tuned", "manual", "op1", "op2"};
  size_t base_set = 0;
  if (s_.base_name == "manual") base_set = 1;
  else if (s_.base_name == "op1") base_set = 2;
  else if (s_.base_name == "op2") base_set = 3;
  else {
    rq.sets.push_back({SetRef::kBase, {}});
    names.push_back("base");
    base_set = 4;
  }
  for (int i = 0; i < static_cast<int>(s_.entries.size()); ++i) rq.sequences.push_back(i);
  for (int k = 1; k <= s_.report_seeds; ++k) rq.seeds.push_back(static_cast<uint64_t>(k));
  rq.raw = true;  // the error itself; the modelled frame time is printed beside it
  const ScoreTable t = backend_->score(rq);
  sum << toString(s_.oo.metric) << " over VO seeds 1.." << s_.report_seeds << " [m]:\n";
  for (size_t q = 0; q < rq.sequences.size(); ++q) {
    sum << " " << entryName(s_.entries[q]) << (s_.entries[q].holdout ? " (holdout)" : "") << "\n";
    for (size_t k = 0; k < rq.sets.size(); ++k) {
      std::vector<double> v;
      std::string error;
      double frame_ms = 0;
      int timed = 0;
      for (size_t sd = 0; sd < rq.seeds.size(); ++sd) {
        const RunScore& run = t[rq.index(k, q, sd)];
        v.push_back(run.value);
        if (error.empty() && !std::isfinite(run.value)) error = run.error.empty() ? "not run" : run.error;
        if (run.frame_ms > 0) frame_ms += run.frame_ms, ++timed;
      }
      const Spread sp = spreadOf(v);
      // A set no run of which could be scored says why rather than printing zeros (the
      // paper's sets detect with other AKAZE settings than a keyframe-method cache holds).
      sum << "   " << spreadLine(names[k], sp, error);
      // The modelled robot-side frame time (frame_model.hpp), mean over the seeds.
      if (timed > 0) sum << "  frame " << fmt(frame_ms / timed, 3) << " ms";
      sum << "\n";
    }
  }
  // The normalised aggregate of each set, over search and holdout sequences, with the base
  // set's seed means as the baselines.
  for (const auto& [label, group] : {std::pair<std::string, std::vector<int>>{"search", s_.search}, {"holdout", s_.holdout}}) {
    if (group.empty()) continue;
    sum << "mean of " << toString(s_.oo.metric) << " / base (" << s_.base_name << ") over the " << label << " sequences, seeds 1.."
        << s_.report_seeds << ":";
    std::vector<double> bl, w;
    for (int q : group) {
      bl.push_back(seedMean(rq, t, base_set, q).value);
      w.push_back(s_.entries[q].weight);
    }
    for (size_t k = 0; k < rq.sets.size(); ++k) {
      std::vector<double> v;
      for (int q : group) v.push_back(seedMean(rq, t, k, q).value);
      bool ok = true;
      for (double b : bl) ok = ok && std::isfinite(b) && b > 0;
      for (double x : v) ok = ok && std::isfinite(x);
      const double ratio = ok ? aggregate(Aggregate::kNorm, v, w, bl) : kInf;
      sum << "  " << names[k] << " " << (ok ? fmt(ratio, 4) : std::string("n/a"));
      if (k == 0 && !(ratio < 1.0))
        verdict_.push_back("the tuned set is not better than the base (" + s_.base_name + ") over the " + label +
                           " sequences, VO seeds 1.." + std::to_string(s_.report_seeds) + ": " +
                           (ok ? fmt(ratio, 4) + "x the base's " + toString(s_.oo.metric) : std::string("not scored")));
    }
    sum << "\n";
  }
  return sum.str();
}

void TuningRun::writeBest(const OptimResult& r, const std::vector<std::string>& on_bound) {
  const std::string unit = needsBaseline(s_.agg) ? " (x baseline)" : " m";
  std::ostringstream y;
  y << "# rgbdvo tune: method " << s_.method << ", objective " << toString(s_.oo.metric) << ", aggregate "
    << toString(s_.agg) << ", params " << s_.strategy << ", base " << s_.base_name << ", seed " << s_.seed
    << ", VO seeds 1.." << s_.n_seeds << "\n";
  for (int i : s_.search) y << "# sequence " << s_.entries[i].spec << " weight " << s_.entries[i].weight << "\n";
  y << "# best fitness " << fmt(r.best_fitness, 9) << unit << " after " << r.evaluations << " evaluations, "
    << r.iterations << " iterations (" << toString(r.stop) << ")\n";
  for (const auto& w : on_bound) y << "# warning: " << w << "\n";
  for (const auto& w : verdict_) y << "# warning: " << w << "\n";
  y << toYaml(s_.space->apply(s_.base, r.best_x));
  writeFileAtomic(s_.out / "best.yaml", y.str());
}

}  // namespace rgbdvo
