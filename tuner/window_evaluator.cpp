#include "tuner/window_evaluator.hpp"
#include "core/stopwatch.hpp"

#include "core/metrics.hpp"
#include "core/odometry.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

namespace {
using Clock = std::chrono::steady_clock;
std::string keyText(const AkazeKey& k) {
  return "akaze_octaves " + std::to_string(k[0]) + ", akaze_sublevels " + std::to_string(k[1]) +
         ", akaze_diffusivity " + std::to_string(k[2]) + ", akaze_decimate " + std::to_string(k[3]);
}
}  // namespace

const char* toString(WindowFitness f) {
  return f == WindowFitness::kRpe ? "rpe" : "self";
}

WindowFitness parseWindowFitness(const std::string& s) {
  if (s == "self") return WindowFitness::kSelfSupervised;
  if (s == "rpe") return WindowFitness::kRpe;
  throw std::invalid_argument("on-line fitness '" + s + "': expected self or rpe");
}

std::string FitnessOptions::validate() const {
  std::ostringstream os;
  auto positive = [&](const char* name, double v) {
    if (!(v > 0)) os << name << " = " << v << ": must be > 0";
    return os.str().empty();
  };
  auto nonneg = [&](const char* name, double v) {
    if (!(v >= 0)) os << name << " = " << v << ": must be >= 0";
    return os.str().empty();
  };
  if (!positive("target_survivors", target_survivors) || !positive("residual_scale_m", residual_scale_m) ||
      !positive("consistency_t_m", consistency_t_m) || !positive("consistency_deg", consistency_deg) ||
      !positive("cost_keypoints", cost_keypoints) || !positive("max_dt_s", max_dt_s) ||
      !nonneg("w_shortfall", w_shortfall) || !nonneg("w_residual", w_residual) ||
      !nonneg("w_consistency", w_consistency) || !nonneg("w_cost", w_cost) ||
      !nonneg("rpe_rot_weight", rpe_rot_weight))
    return os.str();
  if (max_keypoints < 0) return "max_keypoints = " + std::to_string(max_keypoints) + ": must be >= 0";
  if (consistency_stride < 1) return "consistency_stride = " + std::to_string(consistency_stride) + ": must be >= 1";
  if (kind == WindowFitness::kRpe && ground_truth.size() < 3)
    return "fitness rpe needs a ground-truth trajectory (have " + std::to_string(ground_truth.size()) + " poses)";
  return {};
}

std::shared_ptr<const FrameFeatures> strongest(const std::shared_ptr<const FrameFeatures>& all, int k) {
  if (!all || k <= 0 || all->size() <= k) return all;
  std::vector<float> r;
  r.reserve(all->size());
  for (const auto& kp : all->keypoints) r.push_back(kp.response);
  std::nth_element(r.begin(), r.begin() + (k - 1), r.end(), std::greater<float>());
  FrameFeatures f = selectByResponse(*all, r[k - 1]);
  for (int i = 0; i < f.size(); ++i) f.source_index[i] = i;
  f.tau_a = all->tau_a;  // still "detected at the floor"; the cap is the evaluator's business
  f.detected_response = all->detected_response;
  f.n_detected = all->n_detected;
  f.detect_ms = all->detect_ms;
  f.depth_ms = all->depth_ms;
  return std::make_shared<const FrameFeatures>(std::move(f));
}


std::shared_ptr<const DistanceTable> TableCache::find(uint64_t seq_a, uint64_t seq_b, const AkazeKey& key, int cap) const {
  std::lock_guard<std::mutex> lk(mu_);
  auto it = tables_.find(Key{seq_a, seq_b, key, cap});
  if (it == tables_.end()) return nullptr;
  ++hits_;
  return it->second;
}

void TableCache::put(uint64_t seq_a, uint64_t seq_b, const AkazeKey& key, int cap, std::shared_ptr<const DistanceTable> t) {
  std::lock_guard<std::mutex> lk(mu_);
  tables_[Key{seq_a, seq_b, key, cap}] = std::move(t);
  while (tables_.size() > capacity_) {
    // Evict the pair whose newer frame is oldest.
    auto oldest = tables_.begin();
    for (auto it = tables_.begin(); it != tables_.end(); ++it)
      if (std::get<1>(it->first) < std::get<1>(oldest->first)) oldest = it;
    tables_.erase(oldest);
  }
}

size_t TableCache::size() const {
  std::lock_guard<std::mutex> lk(mu_);
  return tables_.size();
}

uint64_t TableCache::hits() const {
  std::lock_guard<std::mutex> lk(mu_);
  return hits_;
}

