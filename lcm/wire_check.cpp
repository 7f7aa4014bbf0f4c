#include "lcm/wire_check.hpp"

#include <algorithm>
#include <climits>
#include <cstdint>
#include <vector>

namespace rgbdvo {
namespace lcmwire {

namespace {

// Walks an LCM encoding (big endian throughout). The first failure is kept; every later call is
// a no-op, so a walk reads as the field list of the .lcm file.
class Walker {
 public:
  Walker(const void* data, size_t size, const char* type)
      : p_(static_cast<const uint8_t*>(data)), size_(size), type_(type) {
    // The generated decode takes the length as an int.
    if (size_ > static_cast<size_t>(INT_MAX)) fail("buffer", "of " + std::to_string(size_) + " bytes is larger than INT_MAX");
  }

  /// The fingerprint: 8 bytes equal to the type's hash.
  void fingerprint(int64_t expected) {
    if (!need(8, "fingerprint")) return;
    const uint64_t got = readBig(8);
    if (static_cast<int64_t>(got) != expected) {
      pos_ -= 8;
      fail("fingerprint", "is not " + std::string(type_) + "'s");
    }
  }
  /// `count` fixed-size fields of `bytes` each.
  void fixed(const char* field, size_t bytes, size_t count = 1) {
    if (count > (size_ - pos_) / bytes) {
      fail(field, "needs " + std::to_string(bytes * count) + " bytes, " + std::to_string(size_ - pos_) + " left");
      return;
    }
    if (!failed_) pos_ += bytes * count;
  }
  /// An int16 array count; < 0 fails. Returns the count (0 after a failure).
  int count16(const char* field) {
    if (!need(2, field)) return 0;
    const int16_t n = static_cast<int16_t>(readBig(2));
    if (n < 0) {
      pos_ -= 2;
      fail(field, "(an array count) is " + std::to_string(n) + ", must be >= 0");
      return 0;
    }
    return n;
  }
  /// A string: int32 length counting the NUL, >= 1 and at most what is left, then the bytes.
  void string(const char* field) {
    if (!need(4, field)) return;
    const int32_t len = static_cast<int32_t>(readBig(4));
    if (len < 1 || static_cast<size_t>(len) > size_ - pos_) {
      pos_ -= 4;
      fail(field, "has string length " + std::to_string(len) + ", must be 1.." + std::to_string(size_ - pos_ - 4) +
                      " (it counts the NUL and must fit in the message)");
      return;
    }
    pos_ += static_cast<size_t>(len);
  }
  WireCheck result() const {
    WireCheck c;
    c.ok = !failed_;
    c.size = failed_ ? 0 : pos_;
    c.why = why_;
    return c;
  }

 private:
  bool need(size_t bytes, const char* field) {
    if (failed_) return false;
    if (size_ - pos_ < bytes) {
      fail(field, "needs " + std::to_string(bytes) + " bytes, " + std::to_string(size_ - pos_) + " left");
      return false;
    }
    return true;
  }
  uint64_t readBig(int bytes) {
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v = (v << 8) | p_[pos_++];
    return v;
  }
  void fail(const char* field, const std::string& what) {
    if (failed_) return;
    failed_ = true;
    why_ = std::string(type_) + ": " + field + " at byte " + std::to_string(pos_) + " " + what;
  }

