// OpenNI2 frame source (live device or .oni recording) and the .oni recorder.
//
// The only file of rgbdvo that includes OpenNI.h. Facts it relies on (Debian's libOpenNI2 2.2):
// - libOpenNI2 loads every lib*.so.0 from OpenNI2/Drivers/ beside itself, unless an OpenNI.ini
//   sets [Drivers] Repository=; with no device, initialize() succeeds and Device::open(ANY)
//   fails with "DeviceOpen using default: no devices found".
// - A stream keeps only its latest frame: a slow reader loses frames. Playback at speed -1 is
//   "manual": the player reads the next record only when waitForAnyStream finds no frame, so
//   it hands out every frame, as fast as the reader takes them.
// - openni::Recorder writes each stream's timestamps relative to its first recorded frame.
// - Debian's DummyDevice crashes when a stream is destroyed within ~30 ms of stopping it, so
//   live streams get a short pause between stop() and destroy().
#include "drivers/openni2/openni2_source.hpp"

#include "config/config.hpp"

#include <OpenNI.h>
#include <dlfcn.h>
#include <link.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

namespace rgbdvo {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// .oni header: says why OpenNI2 refuses a file (it often gives no reason). The layout: magic
// "NI10", version (4 bytes), maxTimestamp (uint64 little endian) at offset 8.
std::string describeOniHeaderBytes(const unsigned char* h, size_t n) {
  if (n < 4) return "the file has " + std::to_string(n) + " bytes, too short for an .oni header";
  if (std::memcmp(h, "NI10", 4) != 0) {
    std::string magic;
    for (int i = 0; i < 4; ++i) magic += std::isprint(h[i]) ? static_cast<char>(h[i]) : '?';
    return "it is not an .oni recording (magic '" + magic + "', expected 'NI10')";
  }
  if (n < 20) return "its header is truncated (" + std::to_string(n) + " of 20 bytes)";
  uint64_t max_ts = 0;
  std::memcpy(&max_ts, h + 8, sizeof(max_ts));
  const std::string version = std::to_string(h[4]) + "." + std::to_string(h[5]) + "." + std::to_string(h[6]) + "." + std::to_string(h[7]);
  if (max_ts == 0) return "the recording is empty (header version " + version + ", maxTimestamp 0: no frames were recorded)";
  return "header version " + version + ", maxTimestamp " + std::to_string(max_ts) + " us";
}


namespace {

constexpr int kFirstFrameTimeoutMs = 5000;  // Kinect/Xtion take 1-3 s to deliver the first frame
constexpr int kWaitSliceMs = 100;           // how often a blocked next() looks at the unplug flag
constexpr int kStopToDestroyMs = 50;        // see the DummyDevice note above

// ---------------------------------------------------------------------------------------------
// Small helpers

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

/// OpenNI's extended error on one line ("" when it gave none).
std::string oniError() {
  std::string raw = openni::OpenNI::getExtendedError(), out;
  std::istringstream is(raw);
  for (std::string line; std::getline(is, line);) {
    line = trim(line);
    if (line.empty()) continue;
    out += (out.empty() ? "" : "; ") + line;
  }
  return out;
}
std::string oniReason() {
  const std::string e = oniError();
  return e.empty() ? "OpenNI2 gave no reason" : "OpenNI2: " + e;
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : sep) + s;
  return out;
}

bool endsWithNoCase(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  for (size_t i = 0; i < suffix.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + i])) != std::tolower(static_cast<unsigned char>(suffix[i])))
      return false;
  return true;
}

const char* formatName(openni::PixelFormat f) {
  switch (f) {
    case openni::PIXEL_FORMAT_DEPTH_1_MM: return "1mm";
    case openni::PIXEL_FORMAT_DEPTH_100_UM: return "100um";
    case openni::PIXEL_FORMAT_SHIFT_9_2: return "shift9.2";
    case openni::PIXEL_FORMAT_SHIFT_9_3: return "shift9.3";
    case openni::PIXEL_FORMAT_RGB888: return "rgb888";
    case openni::PIXEL_FORMAT_YUV422: return "yuv422";
    case openni::PIXEL_FORMAT_GRAY8: return "gray8";
    case openni::PIXEL_FORMAT_GRAY16: return "gray16";
    case openni::PIXEL_FORMAT_JPEG: return "jpeg";
    case openni::PIXEL_FORMAT_YUYV: return "yuyv";
  }
  return "unknown";
}

std::string modeName(const openni::VideoMode& m) {
  return std::to_string(m.getResolutionX()) + "x" + std::to_string(m.getResolutionY()) + "@" + std::to_string(m.getFps()) + " " +
         formatName(m.getPixelFormat());
}

// ---------------------------------------------------------------------------------------------
// OpenNI lifetime: initialised while at least one source (or recorder) is open.

std::mutex g_runtime_mu;
int g_runtime_refs = 0;

std::vector<std::string> driverFiles();

