// TUM RGB-D folder replay. The lists are read and associated once at open (fatal problems throw
// SourceError there); images are loaded frame by frame in next(), and a frame whose images are
// missing or unusable comes back as kBadFrame with a one-line reason, so the caller can count and
// skip it. See drivers/README_tum.md.
#include "drivers/tum_source.hpp"

#include "drivers/image_file.hpp"

#include "config/config.hpp"
#include "core/metrics.hpp"
#include "core/text.hpp"

#include <opencv2/imgcodecs.hpp>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace rgbdvo {

namespace {

namespace fs = std::filesystem;

constexpr double kMaxDtS = 0.02;  // TUM associate.py's default --max_difference

/// One image of a list: stamp (seconds), its text as written, the path as written, where it was listed.
struct ListEntry {
  double t_s = 0;
  std::string stamp_text;
  std::string path;
  int line = 0;
};

/// An associated rgb/depth pair, with the list positions for messages.
struct FramePair {
  double t_rgb_s = 0;
  std::string rgb, depth;
  std::string where;  ///< "associations.txt:5" or "rgb.txt:5 / depth.txt:7"
  double t_depth_s = 0;
};

std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ' ' || c == '\t' || c == ',' || c == '\r') {
      if (!cur.empty()) out.push_back(std::move(cur)), cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(std::move(cur));
  return out;
}

bool parseStamp(const std::string& s, double& t) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  t = std::strtod(s.c_str(), &end);
  return end && *end == '\0' && errno != ERANGE && std::isfinite(t);
}

/// Reads a list file line by line: calls `row(fields, lineno)` for each non-comment line.
template <class Row>
void readLines(const fs::path& file, Row row) {
  if (const std::string why = regularFileProblem(file.string()); !why.empty()) throw SourceError(file.string() + ": " + why);
  std::ifstream in(file, std::ios::binary);
  if (!in) throw SourceError(file.string() + ": cannot open for reading: " + std::strerror(errno));
  std::string line;
  int lineno = 0;
  for (;;) {
    const LineRead lr = readLineBounded(in, line);
    if (lr == LineRead::kEof) break;
    ++lineno;
    if (lr == LineRead::kError) throw SourceError(file.string() + ":" + std::to_string(lineno) + ": read error");
    if (lr == LineRead::kTooLong)
      throw SourceError(file.string() + ":" + std::to_string(lineno) + ": line longer than " +
                        std::to_string(kMaxInputLineBytes) + " bytes, expected a TUM list");
    if (lineno == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // UTF-8 byte order mark
    const auto first = line.find_first_not_of(" \t\r,");
    if (first == std::string::npos || line[first] == '#') continue;
    row(splitFields(line), lineno);
  }
  if (in.bad()) throw SourceError(file.string() + ": read error after line " + std::to_string(lineno));
}

/// Fatal unless stamps increase strictly down the list.
void checkOrder(const fs::path& file, const std::string& name, int lineno, double t, const std::string& text,
                const ListEntry* prev) {
  if (!prev) return;
  if (t < prev->t_s)
    throw SourceError(file.string() + ":" + std::to_string(lineno) + ": timestamp " + escapeForMessage(text, 40) +
                      " goes backwards (previous " + escapeForMessage(prev->stamp_text, 40) + ")");
  if (t == prev->t_s)
    throw SourceError(file.string() + ":" + std::to_string(lineno) + ": timestamp " + escapeForMessage(text, 40) + " repeats line " +
                      std::to_string(prev->line) + ", expected increasing timestamps in " + name);
}

std::vector<ListEntry> readList(const fs::path& file) {
  const std::string name = file.filename().string();
  std::vector<ListEntry> out;
  readLines(file, [&](const std::vector<std::string>& f, int lineno) {
    ListEntry e;
    if (f.size() != 2 || !parseStamp(f[0], e.t_s))
      throw SourceError(file.string() + ":" + std::to_string(lineno) + ": expected '<timestamp> <path>'");
    checkOrder(file, name, lineno, e.t_s, f[0], out.empty() ? nullptr : &out.back());
    e.stamp_text = f[0];
    e.path = f[1];
    e.line = lineno;
    out.push_back(std::move(e));
  });
  if (out.empty()) throw SourceError(file.string() + ": no entries, expected lines '<timestamp> <path>'");
  return out;
}

/// First folder of a relative path ("rgb/1.png" -> "rgb").
std::string firstComponent(const std::string& p) {
  const fs::path path(p);
  return path.begin() == path.end() ? std::string() : path.begin()->string();
}

std::vector<FramePair> readAssociations(const fs::path& file) {
  const std::string name = file.filename().string();
  std::vector<FramePair> out;
  std::vector<ListEntry> stamps;  // rgb stamps, for the order check
  bool depth_first = false;
  readLines(file, [&](const std::vector<std::string>& f, int lineno) {
    double t0 = 0, t1 = 0;
    if (f.size() != 4 || !parseStamp(f[0], t0) || !parseStamp(f[2], t1))
      throw SourceError(file.string() + ":" + std::to_string(lineno) +
                        ": expected '<t_rgb> <rgb path> <t_depth> <depth path>'");
    // associate.py writes its first list first; `associate.py depth.txt rgb.txt` gives depth first.
    if (out.empty()) depth_first = firstComponent(f[1]) == "depth" && firstComponent(f[3]) == "rgb";
    const size_t r = depth_first ? 2 : 0, d = depth_first ? 0 : 2;
    const double t_rgb = depth_first ? t1 : t0, t_depth = depth_first ? t0 : t1;
    checkOrder(file, name, lineno, t_rgb, f[r], stamps.empty() ? nullptr : &stamps.back());
    stamps.push_back({t_rgb, f[r], f[r + 1], lineno});
    out.push_back({t_rgb, f[r + 1], f[d + 1], name + ":" + std::to_string(lineno), t_depth});
  });
  if (out.empty())
    throw SourceError(file.string() + ": no entries, expected lines '<t_rgb> <rgb path> <t_depth> <depth path>'");
  return out;
}

std::string rangeText(const std::vector<ListEntry>& l) {
  return std::to_string(l.size()) + " stamps, " + escapeForMessage(l.front().stamp_text, 40) + " .. " +
         escapeForMessage(l.back().stamp_text, 40);
}

/// True when `p` exists (a dangling symlink or a symlink loop counts: it is there and broken,
/// which must be reported, not taken for absence). Other stat errors throw.
bool present(const fs::path& p) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(p, ec);
  if (ec && ec != std::errc::no_such_file_or_directory)
    throw SourceError(p.string() + ": " + ec.message());
  return fs::exists(st);
}

