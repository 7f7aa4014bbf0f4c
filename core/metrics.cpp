#include "core/metrics.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace rgbdvo {

namespace {

constexpr size_t kNone = std::numeric_limits<size_t>::max();
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

void checkMaxDt(double max_dt_s) {
  if (!(max_dt_s >= 0.0) || !std::isfinite(max_dt_s)) {
    std::ostringstream os;
    os << "max_dt = " << max_dt_s << " s: expected a finite value >= 0";
    throw std::invalid_argument(os.str());
  }
}

template <class Stamp>
bool isSorted(size_t n, Stamp stamp) {
  for (size_t i = 1; i < n; ++i)
    if (stamp(i) < stamp(i - 1)) return false;
  return true;
}

/// Index of the stamp nearest t: the first such index on ties, as numpy.argmin over |s - t|.
template <class Stamp>
size_t nearestIndex(size_t n, Stamp stamp, bool sorted, double t) {
  if (!sorted) {
    size_t best = 0;
    double best_d = std::abs(stamp(0) - t);
    for (size_t i = 1; i < n; ++i) {
      const double d = std::abs(stamp(i) - t);
      if (d < best_d) best_d = d, best = i;
    }
    return best;
  }
  // First index whose stamp is >= t.
  size_t lo = 0, hi = n;
  while (lo < hi) {
    const size_t mid = lo + (hi - lo) / 2;
    if (stamp(mid) < t) lo = mid + 1;
    else hi = mid;
  }
  if (lo == n) lo = n - 1;
  else if (lo > 0 && std::abs(stamp(lo - 1) - t) <= std::abs(stamp(lo) - t)) lo = lo - 1;
  // Equal stamps: argmin reports the first of them.
  while (lo > 0 && stamp(lo - 1) == stamp(lo)) --lo;
  return lo;
}

std::string rangeOf(const Trajectory& tr) {
  if (tr.empty()) return "empty";
  std::ostringstream os;
  os.precision(17);
  double lo = tr.front().t_s, hi = tr.front().t_s;
  for (const auto& p : tr) lo = std::min(lo, p.t_s), hi = std::max(hi, p.t_s);
  os << tr.size() << " poses, " << lo << " .. " << hi << " s";
  return os.str();
}

[[noreturn]] void throwTooFew(const char* what, size_t matched, const Trajectory& gt, const Trajectory& est, double max_dt_s) {
  std::ostringstream os;
  os << what << ": " << matched << " poses associate within " << max_dt_s
     << " s, expected at least 3 (ground truth: " << rangeOf(gt) << "; estimate: " << rangeOf(est) << ")";
  throw std::invalid_argument(os.str());
}

/// Mean / median / max of a set of values (median as numpy: mean of the two middle ones).
double medianOf(std::vector<double>& v) {
  const size_t n = v.size();
  if (n == 0) return 0;
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(v.begin(), mid, v.end());
  const double upper = *mid;
  if (n % 2 == 1) return upper;
  const double lower = *std::max_element(v.begin(), mid);
  return 0.5 * (lower + upper);
}

/// Relative error of one pose pair (see RpeError).
Eigen::Isometry3d relativeError(const Eigen::Isometry3d& Ga, const Eigen::Isometry3d& Gb,
                                const Eigen::Isometry3d& Pa, const Eigen::Isometry3d& Pb, RpeError kind) {
  const Eigen::Isometry3d G_ab = Ga.inverse(Eigen::Isometry) * Gb;
  const Eigen::Isometry3d P_ab = Pa.inverse(Eigen::Isometry) * Pb;
  if (kind == RpeError::kTumScript) return P_ab * G_ab.inverse(Eigen::Isometry);
  return G_ab.inverse(Eigen::Isometry) * P_ab;
}

/// Accumulates RPE statistics; per-pair vectors only when asked.
struct RpeAccumulator {
  RpeResult& out;
  bool per_pose;
  double sum_t2 = 0, sum_t = 0, sum_r2 = 0, sum_r = 0;
  void begin() {
    out.pairs = 0;
    out.trans_rmse_m = out.rot_rmse_deg = out.trans_mean_m = out.trans_max_m = 0;
    out.rot_mean_deg = out.rot_max_deg = 0;
    out.trans_errors_m.clear();
    out.rot_errors_deg.clear();
    out.t_s.clear();
  }
  void add(const Eigen::Isometry3d& E, double t_s) {
    const double te = E.translation().norm();
    const double re = rotationAngleDeg(E.linear());
    sum_t2 += te * te, sum_t += te, sum_r2 += re * re, sum_r += re;
    out.trans_max_m = std::max(out.trans_max_m, te);
    out.rot_max_deg = std::max(out.rot_max_deg, re);
    ++out.pairs;
    if (per_pose) {
      out.trans_errors_m.push_back(te);
      out.rot_errors_deg.push_back(re);
      out.t_s.push_back(t_s);
    }
  }
  void finish() {
    if (out.pairs == 0) return;
    const double n = static_cast<double>(out.pairs);
    out.trans_rmse_m = std::sqrt(sum_t2 / n);
    out.trans_mean_m = sum_t / n;
    out.rot_rmse_deg = std::sqrt(sum_r2 / n);
    out.rot_mean_deg = sum_r / n;
  }
};

}  // namespace