// OpenNI::shutdown() unloads the drivers, but a driver's own thread (libOniFile's player thread
// in particular) can still be finishing then: it would run in unmapped code (a rare SIGSEGV
// after a playback closes, seen about once in a hundred test runs on a loaded machine). Loading
// each driver once more with RTLD_NODELETE keeps it mapped until the process exits. It also
// lets LeakSanitizer name the drivers' leaks at exit (tools/sanitize/lsan.supp) rather than
// report them from an <unknown module>.
void keepDriversMapped() {
  static bool done = false;
  if (done) return;
  done = true;
  for (const std::string& f : driverFiles()) ::dlopen(f.c_str(), RTLD_LAZY | RTLD_NODELETE);
}

class OpenniRuntime {
 public:
  OpenniRuntime() {
    std::lock_guard<std::mutex> lock(g_runtime_mu);
    if (g_runtime_refs == 0) keepDriversMapped();
    if (g_runtime_refs == 0 && openni::OpenNI::initialize() != openni::STATUS_OK) {
      const std::string lib = openni2LibraryPath();
      throw SourceError("openni2: OpenNI::initialize failed (" + oniReason() + "); libOpenNI2 is " +
                        (lib.empty() ? std::string("unknown") : lib) + ", drivers are looked for in " +
                        join(openni2DriverFolders(), ", "));
    }
    ++g_runtime_refs;
  }
  ~OpenniRuntime() {
    std::lock_guard<std::mutex> lock(g_runtime_mu);
    if (--g_runtime_refs == 0) openni::OpenNI::shutdown();
  }
  OpenniRuntime(const OpenniRuntime&) = delete;
  OpenniRuntime& operator=(const OpenniRuntime&) = delete;
};

// ---------------------------------------------------------------------------------------------
// The spec

struct ModeRequest {
  int w = 640, h = 480, fps = 30;
  bool given = false;
  std::string str() const { return std::to_string(w) + "x" + std::to_string(h) + "@" + std::to_string(fps); }
};

enum class DepthUnit { kAuto, k1mm, k100um };

struct Spec {
  std::string text;    // "openni2:..." for messages
  std::string target;  // "" = first device
  bool is_file = false;
  ModeRequest depth, color;
  DepthUnit depth_unit = DepthUnit::kAuto;
  bool registration = true, sync = true;
  double speed = 1.0;
  int timeout_ms = 2000;
  bool reconnect = false;
  double reconnect_timeout_s = 0;
  double max_pair_gap_ms = -1;  // < 0: half a frame period
};

bool parseBool(const std::string& v, bool* out) {
  if (v == "on" || v == "1" || v == "true" || v == "yes") return *out = true, true;
  if (v == "off" || v == "0" || v == "false" || v == "no") return *out = false, true;
  return false;
}

bool parseDouble(const std::string& v, double* out) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || !end || *end != '\0' || !std::isfinite(x)) return false;
  *out = x;
  return true;
}