std::vector<FramePair> associateLists(const fs::path& dir, std::string& how) {
  const fs::path rgb_file = dir / "rgb.txt", depth_file = dir / "depth.txt";
  if (!present(rgb_file) || !present(depth_file))
    throw SourceError(dir.string() + ": no " + (present(rgb_file) ? "depth.txt" : "rgb.txt") +
                      ", expected a TUM folder with rgb.txt and depth.txt, or associations.txt");
  const auto rgb = readList(rgb_file);
  const auto depth = readList(depth_file);
  std::vector<double> tr, td;
  tr.reserve(rgb.size()), td.reserve(depth.size());
  for (const auto& e : rgb) tr.push_back(e.t_s);
  for (const auto& e : depth) td.push_back(e.t_s);
  const IndexPairs m = associateGreedy(tr, td, kMaxDtS);
  if (m.empty())
    throw SourceError(dir.string() + ": no rgb/depth pair within 0.02 s (rgb.txt: " + rangeText(rgb) +
                      "; depth.txt: " + rangeText(depth) + ")");
  std::vector<FramePair> out;
  out.reserve(m.size());
  for (const auto& [i, j] : m)
    out.push_back({rgb[i].t_s, rgb[i].path, depth[j].path,
                   "rgb.txt:" + std::to_string(rgb[i].line) + " / depth.txt:" + std::to_string(depth[j].line), depth[j].t_s});
  how = "associated from rgb.txt (" + std::to_string(rgb.size()) + ") and depth.txt (" + std::to_string(depth.size()) +
        ") within 0.02 s";
  return out;
}

// The TUM sensor a folder's name names ("rgbd_dataset_freiburg1_xyz", "tum_fr1_rpy"): the
// preset of its calibration, or "" when the name names none (or more than one).
std::string tumSensorOf(const fs::path& dir) {
  fs::path d = dir;
  if (d.filename().empty()) d = d.parent_path();
  std::string name = d.filename().string();
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::string found;
  for (const char* stem : {"freiburg", "fr"}) {
    for (size_t at = name.find(stem); at != std::string::npos; at = name.find(stem, at + 1)) {
      const size_t digit = at + std::strlen(stem);
      const bool starts = at == 0 || !std::isalnum(static_cast<unsigned char>(name[at - 1]));
      const bool one_digit = digit < name.size() && name[digit] >= '1' && name[digit] <= '3' &&
                             (digit + 1 == name.size() || !std::isalnum(static_cast<unsigned char>(name[digit + 1])));
      if (!starts || !one_digit) continue;
      const std::string preset = std::string("tum_fr") + name[digit];
      if (!found.empty() && found != preset) return "";
      found = preset;
    }
  }
  return found;
}

