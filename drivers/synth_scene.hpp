/// Synthetic bench, scene: an axis-aligned room (the camera is inside it) and axis-aligned box
/// furniture, every face carrying its own mip-mapped texture defined in surface coordinates.
///
/// World frame: metres, +Z up; the room spans [room_lo, room_hi]. Surface ids: the room's six
/// faces are 0..5, box b's six faces are 6 (b + 1) + 0..5; within a block, face = 2 * axis +
/// (0 for the face at the block's low coordinate, 1 at its high one), so id 0 is the room's
/// x = room_lo.x wall and id 5 its ceiling.
/// A face's surface coordinates (s, r) in metres run along the two other world axes in x, y, z
/// order (x walls: (y, z); y walls: (x, z); floor and ceiling: (x, y)) from the face's minimum
/// corner, so texture rows run horizontally on walls; texel (i, j) of level 0 covers
/// s in [i, i + 1) * texel_m and r in [j, j + 1) * texel_m (column i, row j).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace rgbdvo::synth {

/// World axes (s, r) of the surface coordinates on a face whose normal is along `axis`.
inline int surfaceAxisS(int axis) { return axis == 0 ? 1 : 0; }
inline int surfaceAxisR(int axis) { return axis == 2 ? 1 : 2; }

/// An axis-aligned box, metres, world frame.
struct Aabb {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  Eigen::Vector3d hi = Eigen::Vector3d::Ones();
};

/// One planar face with its texture pyramid (level 0 = finest).
struct Surface {
  int axis = 0;              ///< world axis of the normal (0 x, 1 y, 2 z)
  int axis_s = 1, axis_r = 2;  ///< world axes of the surface coordinates s and r
  double plane = 0;          ///< the face lies at world coordinate `plane` along `axis`, metres
  Eigen::Vector3d normal;    ///< unit normal facing the free space the camera can be in
  Eigen::Vector3d corner;    ///< world point at (s, r) = (0, 0)
  double size_s = 1, size_r = 1;  ///< extent along the s and r axes, metres
  double texel_m = 0.003;    ///< level-0 texel size (geometric mean of the two axes), metres
  std::vector<cv::Mat> mips; ///< CV_8UC3 BGR baked radiance (see kRadianceScale), level 0 finest, each next one pyrDown of the last
  std::vector<float> per_m_s, per_m_r;  ///< texels per metre along s and r, per level
  bool textured = true;      ///< false for deliberately blank surfaces (statistics only)
  std::vector<cv::Rect2d> blank;  ///< deliberately blank areas of a textured surface, (s, r) metres (statistics only)
};

/// A point light for the smooth Lambertian shading (no shadows).
struct Light {
  Eigen::Vector3d position;  ///< world, metres
  double power = 1.0;        ///< irradiance factor at 1 m, dimensionless
};

/// Static lighting, baked into the textures when they are set: radiance = albedo * (ambient +
/// sum over lights of power * cos(incidence) / (1 + 0.15 r^2)), r in metres.
struct Lighting {
  double ambient = 1.0;       ///< 1 with no lights: radiance = albedo
  std::vector<Light> lights;
};

/// Baked radiance is stored in 8 bits as value = radiance / kRadianceScale * 255.
constexpr double kRadianceScale = 1.6;

/// Result of casting one ray.
struct Hit {
  double t = 0;         ///< ray parameter: hit point = origin + t * dir
  int surface = -1;     ///< surface id, -1 = no hit
};

class Scene {
 public:
  /// Room faces get a flat grey texture until setTexture is called. The lighting is fixed for
  /// the scene's life (it is baked into every texture).
  explicit Scene(const Aabb& room, const Lighting& lighting = {});

  /// Adds a box (must lie inside the room; may touch its faces). Returns its index.
  /// Throws std::invalid_argument when the box is empty or leaves the room.
  int addBox(const Aabb& box);
  /// Replaces a surface's texture with the albedo `bgr` (CV_8UC3 BGR, any size >= 1x1, stretched
  /// over the whole face; texel (i, j) covers s in [i, i + 1) * size_s / cols, r likewise),
  /// bakes the lighting into it and builds its mips. `textured` = false marks a deliberately
  /// blank surface (for statistics). Throws std::invalid_argument for a bad id or image type.
  void setTexture(int surface, const cv::Mat& bgr, bool textured = true);

