#include "drivers/synth_sequence.hpp"

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace rgbdvo::synth {

std::string SequenceOptions::validate() const {
  std::ostringstream os;
  if (frames < 0 || frames > 1000000) os << "frames = " << frames << ": must be in [0, 1000000] (0 = scenario default)";
  else if (threads < 0 || threads > 64) os << "threads = " << threads << ": must be in [0, 64] (0 = automatic)";
  else if (aa_grid < 1 || aa_grid > 8) os << "aa_grid = " << aa_grid << ": must be in [1, 8]";
  else if (motion_blur_ms > 100) os << "motion_blur_ms = " << motion_blur_ms << ": must be at most 100 (one frame is 33 ms)";
  else if (std::string err = camera.validate(); !err.empty()) os << err;
  else if (!(depth.min_m > 0 && depth.max_m > depth.min_m)) os << "depth.min_m = " << depth.min_m << ", depth.max_m = " << depth.max_m << ": expected 0 < min < max";
  else if (!(depth.sigma_coeff >= 0) || !(depth.disparity_step_px >= 0) || !(depth.baseline_m > 0)) os << "depth model: sigma_coeff and disparity_step_px must be >= 0, baseline_m > 0";
  return os.str();
}

namespace {
const SequenceOptions& checked(const SequenceOptions& o) {
  if (std::string err = o.validate(); !err.empty()) throw std::invalid_argument("synthetic sequence: " + err);
  return o;
}
}  // namespace

namespace {
// The renderer exposes every row at the frame's time.
CameraIntrinsics globalShutter(CameraIntrinsics c) {
  c.rolling_shutter_ms = 0;
  return c;
}
}  // namespace

Sequence::Sequence(const std::string& name, const SequenceOptions& opt)
    : scenario_(name, checked(opt).seed), opt_(opt), scene_(scenario_.buildScene()), rays_(globalShutter(opt.camera)) {
  frames_ = opt.frames > 0 ? opt.frames : scenario_.info().default_frames;
  threads_ = opt.threads > 0 ? opt.threads : static_cast<int>(std::max(1u, std::min(2u, std::thread::hardware_concurrency())));
  blur_ms_ = opt.motion_blur_ms >= 0 ? opt.motion_blur_ms : scenario_.info().motion_blur_ms;
  noise_seed_ = mix64(opt.seed ^ 0x0153C0DEull ^ std::hash<std::string>{}(name));
}

Eigen::Isometry3d Sequence::pose(int i) const { return scenario_.pose(frameTime(i)); }

void Sequence::renderClean(int i, RenderedView& out) const {
  if (i < 0 || i >= frames_) throw std::out_of_range("synthetic frame " + std::to_string(i) + ": expected 0.." + std::to_string(frames_ - 1));
  RenderOptions ro;
  ro.threads = threads_;
  ro.aa_grid = opt_.aa_grid;
  renderView(scene_, rays_, pose(i), ro, out);
}

double Sequence::texturedFraction(int i) const {
  RenderedView v;
  RenderOptions ro;
  ro.threads = threads_;
  ro.aa_grid = 1;
  const Eigen::Isometry3d T = pose(i);
  renderView(scene_, rays_, T, ro, v);
  long textured = 0;
  for (int y = 0; y < v.surface.rows; ++y)
    for (int x = 0; x < v.surface.cols; ++x) {
      const int id = v.surface.at<uint16_t>(y, x) - 1;
      if (id < 0) continue;
      const Eigen::Vector3d p = T * (rays_.ray(x, y) * v.depth_m.at<float>(y, x));
      const Eigen::Vector2d sr = scene_.surfaceCoords(id, p);
      if (!scene_.isBlank(id, sr.x(), sr.y())) ++textured;
    }
  return static_cast<double>(textured) / (static_cast<double>(v.surface.total()));
}

Frame Sequence::frame(int i) const {
  // Per-thread scratch: fresh 10 MB of buffers per frame would cost page faults every frame.
  thread_local RenderedView view;
  renderClean(i, view);
  const double t = frameTime(i);
  cv::Mat radiance = view.radiance;
  if (blur_ms_ > 0) {
    // Rotational blur over [t - T/2, t + T/2]: one sample per ~1.5 px of image motion, at most 12.
    const double half = 0.5 * blur_ms_ * 1e-3;
    const Eigen::Matrix3d R_mid = pose(i).linear();
    const Eigen::Matrix3d R_a = scenario_.pose(std::max(0.0, t - half)).linear(), R_b = scenario_.pose(t + half).linear();
    const double angle = Eigen::AngleAxisd(R_a.transpose() * R_b).angle();
    const int n = std::min(12, static_cast<int>(std::ceil(angle * camera().fx / 1.5)) + 1);
    if (n >= 3) radiance = rotationalBlur(view.radiance, camera(), R_mid.transpose() * R_a, R_mid.transpose() * R_b, n, threads_);
  }
  ColourModel cm = opt_.colour;
  cm.enabled = cm.enabled && opt_.noise;
  DepthModel dm = opt_.depth;
  dm.enabled = dm.enabled && opt_.noise;
  Frame f;
  f.seq = static_cast<uint64_t>(i);
  f.utime = frameUtime(i);
  f.rgb = simulateColour(radiance, opt_.exposure ? scenario_.exposureGain(t) : 1.0, cm, noise_seed_, static_cast<uint64_t>(i), threads_);
  f.depth = simulateDepth(view, camera(), dm, noise_seed_, static_cast<uint64_t>(i), threads_);
  f.source_name = "synth:" + scenario_.info().name + " frame " + std::to_string(i);
  return f;
}

// ------------------------------------------------------------------------------------------
namespace {

std::string stamp(int64_t utime) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6f", static_cast<double>(utime) * 1e-6);
  return b;
}

void writeText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p);
  if (!out) throw std::runtime_error(p.string() + ": cannot open for writing");
  out << text;
  if (!out) throw std::runtime_error(p.string() + ": write failed");
}

}  // namespace