// ETH3D's calibration.txt: one line "fx fy cx cy" of the (undistorted) images. It gives no
// size, so the size is that of the first listed colour image; depth is TUM's 5000 per metre, and
// the benchmark's cameras have a global shutter.
CameraIntrinsics readEth3dCalibration(const fs::path& file, const fs::path& first_rgb) {
  std::vector<double> v;
  readLines(file, [&](const std::vector<std::string>& f, int lineno) {
    double x[4];
    if (!v.empty() || f.size() != 4 || !parseStamp(f[0], x[0]) || !parseStamp(f[1], x[1]) || !parseStamp(f[2], x[2]) ||
        !parseStamp(f[3], x[3]))
      throw SourceError(file.string() + ":" + std::to_string(lineno) + ": expected one line 'fx fy cx cy' (ETH3D calibration)");
    v.assign(x, x + 4);
  });
  if (v.empty()) throw SourceError(file.string() + ": empty, expected one line 'fx fy cx cy' (ETH3D calibration)");
  CameraIntrinsics c;
  c.fx = v[0], c.fy = v[1], c.cx = v[2], c.cy = v[3];
  c.rolling_shutter_ms = 0.0;
  std::string why;
  const cv::Mat first = readImageFile(first_rgb.string(), ImageRead::kUnchanged, &why);
  if (first.empty())
    throw SourceError(file.string() + ": gives no image size and the first colour image " + first_rgb.string() +
                      ": " + why + ", expected a readable image (or give a camera file with width and height)");
  c.width = first.cols, c.height = first.rows;
  if (const std::string e = c.validate(); !e.empty()) throw SourceError(file.string() + ": " + e);
  return c;
}

CameraIntrinsics chooseCamera(const fs::path& dir, const SourceOptions& opt, const fs::path& first_rgb, std::string& how) {
  if (!opt.camera_file.empty() && !opt.camera_preset.empty())
    throw SourceError("camera: both a preset ('" + opt.camera_preset + "') and a file ('" + opt.camera_file +
                      "') given, expected one");
  try {
    if (!opt.camera_file.empty()) {
      how = opt.camera_file;
      return loadCameraFile(opt.camera_file);
    }
    if (!opt.camera_preset.empty()) {
      how = "preset " + opt.camera_preset;
      return CameraIntrinsics::preset(opt.camera_preset);
    }
    const fs::path own = dir / "camera.yaml";
    if (present(own)) {
      how = own.string();
      return loadCameraFile(own.string());
    }
  } catch (const SourceError&) {
    throw;
  } catch (const std::exception& e) {
    throw SourceError(e.what());
  }
  if (const fs::path eth3d = dir / "calibration.txt"; present(eth3d)) {
    CameraIntrinsics c = readEth3dCalibration(eth3d, first_rgb);
    how = eth3d.string() + " (ETH3D, " + std::to_string(c.width) + "x" + std::to_string(c.height) + " from the first image)";
    return c;
  }
  // A folder of one of TUM's sensors: its published pinhole (focal lengths and principal point).
  // The distortion terms are left out: the images and the registered depth are used as they
  // were recorded, not undistorted, and on both shared fr1 subsets the pinhole alone gave the
  // lower ATE (README_tum.md).
  if (const std::string sensor = tumSensorOf(dir); !sensor.empty()) {
    CameraIntrinsics c = CameraIntrinsics::preset(sensor);
    c.distortion.fill(0.0);
    how = sensor + " pinhole (the folder's name)";
    return c;
  }
  how = "ros_default";
  return CameraIntrinsics::preset("ros_default");
}

std::string sizeText(const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); }

class TumSource final : public FrameSource {
 public:
  TumSource(fs::path root, std::vector<FramePair> pairs, CameraIntrinsics cam, std::string desc)
      : root_(std::move(root)), pairs_(std::move(pairs)), camera_(cam), desc_(std::move(desc)) {}

  SourceItem next() override {
    SourceItem item;
    if (index_ >= pairs_.size()) {
      item.kind = SourceItem::Kind::kEnd;
      return item;
    }
    const FramePair& p = pairs_[index_];
    item.frame.seq = index_++;
    item.frame.utime = std::llround(p.t_rgb_s * 1e6);
    item.frame.depth_utime = std::llround(p.t_depth_s * 1e6);
    item.frame.source_name = p.rgb + " + " + p.depth;
    std::string err;
    try {
      err = load(p, item.frame);
    } catch (const std::exception& e) {  // cv::Exception, bad_alloc on absurd image headers
      err = "frame " + std::to_string(item.frame.seq) + " (" + p.where + "): cannot load: " + firstLine(e.what());
    }
    if (!err.empty()) {
      item.kind = SourceItem::Kind::kBadFrame;
      item.error = err;
      item.frame.rgb.release();
      item.frame.depth.release();
      return item;
    }
    item.kind = SourceItem::Kind::kFrame;
    return item;
  }

