#include "tuner/frame_model.hpp"

#include "core/features.hpp"
#include "tuner/eval_cache.hpp"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

namespace {

// CPU time of the calling thread: on a shared machine the wall time of an operation grows with
// the load, its CPU time much less.
struct Clock {
  using time_point = double;
  static double now() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
  }
};
double msSince(double t0) { return Clock::now() - t0; }

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

double threadCpuMs() { return Clock::now(); }

FrameTime modelFrameTime(const ReplayCounts& c, const FrameCosts& k, int total_frames) {
  FrameTime t;
  const double n = std::max(1, std::max(c.frames, total_frames));
  if (!c.keyframe_method) {
    t.main_ms = c.frames * (k.detect_ms + k.match_ms) / n;
    return t;
  }
  t.main_ms = (static_cast<double>(c.flow_points) * k.point_us / 1000.0 + c.inline_detections * k.detect_ms) / n;
  t.second_ms = c.job_detections * (k.detect_ms + k.anchor_ms) / n;
  return t;
}

const char* toString(BudgetMode m) { return m == BudgetMode::kInfeasible ? "infeasible" : "penalty"; }

BudgetMode parseBudgetMode(const std::string& s) {
  if (s == "infeasible") return BudgetMode::kInfeasible;
  if (s == "penalty") return BudgetMode::kPenalty;
  throw std::invalid_argument("budget mode '" + s + "': expected infeasible or penalty");
}

FrameCosts measureFrameCosts(const Sequence& seq, const VoParams& p_in) {
  if (!seq.images) throw std::invalid_argument("frame costs: sequence " + seq.name + ": the images were dropped");
  VoParams p = p_in;
  p.detect_floor_tau = 0;
  std::vector<int> good;
  for (size_t i = 0; i < seq.frames.size(); ++i)
    if (seq.bad_reason[i].empty()) good.push_back(static_cast<int>(i));
  if (good.size() < 2) throw std::invalid_argument("frame costs: sequence " + seq.name + ": fewer than 2 good frames");
  const int samples = std::min<int>(8, static_cast<int>(good.size()) - 1);
  std::vector<double> detect, point, match;
  const cv::Size win(p.flow_window_px, p.flow_window_px);
  const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
  for (int s = 0; s < samples; ++s) {
    const int k = good[static_cast<size_t>(s) * (good.size() - 1) / samples];
    const int k1 = good[std::min(good.size() - 1, static_cast<size_t>(std::find(good.begin(), good.end(), k) - good.begin()) + 1)];
    auto t0 = Clock::now();
    const FrameFeatures a = extractFeatures(seq.frames[k], seq.cam, p);
    detect.push_back(msSince(t0));
    const FrameFeatures b = extractFeatures(seq.frames[k1], seq.cam, p);
    t0 = Clock::now();
    crossCheckMatch(a, b, p.max_hamming);
    match.push_back(msSince(t0));
    if (a.size() == 0) continue;
    // As the tracking core does it: the keyframe's pyramid exists; the current frame's grey
    // image and pyramid are made, then forward and backward Lucas-Kanade.
    std::vector<cv::Mat> pa, pb;
    cv::buildOpticalFlowPyramid(a.grey, pa, win, p.flow_levels);
    std::vector<cv::Point2f> from, to, back;
    for (const auto& kp : a.keypoints) from.push_back(kp.pt);
    t0 = Clock::now();
    cv::Mat grey;
    cv::cvtColor(seq.frames[k1].rgb, grey, cv::COLOR_BGR2GRAY);
    cv::buildOpticalFlowPyramid(grey, pb, win, p.flow_levels);
    std::vector<uchar> ok, ok_back;
    std::vector<float> err;
    to = from;
    cv::calcOpticalFlowPyrLK(pa, pb, from, to, ok, err, win, p.flow_levels, stop, cv::OPTFLOW_USE_INITIAL_FLOW);
    back = from;
    if (p.flow_check_px > 0)
      cv::calcOpticalFlowPyrLK(pb, pa, to, back, ok_back, err, win, p.flow_levels, stop, cv::OPTFLOW_USE_INITIAL_FLOW);
    point.push_back(1000.0 * msSince(t0) / static_cast<double>(from.size()));
  }
  FrameCosts c;
  c.detect_ms = median(detect);
  c.point_us = median(point);
  c.match_ms = median(match);
  // Keyframe jobs of one replay of the set, beyond their detection.
  if (p.vo_method() == VoMethod::kKeyframe) {
    std::vector<double> jobs;
    ReplayOptions o;
    o.job_ms = &jobs;
    replayRun(seq, p, false, nullptr, o);
    c.anchor_ms = std::max(0.0, median(jobs) - c.detect_ms);
  }
  return c;
}

std::string formatFrameCosts(const FrameCosts& c) {
  std::ostringstream os;
  os.precision(17);
  os << "point_us " << c.point_us << "\ndetect_ms " << c.detect_ms << "\nanchor_ms " << c.anchor_ms << "\nmatch_ms "
     << c.match_ms << "\n";
  return os.str();
}

FrameCosts parseFrameCosts(const std::string& text, const std::string& where) {
  std::map<std::string, double> v;
  std::istringstream is(text);
  for (std::string k; is >> k;) {
    double x = 0;
    if (!(is >> x) || !std::isfinite(x) || x < 0)
      throw std::invalid_argument(where + ": '" + k + "': expected a number >= 0");
    v[k] = x;
  }
  FrameCosts c;
  for (const char* k : {"point_us", "detect_ms", "anchor_ms", "match_ms"})
    if (!v.count(k)) throw std::invalid_argument(where + ": missing '" + k + "'");
  c.point_us = v["point_us"];
  c.detect_ms = v["detect_ms"];
  c.anchor_ms = v["anchor_ms"];
  c.match_ms = v["match_ms"];
  if (!c.valid()) throw std::invalid_argument(where + ": point_us and detect_ms must be > 0");
  return c;
}

}  // namespace rgbdvo
