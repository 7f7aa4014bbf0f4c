// Synthetic OpenNI2 device driver (libRgbdvoFakeDevice.so.0), for tests without hardware.
//
// Loaded by libOpenNI2 from the OpenNI2/Drivers/ folder beside it. It announces devices
// "rgbdvo-fake://0", "rgbdvo-fake://1", ... that serve depth (DEPTH_1_MM or DEPTH_100_UM) and
// RGB888 colour rendered by FakeScene at the current tick (timestamps tick * 1e6 / fps us,
// tick 0 = first frame, frame index tick + 1 for both streams so frame sync pairs them).
// Like a real driver it reports video modes, cropping, mirroring, field of view, min/max depth
// and depth-to-colour registration; without cropping, mirroring and field of view
// openni::Recorder writes files that play back no frames.
//
// Environment (read when OpenNI initialises the driver, or when a device is opened):
//   RGBDVO_FAKE_DEVICES=N             devices announced (default 1; 0 = "no device")
//   RGBDVO_FAKE_DISCONNECT_AFTER=K    after K frames, stop and report the device unplugged
//   RGBDVO_FAKE_RECONNECT_AFTER_MS=M  ... and announce it again M ms later (default: never)
//   RGBDVO_FAKE_STALL_AFTER=K         after K frames, stop delivering without any event
//   RGBDVO_FAKE_NO_REGISTRATION=1     report depth-to-colour registration as unsupported
//   RGBDVO_FAKE_FPS_SCALE=S           tick S times faster than the mode's fps (timestamps unchanged)
//   RGBDVO_FAKE_SCENARIO=NAME         serve the synthetic bench's scenario NAME (drivers/synth_*:
//                                     textured, fast-rotation, ...; its sensor model included)
//                                     instead of the built-in box room; after the scenario's
//                                     frames the device stops delivering
//   RGBDVO_FAKE_SEED=S                the scenario's seed (default 0)
//   RGBDVO_FAKE_FRAMES=N              the scenario's length (default: its own)

// The -dev package ships the driver API without XnLib, whose allocation macros it uses.
#define XN_NEW(type, ...) new type(__VA_ARGS__)
#define XN_DELETE(p) delete (p)
#include <Driver/OniDriverAPI.h>

#include "fake_scene.hpp"
#ifdef RGBDVO_FAKE_HAVE_SYNTH
#include "drivers/synth_sequence.hpp"

#include <opencv2/imgproc.hpp>
#endif

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

long envLong(const char* name, long def) {
  const char* v = std::getenv(name);
  if (!v || !*v) return def;
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  return (end && *end == '\0') ? x : def;
}
double envDouble(const char* name, double def) {
  const char* v = std::getenv(name);
  if (!v || !*v) return def;
  char* end = nullptr;
  const double x = std::strtod(v, &end);
  return (end && *end == '\0' && x > 0) ? x : def;
}

OniVideoMode mode(OniPixelFormat f, int w, int h, int fps) {
  OniVideoMode m;
  m.pixelFormat = f;
  m.resolutionX = w;
  m.resolutionY = h;
  m.fps = fps;
  return m;
}
bool sameMode(const OniVideoMode& a, const OniVideoMode& b) {
  return a.pixelFormat == b.pixelFormat && a.resolutionX == b.resolutionX && a.resolutionY == b.resolutionY && a.fps == b.fps;
}
int bytesPerPixel(OniPixelFormat f) { return f == ONI_PIXEL_FORMAT_RGB888 ? 3 : 2; }

template <typename T>
OniStatus put(void* data, int* size, const T& value) {
  if (!data || !size || *size != static_cast<int>(sizeof(T))) return ONI_STATUS_BAD_PARAMETER;
  std::memcpy(data, &value, sizeof(T));
  return ONI_STATUS_OK;
}
template <typename T>
bool get(const void* data, int size, T* out) {
  if (!data || size != static_cast<int>(sizeof(T))) return false;
  std::memcpy(out, data, sizeof(T));
  return true;
}