Spec parseSpec(const std::string& arg, const SourceOptions& opt) {
  Spec s;
  s.text = "openni2:" + arg;
  s.speed = opt.playback_speed;
  s.reconnect = opt.reconnect;
  const auto q = arg.find('?');
  s.target = arg.substr(0, q);
  const std::string query = q == std::string::npos ? "" : arg.substr(q + 1);
  const std::string known = "depth, depth_format, color, registration, sync, speed, timeout_ms, reconnect, reconnect_timeout_s, max_pair_gap_ms";
  std::istringstream is(query);
  for (std::string kv; std::getline(is, kv, '&');) {
    if (kv.empty()) continue;
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw SourceError(s.text + ": option '" + kv + "' has no value, expected key=value (keys: " + known + ")");
    const std::string key = kv.substr(0, eq), val = kv.substr(eq + 1);
    auto bad = [&](const std::string& expected) {
      return SourceError(s.text + ": " + key + "=" + val + ": expected " + expected);
    };
    if (key == "depth" || key == "color" || key == "colour") {
      ModeRequest m;
      char tail = 0;
      if (std::sscanf(val.c_str(), "%dx%d@%d%c", &m.w, &m.h, &m.fps, &tail) != 3 || m.w <= 0 || m.h <= 0 || m.fps <= 0)
        throw bad("WIDTHxHEIGHT@FPS, e.g. 640x480@30");
      m.given = true;
      (key == "depth" ? s.depth : s.color) = m;
    } else if (key == "depth_format") {
      if (val == "1mm") s.depth_unit = DepthUnit::k1mm;
      else if (val == "100um") s.depth_unit = DepthUnit::k100um;
      else if (val == "auto") s.depth_unit = DepthUnit::kAuto;
      else throw bad("1mm, 100um or auto");
    } else if (key == "registration") {
      if (!parseBool(val, &s.registration)) throw bad("on or off");
    } else if (key == "sync") {
      if (!parseBool(val, &s.sync)) throw bad("on or off");
    } else if (key == "reconnect") {
      if (!parseBool(val, &s.reconnect)) throw bad("on or off");
    } else if (key == "speed") {
      if (!parseDouble(val, &s.speed)) throw bad("a number (1 = recorded rate, 0 or -1 = as fast as read)");
    } else if (key == "timeout_ms") {
      double t;
      if (!parseDouble(val, &t) || t < 1 || t > 3.6e6) throw bad("milliseconds in [1, 3600000]");
      s.timeout_ms = static_cast<int>(t);
    } else if (key == "reconnect_timeout_s") {
      if (!parseDouble(val, &s.reconnect_timeout_s) || s.reconnect_timeout_s < 0) throw bad("seconds >= 0 (0 = wait forever)");
    } else if (key == "max_pair_gap_ms") {
      if (!parseDouble(val, &s.max_pair_gap_ms) || s.max_pair_gap_ms <= 0) throw bad("milliseconds > 0");
    } else {
      throw SourceError(s.text + ": unknown option '" + key + "' (known: " + known + ")");
    }
  }
  std::error_code ec;
  s.is_file = endsWithNoCase(s.target, ".oni") || fs::is_regular_file(s.target, ec);
  if (s.is_file) {
    if (!fs::exists(s.target, ec)) throw SourceError(s.text + ": no such recording '" + s.target + "'");
    if (!fs::is_regular_file(s.target, ec)) throw SourceError(s.text + ": '" + s.target + "' is not a regular file, expected an .oni recording");
    s.target = fs::absolute(s.target, ec).string();
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
// .oni header: says why OpenNI2 refuses a file (it often gives no reason).

std::string describeOniHeader(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char h[24] = {0};
  in.read(reinterpret_cast<char*>(h), sizeof(h));
  return describeOniHeaderBytes(h, static_cast<size_t>(in.gcount()));
}

// ---------------------------------------------------------------------------------------------
// The source

class Openni2Source : public FrameSource, public openni::OpenNI::DeviceDisconnectedListener {
 public:
  /// Opens the device or file and configures the streams; starts them unless `defer_start`.
  Openni2Source(Spec spec, SourceOptions opt, bool defer_start = false) : spec_(std::move(spec)), opt_(std::move(opt)) {
    openni::OpenNI::addDeviceDisconnectedListener(this);
    try {
      openDevice();
      if (!defer_start) startStreams();
    } catch (...) {
      closeDevice();
      openni::OpenNI::removeDeviceDisconnectedListener(this);
      throw;
    }
  }

  ~Openni2Source() override {
    closeDevice();
    openni::OpenNI::removeDeviceDisconnectedListener(this);
  }

  SourceItem next() override;
  CameraIntrinsics camera() const override { return camera_; }
  std::string describe() const override;
  bool isLive() const override { return !spec_.is_file || spec_.speed > 0; }
  int64_t frameCount() const override { return spec_.is_file ? std::min(n_depth_, n_color_) : -1; }

  /// Called on a driver's thread.
  void onDeviceDisconnected(const openni::DeviceInfo* info) override {
    std::lock_guard<std::mutex> lock(uri_mu_);
    if (info && !uri_.empty() && uri_ == info->getUri()) unplugged_ = true;
  }

  void startStreams() {
    if (depth_.start() != openni::STATUS_OK) throw SourceError(spec_.text + ": cannot start the depth stream (" + oniReason() + ")");
    if (color_.start() != openni::STATUS_OK) throw SourceError(spec_.text + ": cannot start the colour stream (" + oniReason() + ")");
    started_ = true;
    open_time_ = Clock::now();
  }
  void attachTo(openni::Recorder& rec, bool lossy_color) {
    if (rec.attach(depth_, false) != openni::STATUS_OK || rec.attach(color_, lossy_color) != openni::STATUS_OK)
      throw SourceError(spec_.text + ": cannot attach the streams to the recorder (" + oniReason() + ")");
  }
  void stopStreams() {
    if (depth_.isValid()) depth_.stop();
    if (color_.isValid()) color_.stop();
    started_ = false;
  }
  bool isFile() const { return spec_.is_file; }

 private:
  void openDevice();
  void configureLive();
  void configureFile();
  void setCamera();
  void closeDevice();
  bool reconnect(std::string* why);
  SourceItem fail(const std::string& why);
  SourceItem emitPair();

  struct Pending {
    bool valid = false;
    int64_t ts = 0;  // device timestamp, us
    int index = 0;
    cv::Mat img;
  };

  OpenniRuntime runtime_;
  Spec spec_;
  SourceOptions opt_;
  openni::Device device_;
  openni::VideoStream depth_, color_;
  std::mutex uri_mu_;  // uri_ is read by onDeviceDisconnected on a driver thread
  std::string uri_, name_;
  std::atomic<bool> unplugged_{false};
  bool started_ = false;
  bool registered_ = false, synced_ = false;
  std::string notes_;
  openni::VideoMode depth_mode_, color_mode_;
  CameraIntrinsics camera_;
  int n_depth_ = 0, n_color_ = 0;  // recordings: frames per stream
  int last_depth_index_ = 0, last_color_index_ = 0;
  Pending pd_, pc_;
  uint64_t seq_ = 0;
  bool got_frame_ = false;
  int64_t utime_offset_ = 0, last_utime_ = 0;
  Clock::time_point last_frame_time_{}, open_time_{};
  bool rebase_utime_ = false;
  uint64_t unpaired_ = 0, lost_ = 0;
  int reconnects_ = 0;
  bool finished_ = false;
  std::string failure_;
};

void Openni2Source::openDevice() {
  unplugged_ = false;
  const char* uri = spec_.target.empty() ? openni::ANY_DEVICE : spec_.target.c_str();
  if (device_.open(uri) != openni::STATUS_OK) {
    const std::string reason = oniReason();
    if (spec_.is_file)
      throw SourceError(spec_.text + ": OpenNI2 cannot open the recording (" + reason + "); " + describeOniHeader(spec_.target));
    openni::Array<openni::DeviceInfo> list;
    openni::OpenNI::enumerateDevices(&list);
    std::vector<std::string> present;
    for (int i = 0; i < list.getSize(); ++i) present.push_back(std::string(list[i].getUri()) + " (" + list[i].getName() + ")");
    const auto drivers = openni2DriversFound();
    const bool has_freenect = std::any_of(drivers.begin(), drivers.end(), [](const std::string& d) { return d.rfind("FreenectDriver", 0) == 0; });
    const std::string what = !spec_.target.empty() ? "cannot open device '" + spec_.target + "'"
                             : present.empty()      ? "no OpenNI2 device found"
                                                    : "cannot open the first OpenNI2 device";
    throw SourceError(spec_.text + ": " + what + " (" + reason + "); devices present: " + (present.empty() ? "none" : join(present, ", ")) +
                      "; drivers in " + join(openni2DriverFolders(), ", ") + ": " + (drivers.empty() ? "none" : join(drivers, ", ")) +
                      "; check that the sensor is plugged in and powered, that your user may open it (udev rules for USB 1d27:* "
                      "PrimeSense/Asus and 045e:02ae Kinect, see drivers/README_openni2.md)" +
                      (has_freenect ? "" : " and, for a Kinect v1, that libfreenect's OpenNI2 driver libFreenectDriver.so.0 is in that folder"));
  }
  {
    std::lock_guard<std::mutex> lock(uri_mu_);
    uri_ = device_.getDeviceInfo().getUri();
  }
  name_ = device_.getDeviceInfo().getName();
  if (!device_.hasSensor(openni::SENSOR_DEPTH) || !device_.hasSensor(openni::SENSOR_COLOR)) {
    std::string has = device_.hasSensor(openni::SENSOR_DEPTH) ? "depth" : device_.hasSensor(openni::SENSOR_COLOR) ? "colour" : "neither";
    throw SourceError(spec_.text + ": " + (spec_.is_file ? "the recording" : "device '" + uri_ + "'") +
                      " has " + has + " only; rgbdvo needs both a depth and a colour stream" +
                      (spec_.is_file ? " (" + describeOniHeader(spec_.target) + ")" : ""));
  }
  if (depth_.create(device_, openni::SENSOR_DEPTH) != openni::STATUS_OK)
    throw SourceError(spec_.text + ": cannot create the depth stream (" + oniReason() + ")");
  if (color_.create(device_, openni::SENSOR_COLOR) != openni::STATUS_OK)
    throw SourceError(spec_.text + ": cannot create the colour stream (" + oniReason() + ")");
  if (spec_.is_file) configureFile();
  else configureLive();
  setCamera();
}

void Openni2Source::configureLive() {
  const std::string who = spec_.text + ": device '" + uri_ + "' (" + name_ + ")";
  auto pick = [&](openni::VideoStream& s, const ModeRequest& req, std::vector<openni::PixelFormat> formats, const char* what) {
    const auto& modes = s.getSensorInfo().getSupportedVideoModes();
    for (auto f : formats)
      for (int i = 0; i < modes.getSize(); ++i)
        if (modes[i].getResolutionX() == req.w && modes[i].getResolutionY() == req.h && modes[i].getFps() == req.fps && modes[i].getPixelFormat() == f)
          return modes[i];
    std::vector<std::string> have, want;
    for (int i = 0; i < modes.getSize(); ++i) have.push_back(modeName(modes[i]));
    for (auto f : formats) want.push_back(formatName(f));
    throw SourceError(who + " has no " + what + " mode " + req.str() + " " + join(want, "/") + "; it has: " + join(have, ", "));
  };
  std::vector<openni::PixelFormat> depth_formats;
  if (spec_.depth_unit != DepthUnit::k100um) depth_formats.push_back(openni::PIXEL_FORMAT_DEPTH_1_MM);
  if (spec_.depth_unit != DepthUnit::k1mm) depth_formats.push_back(openni::PIXEL_FORMAT_DEPTH_100_UM);
  depth_mode_ = pick(depth_, spec_.depth, depth_formats, "depth");
  color_mode_ = pick(color_, spec_.color, {openni::PIXEL_FORMAT_RGB888}, "colour");
  if (depth_mode_.getResolutionX() != color_mode_.getResolutionX() || depth_mode_.getResolutionY() != color_mode_.getResolutionY())
    throw SourceError(who + ": depth " + spec_.depth.str() + " and colour " + spec_.color.str() +
                      " differ in size; rgbdvo needs registered images of one size");
  if (depth_.setVideoMode(depth_mode_) != openni::STATUS_OK)
    throw SourceError(who + ": setting depth mode " + modeName(depth_mode_) + " failed (" + oniReason() + ")");
  if (color_.setVideoMode(color_mode_) != openni::STATUS_OK)
    throw SourceError(who + ": setting colour mode " + modeName(color_mode_) + " failed (" + oniReason() + ")");
  // Mirroring off: VO needs the true geometry. Some drivers do not offer the property.
  if (depth_.isPropertySupported(openni::STREAM_PROPERTY_MIRRORING)) depth_.setMirroringEnabled(false);
  if (color_.isPropertySupported(openni::STREAM_PROPERTY_MIRRORING)) color_.setMirroringEnabled(false);
  if (spec_.registration) {
    if (device_.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR)) {
      if (device_.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) == openni::STATUS_OK) registered_ = true;
      else notes_ += ", registration failed (" + oniReason() + ")";
    } else {
      notes_ += ", depth-to-colour registration not supported: depth is NOT registered";
    }
  }
  if (spec_.sync) {
    if (device_.setDepthColorSyncEnabled(true) == openni::STATUS_OK) synced_ = true;
    else notes_ += ", frame sync not supported";
  }
}