WindowEvaluator::WindowEvaluator(std::vector<WindowFrame> frames, const CameraIntrinsics& cam, FitnessOptions opt,
                                 std::shared_ptr<TableCache> cache)
    : frames_(std::move(frames)), cache_(std::move(cache)), cam_(cam), opt_(std::move(opt)) {
  if (frames_.size() < 2)
    throw std::invalid_argument("tuning window has " + std::to_string(frames_.size()) + " frames: need at least 2");
  if (std::string e = opt_.validate(); !e.empty()) throw std::invalid_argument("on-line fitness: " + e);
  can_redetect_ = true;
  for (size_t i = 0; i < frames_.size(); ++i) {
    const WindowFrame& f = frames_[i];
    if (!f.detection && !f.frame)
      throw std::invalid_argument("tuning window: frame " + std::to_string(f.seq) + " has no detection and no raw frame");
    if (i > 0 && f.seq <= frames_[i - 1].seq) throw std::invalid_argument("tuning window: frames not in increasing seq");
    floor_tau_ = std::max(floor_tau_, f.floorTau());
    if (!f.frame) can_redetect_ = false;
    live_.push_back(f.detection ? strongest(f.detection, opt_.max_keypoints) : nullptr);
  }
  // Frames the live VO tracked by optical flow were not detected: detect them here, on the job's
  // thread, with the settings in force for them.
  for (size_t i = 0; i < frames_.size(); ++i) {
    if (live_[i]) continue;
    const WindowFrame& f = frames_[i];
    VoParams d = withAkaze(VoParams{}, f.akaze);
    d.tau_a = f.detect_tau;
    const auto t0 = Clock::now();
    live_[i] = strongest(std::make_shared<const FrameFeatures>(extractFeatures(*f.frame, cam_, d)), opt_.max_keypoints);
    ++stats_.detections;
    stats_.detect_ms += msSince(t0);
  }
}

int WindowEvaluator::indexOf(uint64_t seq) const {
  // Window frames are few and sorted: binary search on seq.
  auto it = std::lower_bound(frames_.begin(), frames_.end(), seq,
                             [](const WindowFrame& f, uint64_t s) { return f.seq < s; });
  if (it == frames_.end() || it->seq != seq)
    throw std::logic_error("tuning window: frame " + std::to_string(seq) + " is not in the window");
  return static_cast<int>(it - frames_.begin());
}

std::shared_ptr<const FrameFeatures> WindowEvaluator::detection(int i, const AkazeKey& key, const VoParams& p) const {
  const WindowFrame& f = frames_[i];
  if (key == f.akaze) return live_[i];
  std::shared_ptr<DetSlot> slot;
  {
    std::lock_guard<std::mutex> lk(mu_);
    auto& s = dets_[{i, key}];
    if (!s) s = std::make_shared<DetSlot>();
    slot = s;
  }
  std::call_once(slot->once, [&] {
    if (!f.frame)
      throw std::invalid_argument("tuning window: frame " + std::to_string(f.seq) + " kept no raw frame to detect with " +
                                  keyText(key) + " (enable re-detection)");
    VoParams d = withAkaze(p, key);
    d.tau_a = f.floorTau();
    const auto t0 = Clock::now();
    auto feats = strongest(std::make_shared<const FrameFeatures>(extractFeatures(*f.frame, cam_, d)), opt_.max_keypoints);
    const double ms = msSince(t0);
    slot->features = std::move(feats);
    std::lock_guard<std::mutex> lk(mu_);
    ++stats_.detections;
    stats_.detect_ms += ms;
  });
  return slot->features;
}

const DistanceTable& WindowEvaluator::table(int i, int j, const AkazeKey& key, const VoParams& p) const {
  std::shared_ptr<TableSlot> slot;
  {
    std::lock_guard<std::mutex> lk(mu_);
    auto& s = tables_[{i, j, key}];
    if (!s) s = std::make_shared<TableSlot>();
    slot = s;
  }
  std::call_once(slot->once, [&] {
    const WindowFrame &fa = frames_[i], &fb = frames_[j];
    const bool live = key == fa.akaze && key == fb.akaze;
    if (live && cache_) {
      if (auto t = cache_->find(fa.seq, fb.seq, key, opt_.max_keypoints)) {
        slot->table = std::move(t);
        std::lock_guard<std::mutex> lk(mu_);
        ++stats_.cached_tables;
        return;
      }
    }
    const auto a = detection(i, key, p), b = detection(j, key, p);
    const auto t0 = Clock::now();
    auto t = std::make_shared<const DistanceTable>(*a, *b);
    const double ms = msSince(t0);
    if (live && cache_) cache_->put(fa.seq, fb.seq, key, opt_.max_keypoints, t);
    slot->table = std::move(t);
    std::lock_guard<std::mutex> lk(mu_);
    ++stats_.tables;
    stats_.tables_ms += ms;
  });
  return *slot->table;
}

int WindowEvaluator::missingDetections(const VoParams& p) const {
  const AkazeKey key = akazeKey(p);
  int n = 0;
  std::lock_guard<std::mutex> lk(mu_);
  for (int i = 0; i < frames(); ++i) {
    const WindowFrame& f = frames_[i];
    if (key == f.akaze) continue;
    auto it = dets_.find({i, key});
    if (it == dets_.end() || !it->second->features) ++n;
  }
  return n;
}

WindowEvaluator::Stats WindowEvaluator::stats() const {
  std::lock_guard<std::mutex> lk(mu_);
  return stats_;
}