class FakeDriver;
class FakeDevice;

class FakeStream : public oni::driver::StreamBase {
 public:
  FakeStream(FakeDevice* device, OniSensorType type, std::vector<OniVideoMode> modes)
      : device_(device), type_(type), modes_(std::move(modes)), mode_(modes_.front()) {}
  ~FakeStream() override = default;  // destroyStream() has already detached it from emission

  OniStatus start() override;
  void stop() override;

  OniSensorType type() const { return type_; }
  bool started() const { return started_; }
  OniVideoMode videoMode() const {
    std::lock_guard<std::mutex> lock(mu_);
    return mode_;
  }

  /// Emits one frame (called by the device thread with the device's emission lock held).
  void emit(uint64_t tick, int64_t timestamp_us, const uint16_t* depth, const uint8_t* rgb, const OniVideoMode& m) {
    if (!started_) return;
    OniFrame* frame = getServices().acquireFrame();
    if (!frame) return;
    const int w = m.resolutionX, h = m.resolutionY, n = w * h;
    if (frame->dataSize < n * bytesPerPixel(m.pixelFormat)) {
      getServices().releaseFrame(frame);
      return;
    }
    if (type_ == ONI_SENSOR_DEPTH) std::memcpy(frame->data, depth, static_cast<size_t>(n) * 2);
    else std::memcpy(frame->data, rgb, static_cast<size_t>(n) * 3);
    frame->sensorType = type_;
    frame->timestamp = static_cast<uint64_t>(timestamp_us);
    frame->frameIndex = static_cast<int>(tick + 1);
    frame->width = w;
    frame->height = h;
    frame->videoMode = m;
    frame->croppingEnabled = FALSE;
    frame->cropOriginX = frame->cropOriginY = 0;
    frame->stride = w * bytesPerPixel(m.pixelFormat);
    raiseNewFrame(frame);
    getServices().releaseFrame(frame);
  }

  OniBool isPropertySupported(int id) override {
    switch (id) {
      case ONI_STREAM_PROPERTY_VIDEO_MODE:
      case ONI_STREAM_PROPERTY_CROPPING:
      case ONI_STREAM_PROPERTY_MIRRORING:
      case ONI_STREAM_PROPERTY_HORIZONTAL_FOV:
      case ONI_STREAM_PROPERTY_VERTICAL_FOV:
      case ONI_STREAM_PROPERTY_STRIDE:
        return TRUE;
      case ONI_STREAM_PROPERTY_MAX_VALUE:
      case ONI_STREAM_PROPERTY_MIN_VALUE:
        return type_ == ONI_SENSOR_DEPTH;
      default:
        return FALSE;
    }
  }

  OniStatus getProperty(int id, void* data, int* size) override {
    const OniVideoMode m = videoMode();
    switch (id) {
      case ONI_STREAM_PROPERTY_VIDEO_MODE:
        return put(data, size, m);
      case ONI_STREAM_PROPERTY_CROPPING: {
        OniCropping c{};
        c.enabled = FALSE;
        c.width = m.resolutionX;
        c.height = m.resolutionY;
        return put(data, size, c);
      }
      case ONI_STREAM_PROPERTY_MIRRORING:
        return put(data, size, static_cast<OniBool>(mirroring_ ? TRUE : FALSE));
      case ONI_STREAM_PROPERTY_HORIZONTAL_FOV:
        return put(data, size, static_cast<float>(2.0 * std::atan(m.resolutionX / 2.0 / rgbdvo::fake::fakeFx(m.resolutionX))));
      case ONI_STREAM_PROPERTY_VERTICAL_FOV:
        return put(data, size, static_cast<float>(2.0 * std::atan(m.resolutionY / 2.0 / rgbdvo::fake::fakeFy(m.resolutionY))));
      case ONI_STREAM_PROPERTY_STRIDE:
        return put(data, size, m.resolutionX * bytesPerPixel(m.pixelFormat));
      case ONI_STREAM_PROPERTY_MAX_VALUE:
        if (type_ != ONI_SENSOR_DEPTH) return ONI_STATUS_NOT_SUPPORTED;
        return put(data, size, m.pixelFormat == ONI_PIXEL_FORMAT_DEPTH_100_UM ? 65534 : 10000);
      case ONI_STREAM_PROPERTY_MIN_VALUE:
        if (type_ != ONI_SENSOR_DEPTH) return ONI_STATUS_NOT_SUPPORTED;
        return put(data, size, 0);
      default:
        return ONI_STATUS_NOT_SUPPORTED;
    }
  }