void Openni2Source::configureFile() {
  const std::string who = spec_.text;
  openni::PlaybackControl* pc = device_.getPlaybackControl();
  if (!pc) throw SourceError(who + ": OpenNI2 opened the file but offers no playback control");
  pc->setRepeatEnabled(false);
  // <= 0: manual trigger, the player hands out every frame as fast as we read (see the top).
  if (pc->setSpeed(spec_.speed > 0 ? static_cast<float>(spec_.speed) : -1.0f) != openni::STATUS_OK)
    throw SourceError(who + ": setting playback speed " + std::to_string(spec_.speed) + " failed (" + oniReason() + ")");
  n_depth_ = pc->getNumberOfFrames(depth_);
  n_color_ = pc->getNumberOfFrames(color_);
  if (n_depth_ <= 0 || n_color_ <= 0)
    throw SourceError(who + ": the recording has " + std::to_string(std::max(n_depth_, 0)) + " depth and " +
                      std::to_string(std::max(n_color_, 0)) + " colour frames; rgbdvo needs both");
  depth_mode_ = depth_.getVideoMode();
  color_mode_ = color_.getVideoMode();
  const auto df = depth_mode_.getPixelFormat(), cf = color_mode_.getPixelFormat();
  if (df != openni::PIXEL_FORMAT_DEPTH_1_MM && df != openni::PIXEL_FORMAT_DEPTH_100_UM)
    throw SourceError(who + ": depth is recorded as " + formatName(df) + ", expected 1mm or 100um depth");
  if (cf != openni::PIXEL_FORMAT_RGB888 && cf != openni::PIXEL_FORMAT_YUV422 && cf != openni::PIXEL_FORMAT_YUYV && cf != openni::PIXEL_FORMAT_GRAY8)
    throw SourceError(who + ": colour is recorded as " + formatName(cf) + ", expected rgb888, yuv422, yuyv or gray8");
  auto check = [&](const ModeRequest& req, const openni::VideoMode& m, const char* what) {
    if (req.given && (req.w != m.getResolutionX() || req.h != m.getResolutionY() || req.fps != m.getFps()))
      throw SourceError(who + ": " + what + "=" + req.str() + " requested, but the recording has " + what + " " + modeName(m));
  };
  check(spec_.depth, depth_mode_, "depth");
  check(spec_.color, color_mode_, "color");
  if (depth_mode_.getResolutionX() != color_mode_.getResolutionX() || depth_mode_.getResolutionY() != color_mode_.getResolutionY())
    throw SourceError(who + ": depth " + modeName(depth_mode_) + " and colour " + modeName(color_mode_) +
                      " differ in size; rgbdvo needs registered images of one size");
}

