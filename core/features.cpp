#include "core/features.hpp"
#include "core/stopwatch.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <chrono>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kWords = 8;  // 64 bytes >= AKAZE's 61-byte MLDB descriptor

inline int hamming(const uint64_t* a, const uint64_t* b) {
  int d = 0;
  for (int w = 0; w < kWords; ++w) d += __builtin_popcountll(a[w] ^ b[w]);
  return d;
}

// All n x m Hamming distances. Compiled twice and picked at load time (ifunc): with the POPCNT
// instruction where the CPU has it (6x faster here), portable otherwise, so the binary still
// runs on any x86-64 robot without -march=native.
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target_clones("popcnt", "default")))
#endif
void distanceMatrix(const uint64_t* a, int n, const uint64_t* b, int m, uint16_t* out) {
  for (int i = 0; i < n; ++i) {
    const uint64_t* da = a + static_cast<size_t>(i) * kWords;
    uint16_t* row = out + static_cast<size_t>(i) * m;
    for (int j = 0; j < m; ++j) {
      const uint64_t* db = b + static_cast<size_t>(j) * kWords;
      int d = 0;
      for (int w = 0; w < kWords; ++w) d += __builtin_popcountll(da[w] ^ db[w]);
      row[j] = static_cast<uint16_t>(d);
    }
  }
}

std::vector<int> iota(int n) {
  std::vector<int> v(n);
  for (int i = 0; i < n; ++i) v[i] = i;
  return v;
}

}  // namespace

std::vector<uint64_t> packDescriptors(const cv::Mat& desc) {
  if (!desc.empty() && (desc.type() != CV_8UC1 || desc.cols > kWords * 8))
    throw std::invalid_argument("descriptors: expected CV_8UC1 rows of at most 64 bytes");
  std::vector<uint64_t> out(static_cast<size_t>(desc.rows) * kWords, 0);
  for (int r = 0; r < desc.rows; ++r)
    std::memcpy(&out[static_cast<size_t>(r) * kWords], desc.ptr<uint8_t>(r), desc.cols);
  return out;
}