  OniStatus setProperty(int id, const void* data, int size) override {
    switch (id) {
      case ONI_STREAM_PROPERTY_VIDEO_MODE: {
        OniVideoMode m;
        if (!get(data, size, &m)) return ONI_STATUS_BAD_PARAMETER;
        for (const auto& have : modes_) {
          if (sameMode(have, m)) {
            {
              std::lock_guard<std::mutex> lock(mu_);
              mode_ = m;
            }
            raisePropertyChanged(id, data, size);
            return ONI_STATUS_OK;
          }
        }
        return ONI_STATUS_NOT_SUPPORTED;
      }
      case ONI_STREAM_PROPERTY_MIRRORING: {
        OniBool b;
        if (!get(data, size, &b)) return ONI_STATUS_BAD_PARAMETER;
        if (b) return ONI_STATUS_NOT_SUPPORTED;  // frames are rendered unmirrored only
        mirroring_ = false;
        return ONI_STATUS_OK;
      }
      case ONI_STREAM_PROPERTY_CROPPING: {
        OniCropping c;
        if (!get(data, size, &c)) return ONI_STATUS_BAD_PARAMETER;
        return c.enabled ? ONI_STATUS_NOT_SUPPORTED : ONI_STATUS_OK;
      }
      default:
        return ONI_STATUS_NOT_SUPPORTED;
    }
  }

 private:
  FakeDevice* device_;
  OniSensorType type_;
  std::vector<OniVideoMode> modes_;
  mutable std::mutex mu_;
  OniVideoMode mode_;
  bool mirroring_ = false;
  std::atomic<bool> started_{false};
};

class FakeDriver : public oni::driver::DriverBase {
 public:
  explicit FakeDriver(OniDriverServices* services) : DriverBase(services) {}
  ~FakeDriver() override { shutdown(); }

  OniStatus initialize(oni::driver::DeviceConnectedCallback connected, oni::driver::DeviceDisconnectedCallback disconnected,
                       oni::driver::DeviceStateChangedCallback state_changed, void* cookie) override {
    const OniStatus rc = DriverBase::initialize(connected, disconnected, state_changed, cookie);
    if (rc != ONI_STATUS_OK) return rc;
    const long n = envLong("RGBDVO_FAKE_DEVICES", 1);
    std::lock_guard<std::mutex> lock(mu_);
    for (long i = 0; i < n; ++i) {
      Entry e;
      std::memset(&e.info, 0, sizeof(e.info));
      std::snprintf(e.info.uri, sizeof(e.info.uri), "rgbdvo-fake://%ld", i);
      std::snprintf(e.info.vendor, sizeof(e.info.vendor), "rgbdvo");
      std::snprintf(e.info.name, sizeof(e.info.name), "Synthetic RGB-D");
      e.connected = true;
      entries_.push_back(e);
    }
    for (const auto& e : entries_) deviceConnected(&e.info);
    return ONI_STATUS_OK;
  }

  oni::driver::DeviceBase* deviceOpen(const char* uri, const char* /*mode*/) override;
  void deviceClose(oni::driver::DeviceBase* device) override;