void Openni2Source::setCamera() {
  const int w = color_mode_.getResolutionX(), h = color_mode_.getResolutionY();
  CameraIntrinsics cam;
  std::string from;
  try {
    if (!opt_.camera_file.empty()) cam = loadCameraFile(opt_.camera_file), from = "camera file " + opt_.camera_file;
    else if (!opt_.camera_preset.empty()) cam = CameraIntrinsics::preset(opt_.camera_preset), from = "preset " + opt_.camera_preset;
  } catch (const std::exception& e) {
    throw SourceError(spec_.text + ": " + e.what());
  }
  if (!from.empty()) {
    if (cam.width != w || cam.height != h)
      throw SourceError(spec_.text + ": " + from + " is for " + std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                        " images, the stream is " + std::to_string(w) + "x" + std::to_string(h));
  } else {
    // Registered depth lives in the colour camera: its field of view gives the pinhole.
    float hfov = color_.getHorizontalFieldOfView(), vfov = color_.getVerticalFieldOfView();
    if (!(hfov > 0.1f && hfov < 3.0f && vfov > 0.1f && vfov < 3.0f)) hfov = depth_.getHorizontalFieldOfView(), vfov = depth_.getVerticalFieldOfView();
    cam.width = w;
    cam.height = h;
    cam.cx = (w - 1) / 2.0;
    cam.cy = (h - 1) / 2.0;
    if (hfov > 0.1f && hfov < 3.0f && vfov > 0.1f && vfov < 3.0f) {
      cam.fx = (w / 2.0) / std::tan(hfov / 2.0);
      cam.fy = (h / 2.0) / std::tan(vfov / 2.0);
    } else {
      cam.fx = 525.0 * w / 640.0;
      cam.fy = 525.0 * h / 480.0;
      notes_ += ", no field of view reported: ROS default intrinsics";
    }
  }
  cam.depth_scale = depth_mode_.getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_100_UM ? 10000.0 : 1000.0;
  if (const std::string err = cam.validate(); !err.empty()) throw SourceError(spec_.text + ": " + err);
  camera_ = cam;
}

