/// AKAZE keypoints with valid depth, back-projected to 3-D, and cross-checked matching.
///
/// These are the theta-independent stages the tuner caches: detect once at the lowest tau_A of
/// its search box, then `selectByResponse` gives each candidate the keypoints whose response
/// passes its tau_A, and `DistanceTable` reuses descriptor distances across candidates.
#pragma once

#include "rgbdvo/core/camera.hpp"
#include "rgbdvo/core/frame.hpp"
#include "rgbdvo/core/params.hpp"

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <cstdint>
#include <vector>

namespace rgbdvo {

/// Keypoints of one frame that have valid depth.
struct FrameFeatures {
  uint64_t seq = 0;
  int64_t utime = 0;
  int64_t depth_utime = 0;                 ///< Frame::depth_utime (0 = same as utime)
  cv::Mat depth;                           ///< the frame's depth image (shared, not copied), for depth re-lookup
  cv::Mat grey;                            ///< the frame's grey image (shared), for optical-flow tracking
  double tau_a = 0;                        ///< threshold these keypoints passed
  std::vector<cv::KeyPoint> keypoints;     ///< with valid depth, in detection order
  cv::Mat descriptors;                     ///< CV_8UC1, one 61-byte AKAZE row per keypoint
  std::vector<Eigen::Vector3d> points;     ///< camera frame, metres (T_cam_point)
  std::vector<int> source_index;           ///< index into the set this was selected from (identity when fresh)
  std::vector<float> detected_response;    ///< responses of all detected keypoints (before depth filter)
  int n_detected = 0;                      ///< detected at tau_a, before the depth filter
  /// False when the set holds only the frame's images (seq, times, depth, grey) and no keypoints:
  /// the keyframe method tracks such a frame by optical flow and detects only if it must.
  bool has_detection = true;
  double detect_ms = 0, depth_ms = 0;      ///< stage times of the detection that produced the set

  int size() const { return static_cast<int>(keypoints.size()); }
  /// A new set for the same frame: seq, utime, depth_utime and the depth and grey images
  /// (shared, not copied); no keypoints, tau_a 0, stage times 0, has_detection left true for
  /// the caller that fills in the keypoints.
  FrameFeatures sameFrame() const;
};

/// Detects and describes AKAZE keypoints at `p.tau_a`, keeps those with valid depth (inside
/// [min_depth_m, max_depth_m], 3x3 neighbourhood complete and spanning at most max_depth_step_m)
/// and back-projects them. Precondition: validateFrame(f) is empty.
FrameFeatures extractFeatures(const Frame& f, const CameraIntrinsics& cam, const VoParams& p);

/// Whether extractFeatures() gives the same keypoints under a and b up to the threshold tau_a
/// (which selectByResponse() handles): the AKAZE settings and the depth check agree. `why`, when
/// given, gets the first parameter that differs ("name = b's value differs from a's (a_label)").
bool sameDetection(const VoParams& a, const VoParams& b, std::string* why = nullptr, const char* a_label = "the detection's");

/// The spread between the 1st and 99th percentiles of a CV_8UC1 image's intensities (grey
/// levels); `low`, when given, gets the 1st percentile.
double greyContrast(const cv::Mat& grey, double* low = nullptr);
/// Largest gain normaliseContrast applies.
constexpr double kMaxContrastGain = 8.0;
/// When the image's contrast (greyContrast) is below `min_contrast` (> 0), replaces `grey` by a
/// new image stretched about its 1st percentile by min_contrast / contrast (at most
/// kMaxContrastGain) and returns the gain; otherwise leaves it (pixels shared) and returns 1.
/// Detection then depends little on the light level: AKAZE's threshold is an absolute response,
/// which falls with the square of the image's gain. The keyframe method applies it before AKAZE
/// (extractFeatures) and optical flow.
double normaliseContrast(cv::Mat* grey, double min_contrast);

/// Pixels (raw, distorted image coordinates) with valid depth under the same rule, back-projected:
/// `keep` gets the indices into `px` that passed, `points` their camera-frame points.
void liftWithDepth(const std::vector<cv::Point2f>& px, const cv::Mat& depth, const CameraIntrinsics& cam, const VoParams& p,
                   std::vector<int>* keep, std::vector<Eigen::Vector3d>* points);

/// The subset of `all` whose response is >= tau_a, in the same order (source_index set).
/// Equals extractFeatures at tau_a up to AKAZE's non-maximum suppression (see tests).
FrameFeatures selectByResponse(const FrameFeatures& all, double tau_a);

/// A cross-checked descriptor match: prev keypoint index, cur keypoint index, Hamming distance.
struct Match {
  int prev = -1;
  int cur = -1;
  int distance = 0;
};

/// Brute-force Hamming matching with cross-check (mutual nearest neighbours; ties go to the
/// lowest index), dropping matches with distance > max_hamming.
std::vector<Match> crossCheckMatch(const FrameFeatures& prev, const FrameFeatures& cur, int max_hamming);

/// Descriptor distances between two full feature sets (detected at the lowest tau_A), computed
/// once and reused for any pair of subsets given by selectByResponse (via source_index).
/// Keeps, per keypoint, its `k` nearest candidates on the other side sorted by (distance,
/// index), plus the descriptors for the rare row whose nearest neighbours were all filtered out.
/// crossCheckMatch on subsets gives exactly the matches of rgbdvo::crossCheckMatch on them.
class DistanceTable {
 public:
  DistanceTable() = default;
  DistanceTable(const FrameFeatures& prev_all, const FrameFeatures& cur_all, int k = 16);
  std::vector<Match> crossCheckMatch(const FrameFeatures& prev_sub, const FrameFeatures& cur_sub, int max_hamming) const;
  int rows() const { return rows_; }
  int cols() const { return cols_; }
  size_t bytes() const;

 private:
  int rows_ = 0, cols_ = 0, k_ = 0;
  std::vector<uint64_t> prev_desc_, cur_desc_;  // 8 words per keypoint (61 bytes zero-padded)
  std::vector<uint32_t> row_best_;              // rows_ x k_: (distance << 16 | cur index), sorted
  std::vector<uint32_t> col_best_;              // cols_ x k_: (distance << 16 | prev index), sorted
  std::vector<uint8_t> row_n_, col_n_;          // entries used per row/col (< k_ when fewer candidates)
};

/// Descriptor rows packed as 8 64-bit words (AKAZE MLDB: 61 bytes), zero-padded.
std::vector<uint64_t> packDescriptors(const cv::Mat& descriptors);

}  // namespace rgbdvo