double rotationAngleDeg(const Eigen::Matrix3d& R) {
  const double c = 0.5 * (R.trace() - 1.0);
  const Eigen::Vector3d axis(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  const double s = 0.5 * axis.norm();
  return std::atan2(s, c) * kRadToDeg;
}

void associate(const Trajectory& gt, const Trajectory& est, double max_dt_s, IndexPairs& out) {
  checkMaxDt(max_dt_s);
  out.clear();
  if (gt.empty() || est.empty()) return;
  // evo iterates over the shorter trajectory (the estimate when both have the same length).
  const bool est_longer = est.size() > gt.size();
  const Trajectory& shorter = est_longer ? gt : est;
  const Trajectory& longer = est_longer ? est : gt;
  auto stamp = [&](size_t i) { return longer[i].t_s; };
  const bool sorted = isSorted(longer.size(), stamp);
  for (size_t k = 0; k < shorter.size(); ++k) {
    const double t = shorter[k].t_s;
    const size_t j = nearestIndex(longer.size(), stamp, sorted, t);
    if (std::abs(longer[j].t_s - t) <= max_dt_s) {
      if (est_longer) out.emplace_back(k, j);
      else out.emplace_back(j, k);
    }
  }
}

IndexPairs associate(const Trajectory& gt, const Trajectory& est, double max_dt_s) {
  IndexPairs out;
  associate(gt, est, max_dt_s, out);
  return out;
}

IndexPairs associateGreedy(const std::vector<double>& a, const std::vector<double>& b, double max_dt_s) {
  checkMaxDt(max_dt_s);
  struct Candidate {
    double diff;
    size_t ia, ib;
  };
  std::vector<Candidate> cand;
  const bool sorted = std::is_sorted(a.begin(), a.end()) && std::is_sorted(b.begin(), b.end());
  if (sorted) {
    // Only stamps of b within the window around a[i] can qualify; the window slides forward.
    size_t start = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      while (start < b.size() && b[start] <= a[i] - max_dt_s) ++start;
      for (size_t j = start; j < b.size() && b[j] < a[i] + max_dt_s; ++j) {
        const double d = std::abs(a[i] - b[j]);
        if (d < max_dt_s) cand.push_back({d, i, j});
      }
    }
  } else {
    for (size_t i = 0; i < a.size(); ++i)
      for (size_t j = 0; j < b.size(); ++j) {
        const double d = std::abs(a[i] - b[j]);
        if (d < max_dt_s) cand.push_back({d, i, j});
      }
  }
  // associate.py sorts (diff, a, b) tuples: by difference, then by the stamps themselves.
  std::sort(cand.begin(), cand.end(), [&](const Candidate& x, const Candidate& y) {
    return std::tie(x.diff, a[x.ia], b[x.ib], x.ia, x.ib) < std::tie(y.diff, a[y.ia], b[y.ib], y.ia, y.ib);
  });
  std::vector<char> used_a(a.size(), 0), used_b(b.size(), 0);
  IndexPairs out;
  for (const auto& c : cand) {
    if (used_a[c.ia] || used_b[c.ib]) continue;
    used_a[c.ia] = used_b[c.ib] = 1;
    out.emplace_back(c.ia, c.ib);
  }
  std::sort(out.begin(), out.end(), [&](const auto& x, const auto& y) {
    return std::tie(a[x.first], b[x.second]) < std::tie(a[y.first], b[y.second]);
  });
  return out;
}

