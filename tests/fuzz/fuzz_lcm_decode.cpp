// libFuzzer harness: the decoders of rgbdvo's LCM messages (pose_t, odometry_t,
// tuning_event_t), as a subscriber runs them on whatever arrives. First byte picks the type.
// Contract checked: decode either fails (< 0, or an exception: lcm-gen's decode throws
// std::length_error for a negative array count, which LcmListener catches and counts as a decode
// error) or consumes at most the input, and a decoded message re-encodes to bytes that decode
// back to the same message.
#include "fuzz_common.hpp"
#include "rgbdvo/odometry_t.hpp"
#include "rgbdvo/pose_t.hpp"
#include "rgbdvo/tuning_event_t.hpp"

#include <cstring>
#include <new>
#include <stdexcept>

namespace {

template <class Msg>
std::string encoded(const Msg& m) {
  // getEncodedSize counts std::string::size(), encode writes C strings: a decoded string with a
  // NUL encodes shorter than announced. Only a failed encode is an error here.
  std::string out(static_cast<size_t>(m.getEncodedSize()), '\0');
  const int n = m.encode(&out[0], 0, static_cast<int>(out.size()));
  if (n < 0) std::abort();
  out.resize(static_cast<size_t>(n));
  return out;
}

template <class Msg>
void check(const uint8_t* data, size_t size) {
  Msg m;
  int n = -1;
  try {
    n = m.decode(data, 0, static_cast<int>(size));
  } catch (const std::length_error&) {
    return;  // a negative count (what LcmListener counts as a decode error)
  } catch (const std::bad_alloc&) {
    return;
  }
  if (n < 0) return;
  if (static_cast<size_t>(n) > size) std::abort();
  // Re-encoding is stable (not always the input's size: lcm-gen strings are C strings, so a
  // decoded string holding a NUL re-encodes shorter).
  const std::string again = encoded(m);
  Msg m2;
  if (m2.decode(again.data(), 0, static_cast<int>(again.size())) != static_cast<int>(again.size())) std::abort();
  if (encoded(m2) != again) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rgbdvo::pose_t p{};
  p.utime = 1305031102175304;
  p.orientation[0] = 1;
  rgbdvo::odometry_t o{};
  o.seq = 7;
  o.status = rgbdvo::odometry_t::STATUS_RANSAC_FAILED;
  rgbdvo::tuning_event_t t{};
  t.kind = rgbdvo::tuning_event_t::KIND_FINISHED;
  t.n_extra = 2;
  t.extra_names = {"akaze_octaves", "max_hamming"};
  t.extra_old = {4, 120};
  t.extra_new = {3, 90};
  t.message = "applied";
  rgbdvo::tuning_event_t empty{};
  rgbdvo::fuzz::maybeWriteSeeds({std::string(1, '\0') + encoded(p), std::string(1, '\1') + encoded(o), std::string(1, '\2') + encoded(t),
                         std::string(1, '\2') + encoded(empty), std::string(1, '\1'), std::string(1, '\2') + std::string(8, '\xff')});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size > 1 << 20) return 0;
  switch (data[0] % 3) {
    case 0: check<rgbdvo::pose_t>(data + 1, size - 1); break;
    case 1: check<rgbdvo::odometry_t>(data + 1, size - 1); break;
    default: check<rgbdvo::tuning_event_t>(data + 1, size - 1); break;
  }
  return 0;
}