  OniStatus tryDevice(const char* uri) override {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& e : entries_)
      if (e.connected && std::strcmp(e.info.uri, uri) == 0) return ONI_STATUS_OK;
    return ONI_STATUS_ERROR;
  }

  void shutdown() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      quit_ = true;
    }
    cv_.notify_all();
    for (auto& t : timers_)
      if (t.joinable()) t.join();
    timers_.clear();
  }

  void* enableFrameSync(oni::driver::StreamBase** /*streams*/, int /*count*/) override { return new int(1); }
  void disableFrameSync(void* group) override { delete static_cast<int*>(group); }

  /// Called by a device thread when its simulated cable is pulled.
  void unplugged(const OniDeviceInfo& info) {
    long reconnect_ms = envLong("RGBDVO_FAKE_RECONNECT_AFTER_MS", -1);
    {
      std::lock_guard<std::mutex> lock(mu_);
      for (auto& e : entries_)
        if (std::strcmp(e.info.uri, info.uri) == 0) e.connected = false;
    }
    deviceDisconnected(&info);
    if (reconnect_ms < 0) return;
    std::lock_guard<std::mutex> lock(mu_);
    const std::string uri = info.uri;
    timers_.emplace_back([this, uri, reconnect_ms] {
      std::unique_lock<std::mutex> lk(mu_);
      if (cv_.wait_for(lk, std::chrono::milliseconds(reconnect_ms), [this] { return quit_; })) return;
      for (auto& e : entries_) {
        if (uri == e.info.uri) {
          e.connected = true;
          const OniDeviceInfo copy = e.info;
          lk.unlock();
          deviceConnected(&copy);
          return;
        }
      }
    });
  }

 private:
  struct Entry {
    OniDeviceInfo info;
    bool connected = false;
  };
  std::mutex mu_;
  std::condition_variable cv_;
  bool quit_ = false;
  std::vector<Entry> entries_;
  std::vector<std::thread> timers_;
};

class FakeDevice : public oni::driver::DeviceBase {
 public:
  FakeDevice(FakeDriver* driver, const OniDeviceInfo& info) : driver_(driver), info_(info) {
    disconnect_after_ = envLong("RGBDVO_FAKE_DISCONNECT_AFTER", -1);
    stall_after_ = envLong("RGBDVO_FAKE_STALL_AFTER", -1);
    registration_supported_ = envLong("RGBDVO_FAKE_NO_REGISTRATION", 0) == 0;
    fps_scale_ = envDouble("RGBDVO_FAKE_FPS_SCALE", 1.0);
    if (const char* sc = std::getenv("RGBDVO_FAKE_SCENARIO")) scenario_ = sc;
    seed_ = static_cast<uint64_t>(std::max(0L, envLong("RGBDVO_FAKE_SEED", 0)));
    frames_ = static_cast<int>(std::max(0L, envLong("RGBDVO_FAKE_FRAMES", 0)));
    depth_modes_ = {mode(ONI_PIXEL_FORMAT_DEPTH_1_MM, 640, 480, 30), mode(ONI_PIXEL_FORMAT_DEPTH_100_UM, 640, 480, 30),
                    mode(ONI_PIXEL_FORMAT_DEPTH_1_MM, 320, 240, 30), mode(ONI_PIXEL_FORMAT_DEPTH_100_UM, 320, 240, 30)};
    color_modes_ = {mode(ONI_PIXEL_FORMAT_RGB888, 640, 480, 30), mode(ONI_PIXEL_FORMAT_RGB888, 320, 240, 30)};
    sensors_[0].sensorType = ONI_SENSOR_DEPTH;
    sensors_[0].numSupportedVideoModes = static_cast<int>(depth_modes_.size());
    sensors_[0].pSupportedVideoModes = depth_modes_.data();
    sensors_[1].sensorType = ONI_SENSOR_COLOR;
    sensors_[1].numSupportedVideoModes = static_cast<int>(color_modes_.size());
    sensors_[1].pSupportedVideoModes = color_modes_.data();
    // Build the scene now, as opening a real device takes its time, so the first frame is quick.
    if (scenario_.empty()) rgbdvo::fake::FakeScene::instance();
#ifdef RGBDVO_FAKE_HAVE_SYNTH
    else sequence_ = makeSequence(640, 480, 1000.0);  // the default modes; other modes rebuild it
#endif
    thread_ = std::thread([this] { run(); });
  }