void liftWithDepth(const std::vector<cv::Point2f>& px, const cv::Mat& depth, const CameraIntrinsics& cam, const VoParams& p,
                   std::vector<int>* keep, std::vector<Eigen::Vector3d>* points) {
  keep->clear();
  points->clear();
  keep->reserve(px.size());
  points->reserve(px.size());
  // Undistorted coordinates for back-projection (depth is looked up at the raw pixel, where
  // the registered depth image has it).
  std::vector<cv::Point2f> uv = px;
  if (cam.hasDistortion() && !uv.empty()) {
    const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
    std::vector<double> dist(cam.distortion.begin(), cam.distortion.end());
    std::vector<cv::Point2f> und;
    cv::undistortPoints(uv, und, K, dist, cv::noArray(), K);
    uv = und;
  }
  const double inv_scale = 1.0 / cam.depth_scale;
  const int W = depth.cols, H = depth.rows;
  for (size_t i = 0; i < px.size(); ++i) {
    if (!(std::isfinite(px[i].x) && std::isfinite(px[i].y))) continue;
    const int u = cvRound(px[i].x), v = cvRound(px[i].y);
    if (u < 1 || v < 1 || u >= W - 1 || v >= H - 1) continue;
    uint16_t lo = 0xffff, hi = 0;
    bool hole = false;
    for (int dv = -1; dv <= 1 && !hole; ++dv) {
      const uint16_t* row = depth.ptr<uint16_t>(v + dv);
      for (int du = -1; du <= 1; ++du) {
        const uint16_t d = row[u + du];
        if (d == 0) {
          hole = true;
          break;
        }
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
    }
    if (hole) continue;
    const double z = depth.at<uint16_t>(v, u) * inv_scale;
    if (z < p.min_depth_m || z > p.max_depth_m) continue;
    if ((hi - lo) * inv_scale > p.max_depth_step_m) continue;
    keep->push_back(static_cast<int>(i));
    points->push_back(cam.backproject(uv[i].x, uv[i].y, z));
  }
}

bool sameDetection(const VoParams& a, const VoParams& b, std::string* why, const char* a_label) {
  auto differ = [&](const char* name, double x, double y) {
    if (x == y) return false;
    if (why) {
      std::ostringstream os;
      os << name << " = " << y << " differs from " << x << " (" << a_label << ")";
      *why = os.str();
    }
    return true;
  };
  return !(differ("akaze_octaves", a.akaze_octaves, b.akaze_octaves) ||
           differ("akaze_sublevels", a.akaze_sublevels, b.akaze_sublevels) ||
           differ("akaze_diffusivity", a.akaze_diffusivity, b.akaze_diffusivity) ||
           differ("akaze_decimate", a.akaze_decimate, b.akaze_decimate) ||
           differ("min_depth_m", a.min_depth_m, b.min_depth_m) || differ("max_depth_m", a.max_depth_m, b.max_depth_m) ||
           differ("max_depth_step_m", a.max_depth_step_m, b.max_depth_step_m) ||
           differ("grey_min_contrast", a.grey_min_contrast, b.grey_min_contrast) || differ("method", a.method, b.method));
}

double greyContrast(const cv::Mat& grey, double* low) {
  // Percentiles over every 4th pixel of every 4th row: 1/16 of the image is plenty for them.
  int hist[256] = {0};
  int n = 0;
  for (int v = 0; v < grey.rows; v += 4) {
    const uint8_t* row = grey.ptr<uint8_t>(v);
    for (int u = 0; u < grey.cols; u += 4, ++n) ++hist[row[u]];
  }
  if (n == 0) {
    if (low) *low = 0;
    return 0;
  }
  const int lo_count = n / 100, hi_count = n - n / 100;
  int acc = 0, lo = 0, hi = 255;
  bool lo_set = false;
  for (int g = 0; g < 256; ++g) {
    acc += hist[g];
    if (!lo_set && acc > lo_count) {
      lo = g;
      lo_set = true;
    }
    if (acc >= hi_count) {
      hi = g;
      break;
    }
  }
  if (low) *low = lo;
  return std::max(0, hi - lo);
}

double normaliseContrast(cv::Mat* grey, double min_contrast) {
  if (!(min_contrast > 0) || grey->empty() || grey->type() != CV_8UC1) return 1.0;
  double low = 0;
  const double spread = greyContrast(*grey, &low);
  if (spread >= min_contrast) return 1.0;
  // A black or flat image has nothing to stretch: the gain is bounded so that sensor noise is
  // not blown up into texture.
  const double gain = std::min(kMaxContrastGain, min_contrast / std::max(spread, 1.0));
  cv::Mat out;
  grey->convertTo(out, CV_8U, gain, low * (1.0 - gain));
  *grey = out;
  return gain;
}

FrameFeatures extractFeatures(const Frame& f, const CameraIntrinsics& cam, const VoParams& p) {
  FrameFeatures out;
  out.seq = f.seq;
  out.utime = f.utime;
  out.depth_utime = f.depth_utime;
  out.depth = f.depth;
  out.tau_a = p.tau_a;

  auto t0 = Clock::now();
  cv::Mat gray;
  cv::cvtColor(f.rgb, gray, cv::COLOR_BGR2GRAY);
  if (p.vo_method() == VoMethod::kKeyframe) normaliseContrast(&gray, p.grey_min_contrast);
  out.grey = gray;
  auto akaze = cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB, 0, 3, static_cast<float>(p.tau_a), p.akaze_octaves,
                                 p.akaze_sublevels, static_cast<cv::KAZE::DiffusivityType>(p.akaze_diffusivity));
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  if (p.akaze_decimate > 1) {
    const int d = p.akaze_decimate;
    cv::Mat small;
    cv::resize(gray, small, cv::Size(gray.cols / d, gray.rows / d), 0, 0, cv::INTER_AREA);
    akaze->detectAndCompute(small, cv::noArray(), kps, desc);
    // Pixel centres: small pixel x covers full-resolution [sx x, sx (x + 1)), where sx is the
    // true ratio of the widths (not d when d does not divide the image size).
    const float sx = static_cast<float>(gray.cols) / static_cast<float>(small.cols),
                sy = static_cast<float>(gray.rows) / static_cast<float>(small.rows);
    for (cv::KeyPoint& k : kps) {
      k.pt = cv::Point2f((k.pt.x + 0.5f) * sx - 0.5f, (k.pt.y + 0.5f) * sy - 0.5f);
      k.size *= 0.5f * (sx + sy);
    }
  } else {
    akaze->detectAndCompute(gray, cv::noArray(), kps, desc);
  }
  out.detect_ms = msSince(t0);

  t0 = Clock::now();
  out.n_detected = static_cast<int>(kps.size());
  out.detected_response.reserve(kps.size());
  for (const auto& k : kps) out.detected_response.push_back(k.response);

  std::vector<cv::Point2f> uv(kps.size());
  for (size_t i = 0; i < kps.size(); ++i) uv[i] = kps[i].pt;
  std::vector<int> keep;
  liftWithDepth(uv, f.depth, cam, p, &keep, &out.points);
  out.keypoints.reserve(keep.size());
  out.descriptors.create(static_cast<int>(keep.size()), desc.cols > 0 ? desc.cols : 61, CV_8UC1);
  for (size_t j = 0; j < keep.size(); ++j) {
    out.keypoints.push_back(kps[keep[j]]);
    desc.row(keep[j]).copyTo(out.descriptors.row(static_cast<int>(j)));
  }
  out.source_index = iota(static_cast<int>(keep.size()));
  out.depth_ms = msSince(t0);
  return out;
}