WindowScore WindowEvaluator::score(const VoParams& p_in) const {
  if (std::string e = validate(p_in); !e.empty()) throw std::invalid_argument("candidate: " + e);
  // Compare in float: selectByResponse thresholds in float, and the floor came from a float too.
  if (static_cast<float>(p_in.tau_a) < static_cast<float>(floor_tau_))
    throw std::invalid_argument("candidate tau_a = " + std::to_string(p_in.tau_a) + ": below the window's detection floor " +
                                std::to_string(floor_tau_));
  VoParams p = p_in;
  p.detect_floor_tau = 0;  // processFeatures never detects; keep the candidate self-consistent
  const AkazeKey key = akazeKey(p);
  const int n = frames();

  // Subsets of the floor detections for this tau_a, one per frame.
  std::vector<FrameFeatures> sel(n);
  for (int i = 0; i < n; ++i) sel[i] = selectByResponse(*detection(i, key, p), p.tau_a);

  Odometry::Matcher matcher = [this, &key, &p](const FrameFeatures& ref, const FrameFeatures& cur, int max_hamming) {
    return table(indexOf(ref.seq), indexOf(cur.seq), key, p).crossCheckMatch(ref, cur, max_hamming);
  };

  WindowScore s;
  Odometry vo(cam_, p);
  vo.setMatcher(matcher);
  std::vector<Eigen::Isometry3d> T_w(n, Eigen::Isometry3d::Identity());
  double res_sum = 0, kp_sum = 0, short_sum = 0, short_all = 0;
  int n_demanding = 0;
  long long surv_sum = 0;
  for (int i = 0; i < n; ++i) {
    const int with_depth = sel[i].size();
    const FrameResult r = vo.processFeatures(sel[i]);  // copy: the direct pairs below need the subset again
    T_w[i] = r.T_world_cur;
    if (i == 0) continue;
    kp_sum += with_depth;
    const int surv = r.status == VoStatus::kSuccess ? r.n_loop2 : 0;
    s.survivors.push_back(surv);
    surv_sum += surv;
    const double sf = std::max(0.0, 1.0 - surv / opt_.target_survivors);
    short_all += sf;
    if (frames_[i].survivors < opt_.demanding_below) {
      short_sum += sf;
      ++n_demanding;
    }
    if (r.status == VoStatus::kSuccess) {
      ++s.tracked;
      res_sum += std::min(1.0, r.residual_rms_m / opt_.residual_scale_m);
    } else {
      ++s.failed;
    }
  }
  const int m = n - 1;
  s.mean_survivors = static_cast<double>(surv_sum) / m;
  s.shortfall_all = short_all / m;
  s.shortfall = n_demanding > 0 ? short_sum / n_demanding : s.shortfall_all;
  s.residual = s.tracked > 0 ? res_sum / s.tracked : 1.0;
  s.cost = std::min(1.0, kp_sum / m / opt_.cost_keypoints);

  if (opt_.kind == WindowFitness::kRpe) {
    Trajectory est;
    est.reserve(n);
    for (int i = 0; i < n; ++i) est.push_back({1e-6 * static_cast<double>(frames_[i].utime), T_w[i]});
    try {
      const RpeResult rpe = computeRpeFrames(opt_.ground_truth, est, 1, opt_.max_dt_s, true);
      s.rpe_trans_m = rpe.trans_rmse_m;
      s.rpe_rot_deg = rpe.rot_rmse_deg;
      s.fitness = rpe.trans_rmse_m + opt_.rpe_rot_weight * rpe.rot_rmse_deg;
    } catch (const std::exception& e) {
      s.fitness = std::numeric_limits<double>::infinity();
      s.error = std::string("RPE over the window: ") + e.what();
    }
    return s;
  }

  // Chained vs direct motion over strides of L frames.
  const int L = std::min(opt_.consistency_stride, m);
  double cons_sum = 0;
  Odometry direct(cam_, p);
  direct.setMatcher(matcher);
  for (int a = 0; a < m; a += L) {
    const int b = std::min(a + L, m);
    direct.reset();
    direct.processFeatures(sel[a]);
    const FrameResult r = direct.processFeatures(sel[b]);
    ++s.direct_pairs;
    if (r.status != VoStatus::kSuccess) {
      ++s.direct_failed;
      cons_sum += 1.0;
      continue;
    }
    const Eigen::Isometry3d T_chain = T_w[a].inverse() * T_w[b];
    const Eigen::Isometry3d E = r.T_ref_cur.inverse() * T_chain;
    const double e = E.translation().norm() / opt_.consistency_t_m + rotationAngleDeg(E.rotation()) / opt_.consistency_deg;
    cons_sum += std::min(1.0, e);
  }
  s.consistency = cons_sum / s.direct_pairs;
  s.fitness = opt_.w_shortfall * s.shortfall + opt_.w_residual * s.residual + opt_.w_consistency * s.consistency +
              opt_.w_cost * s.cost;
  return s;
}

}  // namespace rgbdvo