  ~FakeDevice() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      quit_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  OniStatus getSensorInfoList(OniSensorInfo** sensors, int* count) override {
    *sensors = sensors_;
    *count = 2;
    return ONI_STATUS_OK;
  }

  oni::driver::StreamBase* createStream(OniSensorType type) override {
    FakeStream* s = nullptr;
    if (type == ONI_SENSOR_DEPTH) s = new FakeStream(this, type, depth_modes_);
    else if (type == ONI_SENSOR_COLOR) s = new FakeStream(this, type, color_modes_);
    else return nullptr;
    std::lock_guard<std::mutex> lock(emit_mu_);
    streams_.push_back(s);
    return s;
  }

  void destroyStream(oni::driver::StreamBase* stream) override {
    {
      std::lock_guard<std::mutex> lock(emit_mu_);  // no emission in flight after this
      for (size_t i = 0; i < streams_.size(); ++i)
        if (streams_[i] == stream) streams_.erase(streams_.begin() + static_cast<long>(i));
    }
    delete stream;
  }

  OniBool isPropertySupported(int id) override {
    return id == ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION || id == ONI_DEVICE_PROPERTY_SERIAL_NUMBER ||
           id == ONI_DEVICE_PROPERTY_DRIVER_VERSION;
  }
  OniStatus getProperty(int id, void* data, int* size) override {
    switch (id) {
      case ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION:
        return put(data, size, registration_);
      case ONI_DEVICE_PROPERTY_DRIVER_VERSION: {
        OniVersion v{};
        v.major = 0;
        v.minor = 1;
        return put(data, size, v);
      }
      case ONI_DEVICE_PROPERTY_SERIAL_NUMBER: {
        if (!data || !size || *size < 16) return ONI_STATUS_BAD_PARAMETER;
        std::snprintf(static_cast<char*>(data), static_cast<size_t>(*size), "FAKE%s", info_.uri + std::strlen("rgbdvo-fake://"));
        *size = static_cast<int>(std::strlen(static_cast<char*>(data)) + 1);
        return ONI_STATUS_OK;
      }
      default:
        return ONI_STATUS_NOT_SUPPORTED;
    }
  }
  OniStatus setProperty(int id, const void* data, int size) override {
    if (id != ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION) return ONI_STATUS_NOT_SUPPORTED;
    OniImageRegistrationMode m;
    if (!get(data, size, &m)) return ONI_STATUS_BAD_PARAMETER;
    if (!isImageRegistrationModeSupported(m)) return ONI_STATUS_NOT_SUPPORTED;
    registration_ = m;
    return ONI_STATUS_OK;
  }
  OniBool isImageRegistrationModeSupported(OniImageRegistrationMode m) override {
    return m == ONI_IMAGE_REGISTRATION_OFF || (registration_supported_ && m == ONI_IMAGE_REGISTRATION_DEPTH_TO_COLOR);
  }

  void streamStateChanged() { cv_.notify_all(); }
  std::mutex& emitMutex() { return emit_mu_; }

 private:
  bool anyStarted() {
    std::lock_guard<std::mutex> lock(emit_mu_);
    for (auto* s : streams_)
      if (s->started()) return true;
    return false;
  }