FrameFeatures FrameFeatures::sameFrame() const {
  FrameFeatures out;
  out.seq = seq;
  out.utime = utime;
  out.depth_utime = depth_utime;
  out.depth = depth;
  out.grey = grey;
  return out;
}

FrameFeatures selectByResponse(const FrameFeatures& all, double tau_a) {
  FrameFeatures out = all.sameFrame();
  out.tau_a = tau_a;
  const float tau = static_cast<float>(tau_a);
  size_t n_resp = 0;
  for (float r : all.detected_response) n_resp += r >= tau;
  out.detected_response.reserve(n_resp);
  for (float r : all.detected_response)
    if (r >= tau) out.detected_response.push_back(r);
  out.n_detected = static_cast<int>(out.detected_response.size());
  const int n = all.size();
  std::vector<int> keep;
  keep.reserve(n);
  for (int i = 0; i < n; ++i)
    if (all.keypoints[i].response >= tau) keep.push_back(i);
  const size_t m = keep.size();
  out.keypoints.resize(m);
  out.points.resize(m);
  out.source_index.resize(m);
  const int cols = all.descriptors.cols > 0 ? all.descriptors.cols : 61;
  out.descriptors.create(static_cast<int>(m), cols, CV_8UC1);
  // The tuner selects once per candidate and frame: one memcpy per descriptor row (AKAZE's are
  // CV_8UC1, one row per keypoint) instead of a row header and copyTo, which made selection most
  // of a cached candidate's cost. Any other layout takes copyTo.
  const bool rows_of_bytes = all.descriptors.type() == CV_8UC1 && all.descriptors.rows == n;
  const size_t row_bytes = static_cast<size_t>(cols);
  for (size_t j = 0; j < m; ++j) {
    const int k = keep[j];
    out.keypoints[j] = all.keypoints[k];
    out.points[j] = all.points[k];
    if (rows_of_bytes) std::memcpy(out.descriptors.ptr(static_cast<int>(j)), all.descriptors.ptr(k), row_bytes);
    else all.descriptors.row(k).copyTo(out.descriptors.row(static_cast<int>(j)));
    out.source_index[j] = all.source_index.empty() ? k : all.source_index[k];
  }
  return out;
}