namespace {

/// Umeyama (1991) without scale: R, t minimising sum |y - (R x + t)|^2, x = est, y = gt.
Eigen::Isometry3d umeyamaSe3(const Trajectory& gt, const Trajectory& est, const IndexPairs& pairs) {
  const double n = static_cast<double>(pairs.size());
  Eigen::Vector3d mean_x = Eigen::Vector3d::Zero(), mean_y = Eigen::Vector3d::Zero();
  for (const auto& [g, e] : pairs) {
    mean_y += gt[g].T_world_cam.translation();
    mean_x += est[e].T_world_cam.translation();
  }
  mean_x /= n, mean_y /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& [g, e] : pairs)
    cov.noalias() += (gt[g].T_world_cam.translation() - mean_y) * (est[e].T_world_cam.translation() - mean_x).transpose();
  cov /= n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = svd.matrixU() * S * svd.matrixV().transpose();
  T.translation() = mean_y - T.linear() * mean_x;
  return T;
}

}  // namespace

Eigen::Isometry3d alignSe3(const Trajectory& gt, const Trajectory& est, double max_dt_s) {
  IndexPairs pairs;
  associate(gt, est, max_dt_s, pairs);
  if (pairs.size() < 3) throwTooFew("alignment", pairs.size(), gt, est, max_dt_s);
  return umeyamaSe3(gt, est, pairs);
}

void computeAte(const Trajectory& gt, const Trajectory& est, double max_dt_s, AteResult& out,
                MetricsWorkspace& ws, bool per_pose) {
  associate(gt, est, max_dt_s, ws.pairs);
  const size_t n = ws.pairs.size();
  if (n < 3) throwTooFew("ATE", n, gt, est, max_dt_s);
  out.matched = n;
  out.T_gt_est = umeyamaSe3(gt, est, ws.pairs);
  out.errors_m.clear();
  out.t_s.clear();
  out.pairs.clear();
  ws.sorted.clear();
  double sum2 = 0, sum = 0, rot2 = 0;
  out.min_m = std::numeric_limits<double>::infinity();
  out.max_m = 0;
  for (const auto& [g, e] : ws.pairs) {
    const Eigen::Isometry3d& G = gt[g].T_world_cam;
    const Eigen::Isometry3d P = out.T_gt_est * est[e].T_world_cam;
    const double err = (P.translation() - G.translation()).norm();
    const double rot = rotationAngleDeg(G.linear().transpose() * P.linear());
    sum2 += err * err, sum += err, rot2 += rot * rot;
    out.min_m = std::min(out.min_m, err);
    out.max_m = std::max(out.max_m, err);
    ws.sorted.push_back(err);
    if (per_pose) {
      out.errors_m.push_back(err);
      out.t_s.push_back(est[e].t_s);
    }
  }
  if (per_pose) out.pairs.assign(ws.pairs.begin(), ws.pairs.end());
  const double dn = static_cast<double>(n);
  out.rmse_m = std::sqrt(sum2 / dn);
  out.mean_m = sum / dn;
  out.rot_rmse_deg = std::sqrt(rot2 / dn);
  out.median_m = medianOf(ws.sorted);
}

AteResult computeAte(const Trajectory& gt, const Trajectory& est, double max_dt_s) {
  AteResult r;
  MetricsWorkspace ws;
  computeAte(gt, est, max_dt_s, r, ws, true);
  return r;
}