  /// Records that the area `r` ((s, r) metres) of a surface is deliberately blank (statistics).
  void markBlank(int surface, const cv::Rect2d& r) { surfaces_.at(surface).blank.push_back(r); }
  /// True when surface coordinates (s, r) on `id` lie on a deliberately blank surface or area.
  bool isBlank(int id, double s, double r) const;

  int boxCount() const { return static_cast<int>(boxes_.size()); }
  int surfaceCount() const { return static_cast<int>(surfaces_.size()); }
  const Surface& surface(int id) const { return surfaces_.at(id); }
  const Aabb& room() const { return room_; }
  const Aabb& box(int i) const { return boxes_.at(i); }
  const Lighting& lighting() const { return lighting_; }

  /// Nearest hit of the ray origin + t dir (t > 0) with the boxes and the room's inside.
  /// `inv_dir` = 1 / dir per component (inf allowed). Precondition: the origin is inside the room.
  Hit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, const Eigen::Vector3d& inv_dir) const;
  /// The same, testing only the boxes listed in `boxes` (the renderer's per-tile culling).
  Hit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, const Eigen::Vector3d& inv_dir, const int* boxes, int n_boxes) const;
  /// True when `p` is inside the room and outside every box by at least `margin_m`.
  bool isFree(const Eigen::Vector3d& p, double margin_m) const;
  /// Surface coordinates (s, r) of world point `p` on surface `id`, metres.
  Eigen::Vector2d surfaceCoords(int id, const Eigen::Vector3d& p) const;
  /// World point of surface coordinates (s, r) on surface `id`.
  Eigen::Vector3d surfacePoint(int id, double s, double r) const;
  /// Baked radiance at surface coordinates with trilinear mip filtering; `footprint_m` is the
  /// size of the pixel's footprint on the surface, metres. Returns BGR (albedo 1 under the
  /// default lighting gives 1).
  Eigen::Vector3f sampleRadiance(int id, double s, double r, double footprint_m) const;
  /// Irradiance factor (ambient + lights) at world point p with normal n.
  double shade(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const;

 private:
  void addFaces(const Aabb& b, bool inward);

  Aabb room_;
  std::vector<Aabb> boxes_;
  std::vector<Surface> surfaces_;
  Lighting lighting_;
};

/// Procedural texture kit (all deterministic from the cv::RNG state passed in). Canvases are
/// CV_8UC3 BGR, `texel_m` metres per texel; sizes and positions are given in metres.
namespace tex {

/// A canvas of w_m x h_m metres filled with `base` (BGR 0..255).
cv::Mat canvas(double w_m, double h_m, double texel_m, const cv::Scalar& base);
/// Adds multi-octave value noise (cells from `coarse_m` down to `fine_m`, halving), each octave
/// with amplitude `amp` (0..255 units) times 0.7^octave; `tint` adds colour variation.
void valueNoise(cv::Mat& img, cv::RNG& rng, double texel_m, double coarse_m, double fine_m, double amp, double tint = 0.3);
/// Random small blobs (discs and ellipses, radius r_min_m..r_max_m) at `per_m2` density with
/// colour offsets up to +-contrast (0..255).
void speckle(cv::Mat& img, cv::RNG& rng, double texel_m, double per_m2, double r_min_m, double r_max_m, double contrast);
/// A poster with a random pattern (colour cells, dot painting, polygons, text, photo-like noise),
/// framed, at (x_m, y_m) of size w_m x h_m.
void poster(cv::Mat& img, cv::RNG& rng, double texel_m, double x_m, double y_m, double w_m, double h_m);
/// Posters scattered over the canvas covering about `coverage` of its area, avoiding `keep_out`
/// rectangles (metres).
void posters(cv::Mat& img, cv::RNG& rng, double texel_m, double coverage, const std::vector<cv::Rect2d>& keep_out = {});
/// Floor tiles of `tile_m` with grout lines and per-tile shade variation.
void tiles(cv::Mat& img, cv::RNG& rng, double texel_m, double tile_m, double contrast);
/// Wood-like grain stripes along the s axis.
void grain(cv::Mat& img, cv::RNG& rng, double texel_m, double contrast);
/// Paints rectangle `r` (metres) with `base` plus very faint low-frequency shading only: a
/// blank area where (almost) nothing is detectable.
void blank(cv::Mat& img, cv::RNG& rng, double texel_m, const cv::Rect2d& r, const cv::Scalar& base);

}  // namespace tex

}  // namespace rgbdvo::synth