std::vector<Match> crossCheckMatch(const FrameFeatures& prev, const FrameFeatures& cur, int max_hamming) {
  std::vector<Match> out;
  const int n = prev.size(), m = cur.size();
  if (n == 0 || m == 0) return out;
  const auto a = packDescriptors(prev.descriptors), b = packDescriptors(cur.descriptors);
  std::vector<uint16_t> dist(static_cast<size_t>(n) * m);
  distanceMatrix(a.data(), n, b.data(), m, dist.data());
  // Mutual nearest neighbours; strict '<' while scanning upwards: ties go to the lowest index.
  std::vector<int> fwd(n, -1), bwd(m, -1);
  std::vector<uint16_t> col_best(m, 0xffff);
  for (int i = 0; i < n; ++i) {
    const uint16_t* row = &dist[static_cast<size_t>(i) * m];
    uint16_t bd = 0xffff;
    for (int j = 0; j < m; ++j) {
      if (row[j] < bd) {
        bd = row[j];
        fwd[i] = j;
      }
      if (row[j] < col_best[j]) {
        col_best[j] = row[j];
        bwd[j] = i;
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    const int j = fwd[i];
    const int d = dist[static_cast<size_t>(i) * m + j];
    if (bwd[j] == i && d <= max_hamming) out.push_back({i, j, d});
  }
  return out;
}

DistanceTable::DistanceTable(const FrameFeatures& prev_all, const FrameFeatures& cur_all, int k)
    : rows_(prev_all.size()), cols_(cur_all.size()), k_(std::min(k, 255)) {
  if (rows_ > 65535 || cols_ > 65535) throw std::invalid_argument("DistanceTable: more than 65535 keypoints");
  prev_desc_ = packDescriptors(prev_all.descriptors);
  cur_desc_ = packDescriptors(cur_all.descriptors);
  row_best_.assign(static_cast<size_t>(rows_) * k_, 0);
  col_best_.assign(static_cast<size_t>(cols_) * k_, 0);
  row_n_.assign(rows_, 0);
  col_n_.assign(cols_, 0);
  // Keys (distance << 16 | index) order by distance, then by index: the tie rule of matching.
  auto insert = [&](uint32_t* list, uint8_t& n, uint32_t key) {
    if (n == k_ && key >= list[n - 1]) return;
    int pos = (n < k_) ? n++ : n - 1;
    while (pos > 0 && list[pos - 1] > key) {
      list[pos] = list[pos - 1];
      --pos;
    }
    list[pos] = key;
  };
  std::vector<uint16_t> row(cols_);
  for (int i = 0; i < rows_; ++i) {
    distanceMatrix(&prev_desc_[static_cast<size_t>(i) * kWords], 1, cur_desc_.data(), cols_, row.data());
    for (int j = 0; j < cols_; ++j) {
      const uint32_t d = row[j];
      insert(&row_best_[static_cast<size_t>(i) * k_], row_n_[i], (d << 16) | static_cast<uint32_t>(j));
      insert(&col_best_[static_cast<size_t>(j) * k_], col_n_[j], (d << 16) | static_cast<uint32_t>(i));
    }
  }
}

size_t DistanceTable::bytes() const {
  return (prev_desc_.size() + cur_desc_.size()) * 8 + (row_best_.size() + col_best_.size()) * 4 + row_n_.size() + col_n_.size();
}

std::vector<Match> DistanceTable::crossCheckMatch(const FrameFeatures& prev_sub, const FrameFeatures& cur_sub,
                                                  int max_hamming) const {
  std::vector<Match> out;
  const int n = prev_sub.size(), m = cur_sub.size();
  if (n == 0 || m == 0) return out;
  // Position of each full-set index in the subsets (-1 = filtered out).
  std::vector<int> prev_pos(rows_, -1), cur_pos(cols_, -1);
  for (int i = 0; i < n; ++i) prev_pos.at(prev_sub.source_index[i]) = i;
  for (int j = 0; j < m; ++j) cur_pos.at(cur_sub.source_index[j]) = j;

  // Best in the subset from the sorted candidate list; when every listed candidate was filtered
  // out and the list was full, fall back to the descriptors.
  auto best_of = [&](const std::vector<uint32_t>& lists, const std::vector<uint8_t>& counts, int src,
                     const std::vector<int>& pos, const std::vector<uint64_t>& own, const std::vector<uint64_t>& other,
                     const std::vector<int>& other_rows, int* dist) {
    const uint32_t* list = &lists[static_cast<size_t>(src) * k_];
    for (int c = 0; c < counts[src]; ++c) {
      const int idx = static_cast<int>(list[c] & 0xffff);
      if (pos[idx] >= 0) {
        *dist = static_cast<int>(list[c] >> 16);
        return pos[idx];
      }
    }
    if (counts[src] < k_) return -1;  // the list held every candidate, none is in the subset
    const uint64_t* d0 = &own[static_cast<size_t>(src) * kWords];
    int bd = 1 << 30, bj = -1;
    for (size_t j = 0; j < other_rows.size(); ++j) {
      const int d = hamming(d0, &other[static_cast<size_t>(other_rows[j]) * kWords]);
      if (d < bd) {
        bd = d;
        bj = static_cast<int>(j);
      }
    }
    *dist = bd;
    return bj;
  };
  std::vector<int> bwd(m, -1);
  for (int j = 0; j < m; ++j) {
    int d = 0;
    bwd[j] = best_of(col_best_, col_n_, cur_sub.source_index[j], prev_pos, cur_desc_, prev_desc_, prev_sub.source_index, &d);
  }
  for (int i = 0; i < n; ++i) {
    int d = 0;
    const int j = best_of(row_best_, row_n_, prev_sub.source_index[i], cur_pos, prev_desc_, cur_desc_, cur_sub.source_index, &d);
    if (j >= 0 && bwd[j] == i && d <= max_hamming) out.push_back({i, j, d});
  }
  return out;
}

}  // namespace rgbdvo