void Openni2Source::closeDevice() {
  if (depth_.isValid() || color_.isValid()) {
    stopStreams();
    if (!spec_.is_file) std::this_thread::sleep_for(std::chrono::milliseconds(kStopToDestroyMs));
  }
  if (synced_ && device_.isValid()) device_.setDepthColorSyncEnabled(false);
  synced_ = false;
  // Debian's .oni player walks its stream list on its own thread without a lock, so destroying
  // a stream while it runs can crash (seen once in ~20 runs at speed 1). Closing the player first
  // joins that thread; OpenNI then skips the driver's destroyStream for the streams (the player
  // keeps their few bytes), which is harmless.
  if (spec_.is_file && device_.isValid()) device_.close();
  depth_.destroy();
  color_.destroy();
  if (device_.isValid()) device_.close();
  pd_ = Pending{};
  pc_ = Pending{};
}

std::string Openni2Source::describe() const {
  std::ostringstream os;
  if (spec_.is_file) {
    os << "openni2:" << spec_.target << " (" << n_depth_ << " depth + " << n_color_ << " colour frames, depth " << modeName(depth_mode_)
       << ", colour " << modeName(color_mode_) << ", speed " << (spec_.speed > 0 ? std::to_string(spec_.speed) : std::string("max"));
  } else {
    os << "openni2:" << uri_ << " (" << name_ << ", depth " << modeName(depth_mode_) << ", colour " << modeName(color_mode_)
       << (registered_ ? ", registered" : "") << (synced_ ? ", synced" : "");
  }
  os << notes_;
  if (unpaired_) os << ", " << unpaired_ << " unpaired frames dropped";
  if (lost_) os << ", " << lost_ << " frames lost";
  if (reconnects_) os << ", " << reconnects_ << " reconnects";
  os << ")";
  return os.str();
}

SourceItem Openni2Source::fail(const std::string& why) {
  SourceItem item;
  item.kind = SourceItem::Kind::kFailed;
  item.error = why;
  failure_ = why;
  return item;
}