void computeRpeFrames(const Trajectory& gt, const Trajectory& est, int delta_frames, double max_dt_s,
                      bool all_pairs, RpeError error, RpeResult& out, MetricsWorkspace& ws, bool per_pose) {
  if (delta_frames < 1)
    throw std::invalid_argument("RPE delta = " + std::to_string(delta_frames) + " frames: expected >= 1");
  associate(gt, est, max_dt_s, ws.pairs);
  const size_t n = ws.pairs.size();
  if (n < 3) throwTooFew("RPE", n, gt, est, max_dt_s);
  RpeAccumulator acc{out, per_pose};
  acc.begin();
  const size_t d = static_cast<size_t>(delta_frames);
  const size_t step = all_pairs ? 1 : d;
  for (size_t k = 0; k + d < n; k += step) {
    const auto& [ga, ea] = ws.pairs[k];
    const auto& [gb, eb] = ws.pairs[k + d];
    acc.add(relativeError(gt[ga].T_world_cam, gt[gb].T_world_cam, est[ea].T_world_cam, est[eb].T_world_cam, error), est[ea].t_s);
  }
  if (out.pairs == 0)
    throw std::invalid_argument("RPE delta = " + std::to_string(delta_frames) + " frames: no pose pair fits in the " +
                                std::to_string(n) + " associated poses");
  acc.finish();
}

RpeResult computeRpeFrames(const Trajectory& gt, const Trajectory& est, int delta_frames, double max_dt_s, bool all_pairs,
                           RpeError error) {
  RpeResult r;
  MetricsWorkspace ws;
  computeRpeFrames(gt, est, delta_frames, max_dt_s, all_pairs, error, r, ws, true);
  return r;
}

void computeRpeSeconds(const Trajectory& gt, const Trajectory& est, double delta_s, double max_dt_s,
                       RpeError error, RpeResult& out, MetricsWorkspace& ws, bool per_pose) {
  checkMaxDt(max_dt_s);
  if (!(delta_s > 0) || !std::isfinite(delta_s)) {
    std::ostringstream os;
    os << "RPE delta = " << delta_s << " s: expected a finite value > 0";
    throw std::invalid_argument(os.str());
  }
  const size_t n = est.size();
  // Estimate poses in time order (TUM sorts its stamps).
  ws.order.resize(n);
  std::iota(ws.order.begin(), ws.order.end(), size_t{0});
  if (!isSorted(n, [&](size_t i) { return est[i].t_s; }))
    std::stable_sort(ws.order.begin(), ws.order.end(), [&](size_t x, size_t y) { return est[x].t_s < est[y].t_s; });
  ws.stamps.resize(n);
  for (size_t i = 0; i < n; ++i) ws.stamps[i] = est[ws.order[i]].t_s;
  // Ground-truth pose nearest each estimate pose (kNone beyond max_dt), stored in ws.pairs.
  ws.pairs.assign(n, {kNone, kNone});
  size_t matched = 0;
  if (!gt.empty()) {
    auto gstamp = [&](size_t i) { return gt[i].t_s; };
    const bool gsorted = isSorted(gt.size(), gstamp);
    for (size_t i = 0; i < n; ++i) {
      const size_t g = nearestIndex(gt.size(), gstamp, gsorted, ws.stamps[i]);
      if (std::abs(gt[g].t_s - ws.stamps[i]) <= max_dt_s) ws.pairs[i] = {g, ws.order[i]}, ++matched;
    }
  }
  if (matched < 3) throwTooFew("RPE", matched, gt, est, max_dt_s);
  RpeAccumulator acc{out, per_pose};
  acc.begin();
  auto stamp = [&](size_t i) { return ws.stamps[i]; };
  for (size_t i = 0; i < n; ++i) {
    const size_t j = nearestIndex(n, stamp, true, ws.stamps[i] + delta_s);
    if (j + 1 == n || j <= i) continue;
    const auto& [ga, ea] = ws.pairs[i];
    const auto& [gb, eb] = ws.pairs[j];
    if (ga == kNone || gb == kNone) continue;
    acc.add(relativeError(gt[ga].T_world_cam, gt[gb].T_world_cam, est[ea].T_world_cam, est[eb].T_world_cam, error), est[ea].t_s);
  }
  if (out.pairs == 0) {
    std::ostringstream os;
    os << "RPE delta = " << delta_s << " s: no pose pair fits (estimate spans " << (ws.stamps.back() - ws.stamps.front())
       << " s; the pose nearest t + delta must not be the last one)";
    throw std::invalid_argument(os.str());
  }
  acc.finish();
}

RpeResult computeRpeSeconds(const Trajectory& gt, const Trajectory& est, double delta_s, double max_dt_s, RpeError error) {
  RpeResult r;
  MetricsWorkspace ws;
  computeRpeSeconds(gt, est, delta_s, max_dt_s, error, r, ws, true);
  return r;
}

}  // namespace rgbdvo
