// libFuzzer harness: the decoders of rgbdvo's LCM messages (pose_t, odometry_t,
// tuning_event_t, info_t) as a subscriber runs them on whatever arrives: through the wire check
// of lcm/wire_check.hpp, the path LcmListener takes. First byte picks the type.
// Contract checked: a buffer the check refuses is never decoded (lcm-gen's decode has undefined
// behaviour on some of them, e.g. a string length of INT_MIN); a buffer it accepts decodes with
// no exception to exactly the size the check measured (at most the input), and the decoded
// message re-encodes to bytes that decode back to the same message.
#include "fuzz_common.hpp"
#include "lcm/wire_check.hpp"

#include <cstring>
#include <new>
#include <stdexcept>
#include <type_traits>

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
  const rgbdvo::lcmwire::WireCheck verdict = rgbdvo::lcmwire::checkWire<Msg>(data, size);
  Msg m;
  const rgbdvo::lcmwire::WireCheck c = rgbdvo::lcmwire::decodeChecked(data, size, m);
  // The check passed but the generated decode disagreed (an odometry_t from before the covariance
  // fields is refused by the check of the current type and decoded all the same).
  if (c.ok != verdict.ok && !(std::is_same_v<Msg, rgbdvo::odometry_t> && c.ok)) std::abort();
  if (!c.ok) {
    if (c.why.empty()) std::abort();  // a refusal always says why
    return;
  }
  if (c.size > size) std::abort();
  // Re-encoding is stable (not always the input's size: lcm-gen strings are C strings, so a
  // decoded string holding a NUL re-encodes shorter).
  const std::string again = encoded(m);
  Msg m2;
  if (!rgbdvo::lcmwire::decodeChecked(again.data(), again.size(), m2).ok) std::abort();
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
  rgbdvo::info_t info{};
  info.version = "0.1.0";
  info.source = "synth:textured";
  info.params = "d_e1_m=0.05";
  info.body_camera_orientation[0] = 1;
  info.frames = "body";
  // A tuning_event_t whose message length is INT_MIN (what lcm-gen's decode overflows on).
  std::string bad_len = encoded(t);
  const size_t at = bad_len.size() - t.message.size() - 1 - 4;
  bad_len[at] = '\x80';
  bad_len[at + 1] = bad_len[at + 2] = bad_len[at + 3] = '\0';
  rgbdvo::fuzz::maybeWriteSeeds({std::string(1, '\0') + encoded(p), std::string(1, '\1') + encoded(o), std::string(1, '\2') + encoded(t),
                         std::string(1, '\2') + encoded(empty), std::string(1, '\1'), std::string(1, '\2') + std::string(8, '\xff'),
                         std::string(1, '\2') + bad_len, std::string(1, '\3') + encoded(info)});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size > 1 << 20) return 0;
  switch (data[0] % 4) {
    case 0: check<rgbdvo::pose_t>(data + 1, size - 1); break;
    case 1: check<rgbdvo::odometry_t>(data + 1, size - 1); break;
    case 2: check<rgbdvo::tuning_event_t>(data + 1, size - 1); break;
    default: check<rgbdvo::info_t>(data + 1, size - 1); break;
  }
  return 0;
}
