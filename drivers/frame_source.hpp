/// The one interface every frame source implements (TUM replay, synthetic bench, OpenNI2).
#pragma once

#include "rgbdvo/core/camera.hpp"
#include "rgbdvo/core/frame.hpp"

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

namespace rgbdvo {

/// What a source hands out on each call.
struct SourceItem {
  enum class Kind {
    kFrame,     ///< `frame` is valid
    kBadFrame,  ///< this frame could not be read; `error` says why; the stream goes on (count and skip)
    kEnd,       ///< normal end of stream
    kFailed,    ///< the stream broke (device gone, list unreadable); `error` says why; stop cleanly
  };
  Kind kind = Kind::kEnd;
  Frame frame;
  std::string error;  ///< one line, naming the file/line or device and the expectation
};

/// Fatal configuration errors (missing folder, no device) are thrown from the constructor or
/// factory as SourceError with a one-line message.
struct SourceError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Next item. Blocks at most until a frame is available (live devices) or returns kEnd/kFailed.
  /// Frames are delivered with consecutive seq starting at 0 (bad frames consume a seq too).
  virtual SourceItem next() = 0;
  /// Intrinsics of the delivered frames (registered depth).
  virtual CameraIntrinsics camera() const = 0;
  /// One line for logs: "tum:/path (144 frames)".
  virtual std::string describe() const = 0;
  /// True when frames come from a live sensor (no pacing is applied to them).
  virtual bool isLive() const { return false; }
  /// Frames the stream will deliver when known in advance (replays: TUM folder, scenario,
  /// .oni), else -1 (live devices). For progress displays; bad frames count too.
  virtual int64_t frameCount() const { return -1; }
};

/// Options common to all sources, from the CLI or YAML.
struct SourceOptions {
  std::string camera_preset;   ///< override the source's own camera ("" = source default)
  std::string camera_file;     ///< YAML camera file ("" = none)
  uint64_t seed = 0;           ///< synthetic sources
  int frames = 0;              ///< synthetic sources: number of frames (0 = scenario default)
  double playback_speed = 1.0; ///< .oni playback
  bool reconnect = false;      ///< live devices: wait and reconnect instead of ending
};

/// Opens "tum:DIR", "synth:NAME", "openni2:" (first device), "openni2:URI" or
/// "openni2:FILE.oni". Throws SourceError with a one-line message on any failure.
std::unique_ptr<FrameSource> openSource(const std::string& spec, const SourceOptions& opt = {});

}  // namespace rgbdvo