void writeTumFolder(const Sequence& seq, const std::string& dir_s, const std::function<void(int, int)>& progress) {
  namespace fs = std::filesystem;
  const fs::path dir(dir_s);
  std::error_code ec;
  fs::create_directories(dir / "rgb", ec);
  fs::create_directories(dir / "depth", ec);
  if (!fs::is_directory(dir / "rgb") || !fs::is_directory(dir / "depth"))
    throw std::runtime_error(dir_s + ": cannot create rgb/ and depth/ folders" + (ec ? " (" + ec.message() + ")" : ""));

  const ScenarioInfo& info = seq.scenario().info();
  const std::string head = "# synthetic scenario '" + info.name + "', seed " + std::to_string(seq.options().seed) + " (rgbdvo synth)\n";
  std::ostringstream rgb_txt, depth_txt, assoc;
  rgb_txt << "# color images\n" << head << "# timestamp filename\n";
  depth_txt << "# depth maps\n" << head << "# timestamp filename\n";

  const std::vector<int> png{cv::IMWRITE_PNG_COMPRESSION, 1};
  std::future<void> pending;
  for (int i = 0; i < seq.size(); ++i) {
    Frame f = seq.frame(i);
    const std::string t = stamp(f.utime);
    const std::string rgb_rel = "rgb/" + t + ".png", depth_rel = "depth/" + t + ".png";
    rgb_txt << t << " " << rgb_rel << "\n";
    depth_txt << t << " " << depth_rel << "\n";
    assoc << t << " " << rgb_rel << " " << t << " " << depth_rel << "\n";
    if (pending.valid()) pending.get();
    // Encode the PNGs of frame i while frame i + 1 renders.
    pending = std::async(std::launch::async, [dir, rgb_rel, depth_rel, png, rgb = std::move(f.rgb), depth = std::move(f.depth)] {
      if (!cv::imwrite((dir / rgb_rel).string(), rgb, png)) throw std::runtime_error((dir / rgb_rel).string() + ": cannot write PNG");
      if (!cv::imwrite((dir / depth_rel).string(), depth, png)) throw std::runtime_error((dir / depth_rel).string() + ": cannot write PNG");
    });
    if (progress) progress(i + 1, seq.size());
  }
  if (pending.valid()) pending.get();

  writeText(dir / "rgb.txt", rgb_txt.str());
  writeText(dir / "depth.txt", depth_txt.str());
  writeText(dir / "associations.txt", assoc.str());
  writeTumTrajectory((dir / "groundtruth.txt").string(), seq.groundTruth());

  const CameraIntrinsics& c = seq.camera();
  std::ostringstream cam;
  cam.precision(10);
  cam << "# camera of the synthetic sequence (rgbdvo synth); read by loadCameraFile\ncamera:\n"
      << "  fx: " << c.fx << "\n  fy: " << c.fy << "\n  cx: " << c.cx << "\n  cy: " << c.cy << "\n  width: " << c.width << "\n  height: " << c.height
      << "\n  depth_scale: " << c.depth_scale << "\n  rolling_shutter_ms: " << c.rolling_shutter_ms << "\n";
  if (c.hasDistortion())
    cam << "  distortion: [" << c.distortion[0] << ", " << c.distortion[1] << ", " << c.distortion[2] << ", " << c.distortion[3] << ", " << c.distortion[4] << "]\n";
  writeText(dir / "camera.yaml", cam.str());

  std::ostringstream meta;
  meta << "# how this folder was made (rgbdvo synth); frames are [begin, end) indices into rgb.txt\n"
       << "scenario: " << info.name << "\nseed: " << seq.options().seed << "\nframes: " << seq.size() << "\n"
       << "hard_segment: [" << info.hard.begin << ", " << info.hard.end << "]\n"
       << "hard_what: \"" << info.hard_what << "\"\n"
       << "motion_blur_ms: " << seq.motionBlurMs() << "\nnoise: " << (seq.options().noise ? "true" : "false") << "\n"
       << "depth_sigma_coeff: " << seq.options().depth.sigma_coeff << "  # sigma_z = coeff * z^2 before disparity quantisation\n";
  writeText(dir / "synth.yaml", meta.str());
}

}  // namespace rgbdvo::synth