  /// One tick's images at one size: depth in `units` per metre (0 = none), RGB.
  struct View {
    int w = 0, h = 0;
    double units = 0;
    std::vector<uint16_t> depth;
    std::vector<uint8_t> rgb;
  };

#ifdef RGBDVO_FAKE_HAVE_SYNTH
  /// The scenario seen by a w x h camera with the device's pinhole, depth in `units` per metre.
  std::unique_ptr<rgbdvo::synth::Sequence> makeSequence(int w, int h, double units) const {
    rgbdvo::synth::SequenceOptions so;
    so.seed = seed_;
    so.frames = frames_;
    so.camera.width = w;
    so.camera.height = h;
    so.camera.fx = rgbdvo::fake::fakeFx(w);
    so.camera.fy = rgbdvo::fake::fakeFy(h);
    so.camera.cx = (w - 1) / 2.0;
    so.camera.cy = (h - 1) / 2.0;
    so.camera.depth_scale = units;
    return std::make_unique<rgbdvo::synth::Sequence>(scenario_, so);
  }
#endif

  /// Renders tick `tick` into `v`; false when the scenario has no such frame.
  bool render(uint64_t tick, int w, int h, double units, View& v) {
    v.w = w;
    v.h = h;
    v.units = units;
    const size_t n = static_cast<size_t>(w) * h;
    v.depth.resize(n);
    v.rgb.resize(n * 3);
#ifdef RGBDVO_FAKE_HAVE_SYNTH
    if (!scenario_.empty()) {
      if (!sequence_ || sequence_->camera().width != w || sequence_->camera().height != h || sequence_->camera().depth_scale != units)
        sequence_ = makeSequence(w, h, units);
      if (tick >= static_cast<uint64_t>(sequence_->size())) return false;
      const rgbdvo::Frame f = sequence_->frame(static_cast<int>(tick));
      std::memcpy(v.depth.data(), f.depth.ptr<uint16_t>(), n * 2);
      cv::Mat rgb(h, w, CV_8UC3, v.rgb.data());
      cv::cvtColor(f.rgb, rgb, cv::COLOR_BGR2RGB);
      return true;
    }
#endif
    depth_m_.resize(n);
    rgbdvo::fake::FakeScene::instance().render(tick / 30.0, w, h, depth_m_.data(), v.rgb.data());
    for (size_t i = 0; i < n; ++i) {
      const double z = std::lround(depth_m_[i] * units);
      v.depth[i] = static_cast<uint16_t>(z > 65535 ? 0 : z);  // beyond the range: no measurement
    }
    return true;
  }

