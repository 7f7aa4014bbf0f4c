#include "tuner/eval_cache.hpp"

#include "drivers/tum_source.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <stdexcept>

namespace rgbdvo {

namespace {

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Runs fn(i) for i in [0, n) on the pool (or inline), waits for all; rethrows the first error.
template <class Fn>
void parallelFor(int n, ThreadPool* pool, Fn fn) {
  TaskGroup group(pool);
  for (int i = 0; i < n; ++i) group.run([&fn, i] { fn(i); });
  group.wait();
}

size_t featureBytes(const FrameFeatures& f) {
  return f.keypoints.size() * (sizeof(cv::KeyPoint) + sizeof(Eigen::Vector3d) + sizeof(int)) +
         f.descriptors.total() + f.detected_response.size() * sizeof(float);
}


void addPose(VoRun& out, const FrameResult& r) {
  if (r.status == VoStatus::kBadFrame) return;
  out.est.push_back({static_cast<double>(r.utime) * 1e-6, r.T_world_cur});
  if (r.status == VoStatus::kSuccess) ++out.tracked;
  else if (r.status != VoStatus::kFirstFrame) ++out.failed;
}

}  // namespace

Sequence loadTumSequence(const std::string& dir, const SourceOptions& opt, int max_frames) {
  Sequence s;
  s.dir = dir;
  s.name = std::filesystem::path(dir).filename().string();
  if (s.name.empty()) s.name = std::filesystem::path(dir).parent_path().filename().string();
  auto src = makeTumSource(dir, opt);
  s.cam = src->camera();
  while (max_frames <= 0 || static_cast<int>(s.frames.size()) < max_frames) {
    SourceItem item = src->next();
    if (item.kind == SourceItem::Kind::kEnd) break;
    if (item.kind == SourceItem::Kind::kFailed)
      throw std::runtime_error("sequence " + dir + ": source failed after " + std::to_string(s.frames.size()) +
                               " frames: " + item.error);
    if (item.kind == SourceItem::Kind::kBadFrame) {
      Frame placeholder;
      placeholder.seq = item.frame.seq;
      placeholder.utime = item.frame.utime;
      placeholder.source_name = item.frame.source_name;
      s.frames.push_back(std::move(placeholder));
      s.bad_reason.push_back(item.error.empty() ? "bad frame" : item.error);
      continue;
    }
    std::string bad = validateFrame(item.frame, s.cam.width, s.cam.height);
    s.frames.push_back(std::move(item.frame));
    s.bad_reason.push_back(bad);
  }
  if (s.frames.empty()) throw std::runtime_error("sequence " + dir + ": no frames");
  const std::string gt = (std::filesystem::path(dir) / "groundtruth.txt").string();
  if (std::filesystem::exists(gt)) s.gt = readTumTrajectory(gt);
  return s;
}

void SequenceCache::checkSeqs(double tau_lo) {
  const ParamSpec* spec = findParam("tau_a");
  if (!(tau_lo >= spec->lo && tau_lo <= spec->hi))
    throw std::invalid_argument("feature cache: tau_lo = " + std::to_string(tau_lo) + ": must be in [" +
                                std::to_string(spec->lo) + ", " + std::to_string(spec->hi) + "]");
  detect_.tau_a = tau_lo;
  const int n = static_cast<int>(seq_->frames.size());
  if (seq_->bad_reason.size() != seq_->frames.size())
    throw std::invalid_argument("feature cache: " + seq_->name + ": bad_reason has " +
                                std::to_string(seq_->bad_reason.size()) + " entries for " + std::to_string(n) + " frames");
  seq0_ = n ? seq_->frames[0].seq : 0;
  for (int i = 0; i < n; ++i)
    if (seq_->frames[i].seq != seq0_ + static_cast<uint64_t>(i))
      throw std::invalid_argument("feature cache: " + seq_->name + ": frame " + std::to_string(i) + " has seq " +
                                  std::to_string(seq_->frames[i].seq) + ", expected consecutive seqs from " +
                                  std::to_string(seq0_));
}

void SequenceCache::buildTables(ThreadPool* pool) {
  const int n = static_cast<int>(features_.size());
  for (const auto& f : features_)
    if (f) {
      stats_.bytes += featureBytes(*f);
      stats_.keypoints_total += f->size();
    }
  // Consecutive good frames: the reference in the common case.
  std::vector<std::pair<int, int>> pairs;
  int prev = -1;
  for (int i = 0; i < n; ++i) {
    if (!features_[i]) continue;
    if (prev >= 0) pairs.emplace_back(prev, i);
    prev = i;
  }
  for (const auto& pr : pairs) tables_[pr] = std::make_unique<Table>();
  const auto t0 = std::chrono::steady_clock::now();
  parallelFor(static_cast<int>(pairs.size()), pool, [&](int k) { table(pairs[k].first, pairs[k].second); });
  stats_.tables_s = secondsSince(t0);
}

SequenceCache::SequenceCache(std::shared_ptr<const Sequence> seq, const VoParams& detect, double tau_lo, ThreadPool* pool)
    : seq_(std::move(seq)), detect_(detect), tau_lo_(tau_lo) {
  checkSeqs(tau_lo);
  const int n = static_cast<int>(seq_->frames.size());
  features_.resize(n);
  const auto t0 = std::chrono::steady_clock::now();
  parallelFor(n, pool, [&](int i) {
    if (!seq_->bad_reason[i].empty()) return;
    features_[i] = extractFeatures(seq_->frames[i], seq_->cam, detect_);
  });
  stats_.detect_s = secondsSince(t0);
  buildTables(pool);
}

SequenceCache::SequenceCache(std::shared_ptr<const Sequence> seq, std::vector<std::optional<FrameFeatures>> features,
                             const VoParams& detect, double tau_lo, ThreadPool* pool)
    : seq_(std::move(seq)), detect_(detect), tau_lo_(tau_lo), features_(std::move(features)) {
  checkSeqs(tau_lo);
  if (features_.size() != seq_->frames.size())
    throw std::invalid_argument("feature cache: " + seq_->name + ": " + std::to_string(features_.size()) +
                                " feature sets for " + std::to_string(seq_->frames.size()) + " frames");
  for (size_t i = 0; i < features_.size(); ++i)
    if (features_[i] && features_[i]->seq != seq_->frames[i].seq)
      throw std::invalid_argument("feature cache: " + seq_->name + ": features " + std::to_string(i) + " have seq " +
                                  std::to_string(features_[i]->seq) + ", frame has " + std::to_string(seq_->frames[i].seq));
  buildTables(pool);
}

int SequenceCache::indexOf(uint64_t seq) const {
  const int64_t i = static_cast<int64_t>(seq) - static_cast<int64_t>(seq0_);
  if (i < 0 || i >= frames() || !features_[i])
    throw std::invalid_argument("feature cache: " + seq_->name + ": no cached features for seq " + std::to_string(seq));
  return static_cast<int>(i);
}

const SequenceCache::Table& SequenceCache::table(int ref_index, int cur_index) const {
  Table* t = nullptr;
  bool fresh = false;
  {
    std::lock_guard<std::mutex> lk(mu_);
    auto& slot = tables_[{ref_index, cur_index}];
    if (!slot) {
      slot = std::make_unique<Table>();
      fresh = true;
    }
    t = slot.get();
  }
  // Built exactly once; concurrent users of the same pair wait for the builder.
  std::call_once(t->once, [&] {
    t->table = DistanceTable(*features_[ref_index], *features_[cur_index]);
    std::lock_guard<std::mutex> lk(mu_);
    ++stats_.tables;
    stats_.bytes += t->table.bytes();
    if (fresh) ++stats_.lazy_tables;
  });
  return *t;
}

std::vector<Match> SequenceCache::match(const FrameFeatures& ref, const FrameFeatures& cur, int max_hamming) const {
  const Table& t = table(indexOf(ref.seq), indexOf(cur.seq));
  return t.table.crossCheckMatch(ref, cur, max_hamming);
}

bool cacheServes(const VoParams& detect, double tau_lo, const VoParams& p, std::string* why) {
  if (p.tau_a < tau_lo) {
    if (why) *why = "tau_a = " + std::to_string(p.tau_a) + " is below the cache's detection threshold " + std::to_string(tau_lo);
    return false;
  }
  return sameDetection(detect, p, why, "the cache's");
}

bool SequenceCache::hasFeatures() const {
  for (const auto& f : features_)
    if (f) return true;
  return false;
}

bool SequenceCache::compatible(const VoParams& p, std::string* why) const { return cacheServes(detect_, tau_lo_, p, why); }

VoRun SequenceCache::run(const VoParams& p, bool keep_frames) const {
  std::string why;
  if (!compatible(p, &why)) throw std::invalid_argument("feature cache: " + seq_->name + ": " + why);
  Odometry odo(seq_->cam, p);
  odo.setMatcher([this](const FrameFeatures& ref, const FrameFeatures& cur, int max_hamming) {
    return match(ref, cur, max_hamming);
  });
  VoRun out;
  out.est.reserve(features_.size());
  for (int i = 0; i < frames(); ++i) {
    // A bad frame takes the odometry's own path (status kBadFrame, pose held), as in runFull.
    FrameResult r = !features_[i] ? odo.process(seq_->frames[i])
                                  : odo.processFeatures(selectByResponse(*features_[i], p.tau_a));
    addPose(out, r);
    if (keep_frames) out.frames.push_back(std::move(r));
  }
  return out;
}

SequenceCache::Stats SequenceCache::stats() const {
  std::lock_guard<std::mutex> lk(mu_);
  return stats_;
}

DetectionMemo::DetectionMemo(std::shared_ptr<const Sequence> seq, const VoParams& detect, double tau_lo)
    : seq_(std::move(seq)), detect_(detect), tau_lo_(tau_lo) {
  if (!seq_->images) throw std::invalid_argument("detection memo: sequence " + seq_->name + ": the images were dropped");
  detect_.tau_a = tau_lo;
  detect_.detect_floor_tau = 0;
  slots_.resize(seq_->frames.size());
  for (auto& s : slots_) s = std::make_unique<Slot>();
}

FrameFeatures DetectionMemo::detect(const Frame& f, const VoParams& p) const {
  const int64_t i = seq_->frames.empty() ? -1 : static_cast<int64_t>(f.seq) - static_cast<int64_t>(seq_->frames[0].seq);
  // Only this sequence's own frames (same pixels) and a detection the floor serves.
  if (i < 0 || i >= static_cast<int64_t>(slots_.size()) || seq_->frames[i].seq != f.seq ||
      seq_->frames[i].rgb.data != f.rgb.data || !cacheServes(detect_, tau_lo_, p))
    return extractFeatures(f, seq_->cam, p);
  Slot& s = *slots_[i];
  std::call_once(s.once, [&] {
    s.all = extractFeatures(f, seq_->cam, detect_);
    ++detected_;
  });
  ++served_;
  FrameFeatures out = selectByResponse(s.all, p.tau_a);
  out.detect_ms = s.all.detect_ms;
  out.depth_ms = s.all.depth_ms;
  return out;
}

const DetectionMemo* SequenceCache::detectionMemo() const {
  if (!seq_->images) return nullptr;
  std::call_once(memo_once_, [this] { memo_ = std::make_shared<DetectionMemo>(seq_, detect_, tau_lo_); });
  return memo_.get();
}

VoRun replayRun(const Sequence& seq, const VoParams& p, bool keep_frames, ReplayCounts* counts_out, const ReplayOptions& opt) {
  if (!seq.images)
    throw std::invalid_argument("sequence " + seq.name + ": a replay needs the images, which were dropped after detection");
  Odometry odo(seq.cam, p);
  if (opt.memo) odo.setDetector([memo = opt.memo](const Frame& f, const VoParams& q) { return memo->detect(f, q); });
  ReplayCounts counts;
  counts.keyframe_method = p.vo_method() == VoMethod::kKeyframe;
  int total = 0;
  for (const auto& b : seq.bad_reason) total += b.empty();
  VoRun out;
  out.est.reserve(seq.frames.size());
  // Per-frame modelled costs of both cores, for the worst window.
  std::vector<double> frame_cost;
  double window_sum_main = 0, window_sum_second = 0;
  std::vector<std::pair<double, double>> ring;
  for (const Frame& f : seq.frames) {
    const ReplayCounts before = counts;
    const uint64_t d0 = odo.detections();
    FrameResult r = odo.process(f);
    if (r.status != VoStatus::kBadFrame) {
      ++counts.frames;
      counts.inline_detections += static_cast<int>(odo.detections() - d0);
      if (r.status != VoStatus::kFirstFrame) counts.flow_points += r.n_detected;
    }
    if (Odometry::KeyframeJob job = odo.keyframeJob()) {
      const double t0 = threadCpuMs();
      auto prepared = job();
      if (opt.job_ms) opt.job_ms->push_back(threadCpuMs() - t0);
      const uint64_t d1 = odo.detections();
      odo.provideKeyframe(std::move(prepared));
      counts.job_detections += static_cast<int>(odo.detections() - d1);
    }
    addPose(out, r);
    if (keep_frames) out.frames.push_back(std::move(r));
    if (!opt.costs || counts.frames == before.frames) continue;
    ReplayCounts step;
    step.keyframe_method = counts.keyframe_method;
    step.frames = 1;
    step.flow_points = counts.flow_points - before.flow_points;
    step.inline_detections = counts.inline_detections - before.inline_detections;
    step.job_detections = counts.job_detections - before.job_detections;
    const FrameTime ft = modelFrameTime(step, *opt.costs);
    ring.emplace_back(ft.main_ms, ft.second_ms);
    window_sum_main += ft.main_ms;
    window_sum_second += ft.second_ms;
    if (static_cast<int>(ring.size()) > kFrameWindow) {
      window_sum_main -= ring[ring.size() - 1 - kFrameWindow].first;
      window_sum_second -= ring[ring.size() - 1 - kFrameWindow].second;
    }
    // A window is complete at kFrameWindow frames (or the whole run when it is shorter).
    const int w = std::min<int>(kFrameWindow, total);
    if (static_cast<int>(ring.size()) >= w) {
      const double m = std::max(window_sum_main, window_sum_second) / w;
      counts.peak_ms = std::max(counts.peak_ms, m);
      if (opt.stop_above_ms > 0 && counts.peak_ms > opt.stop_above_ms) {
        counts.stopped = true;
        break;
      }
    }
  }
  if (counts_out) *counts_out = counts;
  return out;
}

double frameIntervalMs(const Sequence& seq) {
  std::vector<double> dt;
  for (size_t i = 1; i < seq.frames.size(); ++i)
    if (seq.frames[i].utime > seq.frames[i - 1].utime) dt.push_back(1e-3 * static_cast<double>(seq.frames[i].utime - seq.frames[i - 1].utime));
  if (dt.empty()) return 0;
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  return dt[dt.size() / 2];
}

VoRun runFull(const Sequence& seq, const VoParams& p, bool keep_frames) {
  if (!seq.images)
    throw std::invalid_argument("sequence " + seq.name + ": a full re-run is needed (the cache cannot serve these parameters) "
                                "but the images were dropped after detection");
  Odometry odo(seq.cam, p);
  VoRun out;
  out.est.reserve(seq.frames.size());
  for (const Frame& f : seq.frames) {
    FrameResult r = odo.process(f);
    addPose(out, r);
    if (keep_frames) out.frames.push_back(std::move(r));
  }
  return out;
}

}  // namespace rgbdvo
