/// A check of the bytes on the wire before lcm-gen's generated decode sees them.
///
/// lcm-gen 1.3.1's C++ decode trusts every length it reads. For a string it reads the int32
/// length (which counts the terminating NUL) and checks only `len > maxlen - pos`, then calls
/// `assign(p, len - 1)`: a length of INT_MIN overflows `len - 1` (signed overflow, undefined) and
/// a length <= 0 asks std::string for about SIZE_MAX bytes (a read far past the buffer, or an
/// exception). An array count below 0 makes `resize` throw. liblcm is not ours to patch, so
/// every buffer a subscriber receives is first walked here, field by field in the order of
/// lcm/types/*.lcm: the 8-byte fingerprint must be the type's, every array count must be >= 0,
/// every string length must be >= 1 and fit in what is left, and every fixed-size field must
/// fit. Only a buffer that passes is handed to the generated decode (decodeChecked), which then
/// cannot fail.
///
/// The walk mirrors the .lcm files; tests/test_reliability.cpp checks it against the generated
/// encoder for every type (a walk that disagrees with encode() fails there).
#pragma once

#include "rgbdvo/info_t.hpp"
#include "rgbdvo/odometry_t.hpp"
#include "rgbdvo/pose_t.hpp"
#include "rgbdvo/tuning_event_t.hpp"

#include <cstddef>
#include <string>

namespace rgbdvo {
namespace lcmwire {

/// The verdict on one buffer: `ok` with the bytes an encoding of the type takes (`size`, at most
/// the buffer: LCM decoders ignore trailing bytes), or not ok with the reason (`why`, one line
/// naming the type, the field and the byte offset).
struct WireCheck {
  bool ok = false;
  size_t size = 0;
  std::string why;
};

WireCheck check(const void* data, size_t size, const rgbdvo::pose_t*);
WireCheck check(const void* data, size_t size, const rgbdvo::odometry_t*);
WireCheck check(const void* data, size_t size, const rgbdvo::tuning_event_t*);
WireCheck check(const void* data, size_t size, const rgbdvo::info_t*);

/// check() for the type Msg.
template <class Msg>
WireCheck checkWire(const void* data, size_t size) {
  return check(data, size, static_cast<const Msg*>(nullptr));
}

/// Decodes `msg` only when the buffer passes the check. Returns the check's verdict; when it is
/// ok the generated decode has filled `msg` (a decode that still disagrees, which the fuzzer
/// would catch, is reported as not ok too).
template <class Msg>
WireCheck decodeChecked(const void* data, size_t size, Msg& msg) {
  WireCheck c = checkWire<Msg>(data, size);
  if (!c.ok) return c;
  int n = -1;
  try {
    n = msg.decode(data, 0, static_cast<int>(size));
  } catch (const std::exception& e) {
    c.why = std::string(Msg::getTypeName()) + ": the generated decode threw after the wire check passed: " + e.what();
    c.ok = false;
    return c;
  }
  if (n < 0 || static_cast<size_t>(n) != c.size) {
    c.why = std::string(Msg::getTypeName()) + ": the generated decode returned " + std::to_string(n) +
            " after the wire check measured " + std::to_string(c.size) + " bytes";
    c.ok = false;
  }
  return c;
}

/// odometry_t: as the template, and a message from before its covariance fields (the older
/// fingerprint) is decoded too, with covariance_valid false and the covariance zero.
WireCheck decodeChecked(const void* data, size_t size, rgbdvo::odometry_t& msg);

}  // namespace lcmwire
}  // namespace rgbdvo