bool Openni2Source::reconnect(std::string* why) {
  std::cerr << "rgbdvo: " << *why << "; waiting for the device to come back" << std::endl;
  closeDevice();
  const auto t0 = Clock::now();
  for (;;) {
    try {
      openDevice();
      startStreams();
      ++reconnects_;
      rebase_utime_ = true;
      got_frame_ = false;
      std::cerr << "rgbdvo: " << spec_.text << ": reconnected to " << uri_ << std::endl;
      return true;
    } catch (const SourceError& e) {
      closeDevice();
      const double waited = std::chrono::duration<double>(Clock::now() - t0).count();
      if (spec_.reconnect_timeout_s > 0 && waited >= spec_.reconnect_timeout_s) {
        *why += "; it did not come back within " + std::to_string(static_cast<int>(spec_.reconnect_timeout_s)) + " s (last: " + e.what() + ")";
        return false;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
}

SourceItem Openni2Source::emitPair() {
  SourceItem item;
  item.kind = SourceItem::Kind::kFrame;
  Frame& f = item.frame;
  f.seq = seq_++;
  const auto now = Clock::now();
  if (rebase_utime_) {  // device clocks restart on a reconnect: keep utime increasing by wall time
    const int64_t gap_us = std::chrono::duration_cast<std::chrono::microseconds>(now - last_frame_time_).count();
    utime_offset_ = last_utime_ + std::max<int64_t>(gap_us, 1) - pc_.ts;
    rebase_utime_ = false;
  }
  f.utime = pc_.ts + utime_offset_;
  last_utime_ = f.utime;
  last_frame_time_ = now;
  f.depth = std::move(pd_.img);
  f.rgb = std::move(pc_.img);
  f.source_name = (spec_.is_file ? fs::path(spec_.target).filename().string() : uri_) + "#" + std::to_string(pc_.index);
  pd_ = Pending{};
  pc_ = Pending{};
  got_frame_ = true;
  return item;
}

SourceItem Openni2Source::next() {
  if (!failure_.empty()) return fail(failure_);
  if (finished_ || !started_) return SourceItem{};
  openni::VideoStream* streams[2] = {&depth_, &color_};
  const double fps = std::max(1, color_mode_.getFps());
  const double gap_us = spec_.max_pair_gap_ms > 0 ? spec_.max_pair_gap_ms * 1000.0 : 0.5e6 / fps;
  // A recording played slowly may legitimately leave three frame periods between frames.
  const int file_timeout_ms = spec_.speed > 0 ? std::max(spec_.timeout_ms, static_cast<int>(std::min(3.6e6, 3e3 / (fps * spec_.speed))))
                                              : spec_.timeout_ms;
  auto deadline = Clock::now() + std::chrono::milliseconds(spec_.is_file ? file_timeout_ms
                                                           : got_frame_ ? spec_.timeout_ms
                                                                        : std::max(spec_.timeout_ms, kFirstFrameTimeoutMs));
  for (;;) {
    if (spec_.is_file && last_depth_index_ >= n_depth_ && last_color_index_ >= n_color_) {
      finished_ = true;
      unpaired_ += pd_.valid + pc_.valid;
      return SourceItem{};  // kEnd
    }
    std::string why;
    if (unplugged_) {
      why = spec_.text + ": device '" + uri_ + "' was unplugged (OpenNI2 device-disconnected event) after " + std::to_string(seq_) + " frames";
    } else {
      const int remaining = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count());
      if (remaining <= 0) {
        if (spec_.is_file)
          return fail(spec_.text + ": playback stopped at depth frame " + std::to_string(last_depth_index_) + " of " + std::to_string(n_depth_) +
                      " and colour frame " + std::to_string(last_color_index_) + " of " + std::to_string(n_color_) + " (no frame for " +
                      std::to_string(file_timeout_ms) + " ms)");
        why = spec_.text + ": device '" + uri_ + "' delivered no frame for " + std::to_string(got_frame_ ? spec_.timeout_ms : std::max(spec_.timeout_ms, kFirstFrameTimeoutMs)) +
              " ms (timeout_ms) after " + std::to_string(seq_) + " frames";
      } else {
        int idx = -1;
        const openni::Status st = openni::OpenNI::waitForAnyStream(streams, 2, &idx, std::min(remaining, kWaitSliceMs));
        if (st == openni::STATUS_TIME_OUT) continue;
        if (st != openni::STATUS_OK || idx < 0 || idx > 1) {
          why = spec_.text + ": waiting for frames failed (" + oniReason() + ")";
        } else {
          openni::VideoFrameRef ref;
          if (streams[idx]->readFrame(&ref) != openni::STATUS_OK || !ref.isValid()) {
            why = spec_.text + ": reading a " + (idx == 0 ? "depth" : "colour") + " frame failed (" + oniReason() + ")";
          } else {
            const openni::VideoMode& want = idx == 0 ? depth_mode_ : color_mode_;
            const int w = ref.getWidth(), h = ref.getHeight();
            int& last_index = idx == 0 ? last_depth_index_ : last_color_index_;
            if (last_index > 0 && ref.getFrameIndex() > last_index + 1) lost_ += ref.getFrameIndex() - last_index - 1;
            last_index = std::max(last_index, ref.getFrameIndex());
            if (w != want.getResolutionX() || h != want.getResolutionY() || ref.getCroppingEnabled()) {
              SourceItem bad;
              bad.kind = SourceItem::Kind::kBadFrame;
              bad.error = spec_.text + ": " + (idx == 0 ? "depth" : "colour") + " frame " + std::to_string(ref.getFrameIndex()) + " is " +
                          std::to_string(w) + "x" + std::to_string(h) + (ref.getCroppingEnabled() ? " (cropped)" : "") + ", expected " +
                          std::to_string(want.getResolutionX()) + "x" + std::to_string(want.getResolutionY());
              ++seq_;
              return bad;
            }
            Pending p;
            p.valid = true;
            p.ts = static_cast<int64_t>(ref.getTimestamp());
            p.index = ref.getFrameIndex();
            const cv::Mat raw(h, w, idx == 0 ? CV_16UC1 : (ref.getVideoMode().getPixelFormat() == openni::PIXEL_FORMAT_GRAY8 ? CV_8UC1 : (ref.getVideoMode().getPixelFormat() == openni::PIXEL_FORMAT_RGB888 ? CV_8UC3 : CV_8UC2)),
                              const_cast<void*>(ref.getData()), static_cast<size_t>(ref.getStrideInBytes()));
            if (idx == 0) {
              p.img = raw.clone();
            } else {
              switch (ref.getVideoMode().getPixelFormat()) {
                case openni::PIXEL_FORMAT_RGB888: cv::cvtColor(raw, p.img, cv::COLOR_RGB2BGR); break;
                case openni::PIXEL_FORMAT_YUV422: cv::cvtColor(raw, p.img, cv::COLOR_YUV2BGR_UYVY); break;
                case openni::PIXEL_FORMAT_YUYV: cv::cvtColor(raw, p.img, cv::COLOR_YUV2BGR_YUYV); break;
                default: cv::cvtColor(raw, p.img, cv::COLOR_GRAY2BGR); break;
              }
            }
            Pending& slot = idx == 0 ? pd_ : pc_;
            if (slot.valid) ++unpaired_;  // the other stream never matched it
            slot = std::move(p);
            if (pd_.valid && pc_.valid) {
              const double dt = static_cast<double>(pd_.ts - pc_.ts);
              if (std::abs(dt) <= gap_us) return emitPair();
              ++unpaired_;
              (dt < 0 ? pd_ : pc_) = Pending{};  // drop the older one, keep waiting for its partner
            }
            continue;
          }
        }
      }
    }
    // The device failed.
    if (!spec_.reconnect) return fail(why);
    if (!reconnect(&why)) return fail(why);
    deadline = Clock::now() + std::chrono::milliseconds(std::max(spec_.timeout_ms, kFirstFrameTimeoutMs));
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Driver folders

std::string openni2LibraryPath() {
  std::string found;
  dl_iterate_phdr(
      [](struct dl_phdr_info* info, size_t, void* data) {
        const std::string name = info->dlpi_name ? info->dlpi_name : "";
        if (fs::path(name).filename().string().rfind("libOpenNI2.so", 0) == 0) {
          *static_cast<std::string*>(data) = name;
          return 1;
        }
        return 0;
      },
      &found);
  return found;
}

std::vector<std::string> openni2DriverFolders() {
  const std::string lib = openni2LibraryPath();
  const fs::path base = lib.empty() ? fs::path("/usr/lib/x86_64-linux-gnu") : fs::path(lib).parent_path();
  std::string repo;
  for (const fs::path& ini : {base / "OpenNI.ini", fs::path("/etc/openni2/OpenNI.ini")}) {
    std::ifstream in(ini);
    if (!in) continue;
    std::string section;
    for (std::string line; std::getline(in, line);) {
      line = trim(line);
      if (line.empty() || line[0] == ';' || line[0] == '#') continue;
      if (line.front() == '[' && line.back() == ']') section = line.substr(1, line.size() - 2);
      else if (section == "Drivers" && line.rfind("Repository=", 0) == 0) repo = trim(line.substr(11));
    }
    break;  // libOpenNI2 reads one ini
  }
  fs::path dir = repo.empty() ? base / "OpenNI2" / "Drivers" : (fs::path(repo).is_absolute() ? fs::path(repo) : base / repo);
  return {dir.lexically_normal().string()};
}

namespace {
// Full paths of the driver files libOpenNI2 will load.
std::vector<std::string> driverFilesIn(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() > 8 && n.rfind("lib", 0) == 0 && endsWithNoCase(n, ".so.0")) out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::string> driverFiles() {
  std::vector<std::string> out;
  for (const auto& dir : openni2DriverFolders())
    for (auto& f : driverFilesIn(dir)) out.push_back(std::move(f));
  return out;
}
}  // namespace

std::vector<std::string> openni2DriversFound() {
  std::vector<std::string> out;
  for (const auto& dir : openni2DriverFolders()) {
    std::error_code ec;
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const std::string n = e.path().filename().string();
      if (n.size() > 8 && n.rfind("lib", 0) == 0 && endsWithNoCase(n, ".so.0")) names.push_back(n);  // what libOpenNI2 loads
    }
    std::sort(names.begin(), names.end());
    names.erase(std::unique(names.begin(), names.end()), names.end());
    for (const auto& n : names) out.push_back(n.substr(3, n.size() - 3 - 5) + " (" + n + ")");
  }
  return out;
}

std::unique_ptr<FrameSource> makeOpenni2Source(const std::string& arg, const SourceOptions& opt) {
  return std::make_unique<Openni2Source>(parseSpec(arg, opt), opt);
}

int recordOni(const std::string& device_spec, const std::string& oni_path, int frames, bool lossy_color,
              const std::function<void(const Frame&)>& on_frame) {
  if (device_spec.rfind("openni2:", 0) != 0) throw SourceError("record: source '" + device_spec + "': expected openni2: or openni2:URI");
  if (frames <= 0) throw SourceError("record: frames = " + std::to_string(frames) + ": must be > 0");
  Spec spec = parseSpec(device_spec.substr(8), SourceOptions{});
  if (spec.is_file) throw SourceError("record: source '" + device_spec + "' is a recording, expected a device");
  Openni2Source src(spec, SourceOptions{}, /*defer_start=*/true);
  openni::Recorder rec;
  if (rec.create(oni_path.c_str()) != openni::STATUS_OK) throw SourceError("record: cannot create '" + oni_path + "' (" + oniReason() + ")");
  // Attached and started before the streams, so the file holds every frame from the first.
  src.attachTo(rec, lossy_color);
  if (rec.start() != openni::STATUS_OK) throw SourceError("record: cannot start recording to '" + oni_path + "' (" + oniReason() + ")");
  src.startStreams();
  int got = 0;
  std::string error;
  while (got < frames) {
    SourceItem item = src.next();
    if (item.kind == SourceItem::Kind::kFrame) {
      ++got;
      if (on_frame) on_frame(item.frame);
    } else if (item.kind == SourceItem::Kind::kFailed || item.kind == SourceItem::Kind::kEnd) {
      error = item.error.empty() ? "the device stream ended" : item.error;
      break;
    }
  }
  rec.stop();  // before the streams: stopping one stream can take a few frame periods of the other
  src.stopStreams();
  rec.destroy();  // writes the seek tables and the end record
  if (!error.empty()) throw SourceError("record: " + error + " after " + std::to_string(got) + " of " + std::to_string(frames) + " frames ('" + oni_path + "' holds those)");
  return got;
}

}  // namespace rgbdvo