  void run() {
    using namespace std::chrono;
    View view;
    uint64_t tick = 0;
    Clock::time_point t0{};
    bool have_t0 = false;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mu_);
        if (quit_) return;
        if (!have_t0) {
          lock.unlock();
          if (!anyStarted()) {
            std::unique_lock<std::mutex> lk(mu_);
            cv_.wait_for(lk, milliseconds(5), [this] { return quit_; });
            continue;
          }
          t0 = Clock::now();
          have_t0 = true;
        }
      }
      if (stall_after_ >= 0 && static_cast<long>(tick) >= stall_after_) {
        std::unique_lock<std::mutex> lk(mu_);
        cv_.wait(lk, [this] { return quit_; });
        return;
      }
      if (disconnect_after_ >= 0 && static_cast<long>(tick) >= disconnect_after_) {
        driver_->unplugged(info_);
        std::unique_lock<std::mutex> lk(mu_);
        cv_.wait(lk, [this] { return quit_; });
        return;
      }
      const int fps = 30;  // every mode this device offers runs at 30 Hz
      const auto due = t0 + duration_cast<Clock::duration>(duration<double>(tick / (fps * fps_scale_)));
      {
        std::unique_lock<std::mutex> lk(mu_);
        if (cv_.wait_until(lk, due, [this] { return quit_; })) return;
      }
      const int64_t ts = static_cast<int64_t>(std::llround(tick * 1e6 / fps));
      std::lock_guard<std::mutex> lock(emit_mu_);
      double units = 1000.0;  // the depth stream's unit; colour alone does not care
      for (auto* s : streams_)
        if (s->type() == ONI_SENSOR_DEPTH && s->videoMode().pixelFormat == ONI_PIXEL_FORMAT_DEPTH_100_UM) units = 10000.0;
      bool rendered = false, ended = false;
      for (auto* s : streams_) {
        if (!s->started()) continue;
        const OniVideoMode m = s->videoMode();
        if (!rendered || m.resolutionX != view.w || m.resolutionY != view.h) {
          bool ok = false;
          try {
            ok = render(tick, m.resolutionX, m.resolutionY, units, view);
          } catch (const std::exception& e) {  // never into OpenNI's threads
            std::fprintf(stderr, "rgbdvo fake driver: rendering tick %llu failed: %s\n", static_cast<unsigned long long>(tick), e.what());
          }
          if (!ok) {
            ended = true;
            break;
          }
          rendered = true;
        }
        s->emit(tick, ts, view.depth.data(), view.rgb.data(), m);
      }
      if (ended) {  // the scenario is over: like a sensor that stops delivering
        stall_after_ = static_cast<long>(tick);
        continue;
      }
      ++tick;
    }
  }

  FakeDriver* driver_;
  OniDeviceInfo info_;
  long disconnect_after_ = -1, stall_after_ = -1;
  bool registration_supported_ = true;
  double fps_scale_ = 1.0;
  OniImageRegistrationMode registration_ = ONI_IMAGE_REGISTRATION_OFF;
  std::vector<OniVideoMode> depth_modes_, color_modes_;
  OniSensorInfo sensors_[2];
  std::mutex mu_;       // quit_ and the wait
  std::mutex emit_mu_;  // the stream list and frame emission
  std::condition_variable cv_;
  bool quit_ = false;
  std::vector<FakeStream*> streams_;
  std::vector<float> depth_m_;
  std::string scenario_;
  uint64_t seed_ = 0;
  int frames_ = 0;
#ifdef RGBDVO_FAKE_HAVE_SYNTH
  std::unique_ptr<rgbdvo::synth::Sequence> sequence_;
#endif
  std::thread thread_;
};

OniStatus FakeStream::start() {
  started_ = true;
  device_->streamStateChanged();
  return ONI_STATUS_OK;
}
void FakeStream::stop() {
  // Taking the emission lock: once stop() returns, no frame of this stream is in flight (Debian's
  // DummyDevice lacks this and crashes when a stream is destroyed right after stopping it).
  std::lock_guard<std::mutex> lock(device_->emitMutex());
  started_ = false;
}

oni::driver::DeviceBase* FakeDriver::deviceOpen(const char* uri, const char* /*mode*/) {
  OniDeviceInfo info;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const Entry* found = nullptr;
    for (const auto& e : entries_)
      if (e.connected && std::strcmp(e.info.uri, uri) == 0) found = &e;
    if (!found) {
      getServices().errorLoggerAppend("rgbdvo fake driver: no connected device '%s'", uri);
      return nullptr;
    }
    info = found->info;
  }
  if (const char* sc = std::getenv("RGBDVO_FAKE_SCENARIO"); sc && *sc) {
#ifdef RGBDVO_FAKE_HAVE_SYNTH
    try {
      rgbdvo::synth::scenarioInfo(sc);
    } catch (const std::exception& e) {
      getServices().errorLoggerAppend("rgbdvo fake driver: RGBDVO_FAKE_SCENARIO=%s: %s", sc, e.what());
      return nullptr;
    }
#else
    getServices().errorLoggerAppend("rgbdvo fake driver: RGBDVO_FAKE_SCENARIO=%s: built without the synthetic bench", sc);
    return nullptr;
#endif
  }
  try {
    return new FakeDevice(this, info);
  } catch (const std::exception& e) {
    getServices().errorLoggerAppend("rgbdvo fake driver: cannot open '%s': %s", uri, e.what());
    return nullptr;
  }
}

void FakeDriver::deviceClose(oni::driver::DeviceBase* device) { delete device; }

}  // namespace

ONI_EXPORT_DRIVER(FakeDriver)