  const uint8_t* p_;
  size_t size_;
  size_t pos_ = 0;
  const char* type_;
  bool failed_ = false;
  std::string why_;
};

constexpr size_t kI8 = 1, kI16 = 2, kI32 = 4, kI64 = 8, kF32 = 4, kF64 = 8, kBool = 1;

// Every rgbdvo type opens with its fingerprint and `int64_t utime`: the walk of Msg checks those,
// then `fields(w)` walks the rest of its .lcm field list.
template <class Msg, class Fields>
WireCheck walk(const void* data, size_t size, Fields fields) {
  Walker w(data, size, Msg::getTypeName());
  w.fingerprint(Msg::getHash());
  w.fixed("utime", kI64);
  fields(w);
  return w.result();
}

}  // namespace

WireCheck check(const void* data, size_t size, const rgbdvo::pose_t*) {
  return walk<rgbdvo::pose_t>(data, size, [](Walker& w) {
    w.fixed("pos", kF64, 3);
    w.fixed("vel", kF64, 3);
    w.fixed("orientation", kF64, 4);
    w.fixed("rotation_rate", kF64, 3);
    w.fixed("accel", kF64, 3);
  });
}

WireCheck check(const void* data, size_t size, const rgbdvo::odometry_t*) {
  return walk<rgbdvo::odometry_t>(data, size, [](Walker& w) {
    w.fixed("seq", kI64);
    w.fixed("ref_seq", kI64);
    w.fixed("is_keyframe", kBool);
    w.fixed("status", kI8);
    w.fixed("reference_reset", kBool);
    w.fixed("translation", kF64, 3);
    w.fixed("orientation", kF64, 4);
    w.fixed("n_detected .. n_loop2", kI32, 5);
    w.fixed("residual_rms_m, d_e1_used_m, d_e2_used_m", kF64, 3);
    w.fixed("raises1, raises2", kI16, 2);
    w.fixed("t_detect_ms .. t_total_ms", kF32, 7);
    w.fixed("dropped_frames, skipped_frames", kI64, 2);
    w.fixed("params_version", kI32);
    w.fixed("covariance_valid", kBool);
    w.fixed("covariance", kF64, 36);
    w.fixed("device_utime", kI64);
  });
}

WireCheck decodeChecked(const void* data, size_t size, rgbdvo::odometry_t& msg) {
  // Earlier odometry_t versions: the current fields up to a point (all fixed-size), under
  // another fingerprint. Decoded as the current type with the fields appended since then zero.
  struct Earlier {
    uint64_t fingerprint;
    size_t size;
    const char* what;
  };
  static constexpr Earlier kEarlier[] = {
      {0x1b505cace1f67883ULL, 187, "odometry_t from before the covariance fields"},
      {0x8c9ae8aee275d8c6ULL, 187 + kBool + 36 * kF64, "odometry_t from before device_utime"},
  };
  constexpr size_t kCurrentSize = 187 + kBool + 36 * kF64 + kI64;
  const auto* p = static_cast<const uint8_t*>(data);
  uint64_t fp = 0;
  if (size >= 8)
    for (int i = 0; i < 8; ++i) fp = (fp << 8) | p[i];
  for (const Earlier& e : kEarlier) {
    if (fp != e.fingerprint) continue;
    std::vector<uint8_t> buf(p, p + std::min(size, e.size));
    const uint64_t now = static_cast<uint64_t>(rgbdvo::odometry_t::getHash());
    for (int i = 0; i < 8; ++i) buf[i] = static_cast<uint8_t>(now >> (8 * (7 - i)));
    if (buf.size() == e.size) buf.resize(kCurrentSize, 0);
    WireCheck c = decodeChecked<rgbdvo::odometry_t>(buf.data(), buf.size(), msg);
    if (!c.ok) c.why = std::string(e.what) + ": " + c.why;
    else c.size = e.size;
    return c;
  }
  return decodeChecked<rgbdvo::odometry_t>(data, size, msg);
}

WireCheck check(const void* data, size_t size, const rgbdvo::tuning_event_t*) {
  return walk<rgbdvo::tuning_event_t>(data, size, [](Walker& w) {
    w.fixed("kind", kI8);
    w.fixed("job_id, trigger_seq, window_first_seq, window_last_seq", kI64, 4);
    w.fixed("evaluations", kI32);
    w.fixed("duration_ms", kF64);
    w.fixed("theta_old", kF64, 5);
    w.fixed("theta_new", kF64, 5);
    const int n_extra = w.count16("n_extra");
    for (int i = 0; i < n_extra; ++i) w.string("extra_names[]");
    w.fixed("extra_old", kF64, static_cast<size_t>(n_extra));
    w.fixed("extra_new", kF64, static_cast<size_t>(n_extra));
    w.fixed("fitness_before, fitness_after", kF64, 2);
    w.fixed("params_version", kI32);
    w.string("message");
  });
}

WireCheck check(const void* data, size_t size, const rgbdvo::info_t*) {
  return walk<rgbdvo::info_t>(data, size, [](Walker& w) {
    w.string("version");
    w.string("source");
    w.string("params");
    w.fixed("body_camera_translation", kF64, 3);
    w.fixed("body_camera_orientation", kF64, 4);
    w.string("frames");
  });
}

}  // namespace lcmwire
}  // namespace rgbdvo