  CameraIntrinsics camera() const override { return camera_; }
  std::string describe() const override { return desc_; }
  int64_t frameCount() const override { return static_cast<int64_t>(pairs_.size()); }

 private:
  static std::string firstLine(const std::string& s) {
    std::string o = s.substr(0, s.find('\n'));
    while (!o.empty() && (o.back() == '\r' || o.back() == ' ')) o.pop_back();
    return o;
  }

  fs::path resolve(const std::string& p) const {
    const fs::path path(p);
    return path.is_absolute() ? path : root_ / path;
  }

  /// Empty when the frame loaded; else the one-line reason.
  std::string load(const FramePair& p, Frame& f) const {
    const fs::path rgb_path = resolve(p.rgb), depth_path = resolve(p.depth);
    std::error_code ec;
    for (const auto& path : {rgb_path, depth_path}) {
      if (!fs::exists(path, ec)) return path.string() + ": no such file (listed at " + p.where + ")";
      if (!fs::is_regular_file(path, ec)) return path.string() + ": not a regular file (listed at " + p.where + ")";
    }
    std::string why;
    f.rgb = readImageFile(rgb_path.string(), ImageRead::kColour, &why);
    if (f.rgb.empty()) return rgb_path.string() + ": " + why + " (listed at " + p.where + ")";
    f.depth = readImageFile(depth_path.string(), ImageRead::kUnchanged, &why);
    if (f.depth.empty()) return depth_path.string() + ": " + why + " (listed at " + p.where + ")";
    if (f.depth.depth() == CV_8U || f.depth.depth() == CV_8S)
      return depth_path.string() + ": 8-bit depth, expected 16-bit (CV_16UC1)";
    if (f.depth.type() != CV_16UC1)
      return depth_path.string() + ": depth has " + std::to_string(f.depth.channels()) + " channel(s) of OpenCV depth " +
             std::to_string(f.depth.depth()) + ", expected 16-bit single-channel (CV_16UC1)";
    if (f.depth.size() != f.rgb.size())
      return depth_path.string() + ": depth " + sizeText(f.depth) + " does not match rgb " + sizeText(f.rgb) + " (" +
             rgb_path.string() + ")";
    if (f.rgb.cols != camera_.width || f.rgb.rows != camera_.height)
      return rgb_path.string() + ": frame " + sizeText(f.rgb) + " does not match camera " + std::to_string(camera_.width) +
             "x" + std::to_string(camera_.height) + " (give a camera file with width and height)";
    return {};
  }

  fs::path root_;
  std::vector<FramePair> pairs_;
  CameraIntrinsics camera_;
  std::string desc_;
  size_t index_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> makeTumSource(const std::string& dir_or_file, const SourceOptions& opt) {
  if (dir_or_file.empty()) throw SourceError("tum: no folder given, expected tum:DIR or tum:DIR/associations.txt");
  const fs::path arg(dir_or_file);
  std::error_code ec;
  if (!fs::exists(arg, ec)) throw SourceError("tum:" + dir_or_file + ": no such folder");
  fs::path root;
  std::vector<FramePair> pairs;
  std::string how;
  if (fs::is_directory(arg, ec)) {
    root = arg;
    fs::path assoc;
    for (const char* name : {"associations.txt", "associate.txt", "associated.txt"})
      if (present(root / name)) {
        assoc = root / name;
        break;
      }
    if (!assoc.empty()) {
      pairs = readAssociations(assoc);
      how = "from " + assoc.filename().string();
    } else {
      pairs = associateLists(root, how);
    }
  } else if (fs::is_regular_file(arg, ec)) {
    root = arg.has_parent_path() ? arg.parent_path() : fs::path(".");
    pairs = readAssociations(arg);
    how = "from " + arg.filename().string();
  } else {
    throw SourceError("tum:" + dir_or_file + ": neither a folder nor an associations file");
  }
  std::string cam_how;
  const fs::path first_rgb = fs::path(pairs.front().rgb).is_absolute() ? fs::path(pairs.front().rgb) : root / pairs.front().rgb;
  const CameraIntrinsics cam = chooseCamera(root, opt, first_rgb, cam_how);
  const std::string desc =
      "tum:" + dir_or_file + " (" + std::to_string(pairs.size()) + " frames " + how + "; camera " + cam_how + ")";
  return std::make_unique<TumSource>(root, std::move(pairs), cam, desc);
}

}  // namespace rgbdvo
