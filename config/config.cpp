#include "config/config.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include "config/online_settings.hpp"
#include "core/text.hpp"

#include <sched.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <type_traits>
#include <variant>

namespace rgbdvo {

namespace {

std::string where(const std::string& path, const YAML::Node& n) {
  return path + ":" + std::to_string(n.Mark().line + 1);
}

// A scalar as it appears in the file, quoted and escaped for a message.
std::string shown(const std::string& s) { return "'" + escapeForMessage(s, 80) + "'"; }

// The key of a map entry as a string; a key that is itself a list or map is refused.
std::string keyOf(const std::string& path, const YAML::Node& k) {
  if (!k.IsScalar()) throw ConfigError(where(path, k) + ": expected a plain key (a name), not a list or map");
  return k.Scalar();
}

// yaml-cpp keeps every entry of a map whose key repeats, and lookups see only the first: refuse
// duplicates anywhere in the document, so that no setting is silently ignored.
void refuseDuplicateKeys(const std::string& path, const YAML::Node& n, int depth = 0) {
  if (depth > 64) throw ConfigError(where(path, n) + ": nested more than 64 levels deep");
  if (n.IsMap()) {
    std::map<std::string, int> seen;
    for (const auto& kv : n) {
      if (kv.first.IsScalar()) {
        const auto [it, fresh] = seen.emplace(kv.first.Scalar(), kv.first.Mark().line + 1);
        if (!fresh)
          throw ConfigError(where(path, kv.first) + ": duplicate key " + shown(kv.first.Scalar()) + " (first at line " +
                            std::to_string(it->second) + "), expected each key once");
      }
      refuseDuplicateKeys(path, kv.second, depth + 1);
    }
  } else if (n.IsSequence()) {
    for (const auto& e : n) refuseDuplicateKeys(path, e, depth + 1);
  }
}

// Refuses YAML aliases (*name) before the document is built. yaml-cpp shares an aliased node
// rather than copying it, but every walk over the tree (refuseDuplicateKeys, the readers) visits
// it once per reference: ten levels of nine aliases each (a 442-byte file) are 9^10 visits,
// minutes of work before any error. Settings files have no use for aliases, so the event parser
// (linear in the text) stops at the first one, naming its line.
//
// It also keeps each document's start: yaml-cpp 0.7 does not consume a stray flow indicator at
// block level (a file ",a 1"), so HandleNextDocument reports a new, empty document at the same
// place for ever (jbeder/yaml-cpp#1040); loadFile stops when a document starts where the last did.
class AliasRefuser : public YAML::EventHandler {
 public:
  explicit AliasRefuser(const std::string& path) : path_(path) {}
  void OnDocumentStart(const YAML::Mark& mark) override { document_start_ = mark; }
  const YAML::Mark& documentStart() const { return document_start_; }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override {
    throw ConfigError(path_ + ":" + std::to_string(mark.line + 1) +
                      ": YAML alias (*name): not supported in settings files, expected each value written out");
  }
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}

 private:
  const std::string& path_;
  YAML::Mark document_start_;
};

YAML::Node loadFile(const std::string& path) {
  if (const std::string why = regularFileProblem(path); !why.empty()) throw ConfigError(path + ": " + why);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open for reading: " + std::strerror(errno));
  std::string text;
  char buf[65536];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    text.append(buf, static_cast<size_t>(in.gcount()));
    if (text.size() > kMaxYamlFileBytes)
      throw ConfigError(path + ": larger than " + std::to_string(kMaxYamlFileBytes / (1024 * 1024)) +
                        " MiB, expected a YAML settings file");
  }
  if (in.bad()) throw ConfigError(path + ": read error");
  if (text.find('\0') != std::string::npos) throw ConfigError(path + ": contains NUL bytes, expected a YAML text file");
  YAML::Node root;
  try {
    {
      std::istringstream in_text(text);
      YAML::Parser parser(in_text);
      YAML::Mark previous_start;
      AliasRefuser refuser(path);
      for (int documents = 0; parser.HandleNextDocument(refuser); ++documents) {
        const YAML::Mark start = refuser.documentStart();
        if (documents > 0 && start.pos == previous_start.pos)
          throw ConfigError(path + ":" + std::to_string(start.line + 1) + ":" + std::to_string(start.column + 1) +
                            ": not valid YAML: the parser cannot read past this point (a stray ',', ']' or '}'?)");
        previous_start = start;
      }
    }
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + escapeForMessage(e.msg, 160));
  }
  refuseDuplicateKeys(path, root);
  return root;
}

std::string asString(const std::string& path, const std::string& key, const YAML::Node& v) {
  if (!v.IsScalar()) throw ConfigError(where(path, v) + ": " + key + ": expected a string, not a list or map");
  return v.Scalar();
}

double asNumber(const std::string& path, const std::string& key, const YAML::Node& v) {
  if (!v.IsScalar()) throw ConfigError(where(path, v) + ": " + key + ": expected a number");
  const std::string s = v.Scalar();
  char* end = nullptr;
  errno = 0;
  const double d = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(d) || errno == ERANGE)
    throw ConfigError(where(path, v) + ": " + key + " = " + shown(s) + ": expected a finite number");
  return d;
}

// A decimal integer (optional sign, digits only: no fraction, exponent or hex), range-checked as
// written, before any conversion.
long long asInteger(const std::string& path, const std::string& key, const YAML::Node& v, long long lo, long long hi) {
  if (!v.IsScalar()) throw ConfigError(where(path, v) + ": " + key + ": expected an integer");
  const std::string s = v.Scalar();
  bool ok = !s.empty();
  for (size_t i = 0; i < s.size() && ok; ++i) ok = std::isdigit(static_cast<unsigned char>(s[i])) || (i == 0 && (s[i] == '-' || s[i] == '+') && s.size() > 1);
  if (!ok) throw ConfigError(where(path, v) + ": " + key + " = " + shown(s) + ": expected an integer");
  char* end = nullptr;
  errno = 0;
  const long long n = std::strtoll(s.c_str(), &end, 10);
  if (errno == ERANGE || n < lo || n > hi)
    throw ConfigError(where(path, v) + ": " + key + " = " + shown(s) + ": must be an integer in [" + std::to_string(lo) + ", " +
                      std::to_string(hi) + "]");
  return n;
}

uint64_t asUnsigned64(const std::string& path, const std::string& key, const YAML::Node& v, double hi) {
  if (!v.IsScalar()) throw ConfigError(where(path, v) + ": " + key + ": expected an integer");
  const std::string s = v.Scalar();
  bool ok = !s.empty();
  for (char c : s) ok = ok && std::isdigit(static_cast<unsigned char>(c));
  char* end = nullptr;
  errno = 0;
  const unsigned long long n = ok ? std::strtoull(s.c_str(), &end, 10) : 0;
  const uint64_t top = hi >= 18446744073709551615.0 ? std::numeric_limits<uint64_t>::max() : static_cast<uint64_t>(hi);
  if (!ok || errno == ERANGE || n > top)
    throw ConfigError(where(path, v) + ": " + key + " = " + shown(s) + ": must be an integer in [0, " + std::to_string(top) + "]");
  return static_cast<uint64_t>(n);
}

// online_tuner.cpu: auto, none, or a CPU this process may run on (sched_getaffinity). A CPU the
// machine does not have is refused here, naming the file and line, instead of the pinning
// failing silently later.
std::string cpuSetting(const std::string& path, const YAML::Node& v) {
  const std::string key = "online_tuner.cpu";
  const std::string s = asString(path, key, v);
  if (s == "auto" || s == "none") return s;
  bool digits = !s.empty() && s.size() <= 6;
  for (char c : s) digits = digits && std::isdigit(static_cast<unsigned char>(c));
  if (!digits) throw ConfigError(where(path, v) + ": " + key + " = " + shown(s) + ": expected auto, none or a CPU number");
  const int cpu = std::stoi(s);
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof set, &set) != 0) return s;  // unknown: the tuner's pinning reports it
  if (cpu >= CPU_SETSIZE || !CPU_ISSET(cpu, &set)) {
    std::string usable;
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &set)) usable += (usable.empty() ? "" : ",") + std::to_string(c);
    throw ConfigError(where(path, v) + ": " + key + " = " + shown(s) + ": this process may run on CPUs " + usable + " (" +
                      std::to_string(CPU_COUNT(&set)) + " in all), expected auto, none or one of them");
  }
  return s;
}

std::string knownParams() {
  std::string k;
  for (const auto& s : paramTable()) k += (k.empty() ? "" : ", ") + std::string(s.name);
  return k;
}

VoParams paramsFromNode(const std::string& path, const YAML::Node& map, VoParams p) {
  if (!map.IsMap()) throw ConfigError(where(path, map) + ": expected a map of parameter: value");
  // The method first: it sets the defaults of akaze_sublevels and tau_a, which a key of the same
  // map then overrides whatever the order.
  for (const auto& kv : map) {
    if (!kv.first.IsScalar() || kv.first.Scalar() != "method") continue;
    VoMethod m;
    if (!kv.second.IsScalar() || !parseMethod(kv.second.Scalar(), &m))
      throw ConfigError(where(path, kv.second) + ": method: expected paper or keyframe");
    selectMethod(&p, m);
  }
  for (const auto& kv : map) {
    const std::string key = keyOf(path, kv.first);
    const ParamSpec* s = findParam(key);
    if (!s) throw ConfigError(where(path, kv.first) + ": unknown key " + shown(key) + " (known: " + knownParams() + ")");
    if (key == "method") continue;
    // Integer fields take integers only, range-checked before conversion (no rounding of 4.6,
    // no truncation of 1.9, no 1e19 collapsing into another seed).
    std::visit(
        [&](auto m) {
          using T = std::remove_reference_t<decltype(p.*m)>;
          if constexpr (std::is_same_v<T, uint64_t>) {
            p.*m = asUnsigned64(path, key, kv.second, s->hi);
          } else if constexpr (std::is_integral_v<T>) {
            p.*m = static_cast<T>(asInteger(path, key, kv.second, static_cast<long long>(std::ceil(s->lo)),
                                            static_cast<long long>(std::floor(s->hi))));
          } else {
            const double v = asNumber(path, key, kv.second);
            if (!(v >= s->lo && v <= s->hi)) {
              std::ostringstream os;
              os << where(path, kv.second) << ": " << key << " = " << v << ": must be in [" << s->lo << ", " << s->hi << "]";
              throw ConfigError(os.str());
            }
            p.*m = v;
          }
        },
        s->field);
  }
  if (std::string err = validate(p); !err.empty()) throw ConfigError(path + ": " + err);
  return p;
}

CameraIntrinsics cameraFromNode(const std::string& path, const YAML::Node& m) {
  if (!m.IsMap()) throw ConfigError(where(path, m) + ": camera: expected a map");
  CameraIntrinsics c;
  bool have_fx = false, have_fy = false, fy_is_fx = false;
  if (m["preset"]) {
    try {
      c = CameraIntrinsics::preset(asString(path, "camera.preset", m["preset"]));
    } catch (const std::invalid_argument& e) {
      throw ConfigError(where(path, m["preset"]) + ": " + e.what());
    }
  }
  for (const auto& kv : m) {
    const std::string key = keyOf(path, kv.first);
    if (key == "preset") continue;
    if (key == "distortion") {
      if (!kv.second.IsSequence() || kv.second.size() != 5)
        throw ConfigError(where(path, kv.second) + ": distortion: expected a list of 5 numbers [k1, k2, p1, p2, k3]");
      for (int i = 0; i < 5; ++i) c.distortion[i] = asNumber(path, "distortion", kv.second[i]);
      continue;
    }
    if (key == "width") c.width = static_cast<int>(asInteger(path, "camera.width", kv.second, 1, kMaxImageSide));
    else if (key == "height") c.height = static_cast<int>(asInteger(path, "camera.height", kv.second, 1, kMaxImageSide));
    else if (key == "fx") c.fx = asNumber(path, "camera.fx", kv.second), have_fx = true;
    else if (key == "fy") {
      // `fy: fx` says square pixels in so many words (resolved after the loop, whatever the order).
      if (kv.second.IsScalar() && kv.second.Scalar() == "fx") fy_is_fx = true;
      else c.fy = asNumber(path, "camera.fy", kv.second);
      have_fy = true;
    }
    else if (key == "cx") c.cx = asNumber(path, "camera.cx", kv.second);
    else if (key == "cy") c.cy = asNumber(path, "camera.cy", kv.second);
    else if (key == "depth_scale") c.depth_scale = asNumber(path, "camera.depth_scale", kv.second);
    else if (key == "rolling_shutter_ms") c.rolling_shutter_ms = asNumber(path, "camera.rolling_shutter_ms", kv.second);
    else throw ConfigError(where(path, kv.first) + ": unknown camera key " + shown(key) + " (known: preset, fx, fy, cx, cy, width, height, depth_scale, rolling_shutter_ms, distortion)");
  }
  if (fy_is_fx) c.fy = c.fx;
  if (std::string err = c.validate(); !err.empty()) throw ConfigError(path + ": " + err);
  // A focal length is never guessed: without a preset both are given, and an fx that overrides a
  // preset comes with its fy (else fy would silently stay the default's or the preset's).
  if (!m["preset"] && !have_fx) throw ConfigError(where(path, m) + ": camera.fx missing: expected the focal length in pixels, or a preset");
  if (!have_fy && (have_fx || !m["preset"]))
    throw ConfigError(where(path, m) + ": camera.fy missing: expected fy in pixels, or `fy: fx` for square pixels");
  return c;
}

// Largest |value| of a T_body_camera translation (m) or angle (degrees).
constexpr double kMaxExtrinsicValue = 1e6;

// T_body_camera: {translation: [x, y, z], rpy_deg: [roll, pitch, yaw]} (R = Rz Ry Rx) or
// {translation: [...], quaternion_wxyz: [w, x, y, z]}.
Eigen::Isometry3d extrinsicFromNode(const std::string& path, const YAML::Node& m) {
  const std::string key = "T_body_camera";
  if (!m.IsMap()) throw ConfigError(where(path, m) + ": " + key + ": expected a map with translation and rpy_deg or quaternion_wxyz");
  auto vec = [&](const YAML::Node& v, const std::string& name, size_t n) {
    if (!v.IsSequence() || v.size() != n)
      throw ConfigError(where(path, v) + ": " + key + "." + name + ": expected a list of " + std::to_string(n) + " numbers");
    std::vector<double> out;
    for (size_t i = 0; i < n; ++i) {
      // Finite (asNumber) and of a plausible size: 1e300 m or degrees would turn every published
      // pose into inf/nan downstream.
      const double d = asNumber(path, key + "." + name, v[i]);
      if (!(std::abs(d) <= kMaxExtrinsicValue)) {
        std::ostringstream os;
        os << where(path, v[i]) << ": " << key << "." << name << "[" << i << "] = " << d << ": must be in [-"
           << kMaxExtrinsicValue << ", " << kMaxExtrinsicValue << "]";
        throw ConfigError(os.str());
      }
      out.push_back(d);
    }
    return out;
  };
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  bool have_rotation = false;
  for (const auto& kv : m) {
    const std::string k = keyOf(path, kv.first);
    if (k == "translation") {
      const auto t = vec(kv.second, k, 3);
      T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    } else if (k == "rpy_deg" || k == "quaternion_wxyz") {
      if (have_rotation) throw ConfigError(where(path, kv.first) + ": " + key + ": give rpy_deg or quaternion_wxyz, not both");
      have_rotation = true;
      if (k == "rpy_deg") {
        const auto a = vec(kv.second, k, 3);
        const double d = M_PI / 180.0;
        T.linear() = rotationFromRpy(a[0] * d, a[1] * d, a[2] * d);
      } else {
        const auto q = vec(kv.second, k, 4);
        const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (!(std::abs(n - 1.0) <= 1e-3)) {
          std::ostringstream os;
          os << where(path, kv.second) << ": " << key << ".quaternion_wxyz has norm " << n << ": expected a unit quaternion (w, x, y, z)";
          throw ConfigError(os.str());
        }
        T.linear() = Eigen::Quaterniond(q[0] / n, q[1] / n, q[2] / n, q[3] / n).toRotationMatrix();
      }
    } else {
      throw ConfigError(where(path, kv.first) + ": unknown key '" + key + "." + k + "' (known: translation, rpy_deg, quaternion_wxyz)");
    }
  }
  if (!have_rotation) throw ConfigError(where(path, m) + ": " + key + ": missing rpy_deg or quaternion_wxyz");
  return T;
}

// One `section.key: value` entry of a run configuration, and its readers.
struct Entry {
  const std::string& path;
  std::string full;      // "section.key"
  const YAML::Node& v;   // the value
  const YAML::Node& key; // the key (for messages about the key itself)

  double num(double lo, double hi) const {
    const double d = asNumber(path, full, v);
    if (!(d >= lo && d <= hi)) {
      std::ostringstream os;
      os << where(path, v) << ": " << full << " = " << d << ": must be in [" << lo << ", " << hi << "]";
      throw ConfigError(os.str());
    }
    return d;
  }
  int integer(long long lo, long long hi) const { return static_cast<int>(asInteger(path, full, v, lo, hi)); }
  std::string text() const { return asString(path, full, v); }
  bool boolean() const {
    try {
      return v.as<bool>();
    } catch (const YAML::Exception&) {
      throw ConfigError(where(path, v) + ": " + full + ": expected true or false");
    }
  }
  // An LCM channel name: printable, no blanks (lcm-spy and lcm-logger's regexes would not tell
  // "A B" from "A"), not empty; remembered with its line for the duplicate check.
  std::string channel(std::map<std::string, std::string>& lines) const {
    const std::string c = text();
    bool ok = !c.empty() && c.size() <= 63;
    for (char ch : c) ok = ok && std::isgraph(static_cast<unsigned char>(ch));
    if (!ok)
      throw ConfigError(where(path, v) + ": " + full + " = " + shown(c) +
                        ": expected a channel name of 1 to 63 printable characters, no blanks");
    lines[full] = where(path, v);
    return c;
  }
};

// runtime: and lcm: entries.
void readRuntimeOrLcm(const Entry& e, RunConfig& rc, std::map<std::string, std::string>& channel_lines) {
  const std::string& full = e.full;
  if (full == "runtime.queue_capacity") rc.queue_capacity = e.integer(1, 1000);
  else if (full == "runtime.realtime") rc.realtime = e.boolean();
  else if (full == "lcm.url") rc.lcm_url = e.text();
  else if (full == "lcm.pose_channel") rc.pose_channel = e.channel(channel_lines);
  else if (full == "lcm.odometry_channel") rc.odometry_channel = e.channel(channel_lines);
  else if (full == "lcm.tuning_channel") rc.tuning_channel = e.channel(channel_lines);
  else if (full == "lcm.info_channel") rc.info_channel = e.channel(channel_lines);
  else if (full == "lcm.host_utime") rc.lcm_host_utime = e.boolean();
  else throw ConfigError(where(e.path, e.key) + ": unknown key " + shown(full));
}

// A numeric on-line setting, read as its table row says: its type and bounds.
void readOnlineSetting(const Entry& e, const OnlineSettingSpec& spec, OnlineTunerSettings& s) {
  std::visit(
      [&](auto m) {
        using T = std::remove_reference_t<decltype(s.*m)>;
        if constexpr (std::is_same_v<T, bool>) s.*m = e.boolean();
        else if constexpr (std::is_same_v<T, uint64_t>) s.*m = asUnsigned64(e.path, e.full, e.v, spec.hi);
        else if constexpr (std::is_integral_v<T>)
          s.*m = e.integer(static_cast<long long>(std::ceil(spec.lo)), static_cast<long long>(std::floor(spec.hi)));
        else s.*m = e.num(spec.lo, spec.hi);
      },
      spec.field);
}

// online_tuner: every onlineSettingTable() row, and the names and run-level keys.
void readOnlineTuner(const std::string& path, const YAML::Node& section, RunConfig& rc) {
  bool have_min_window = false, have_restore_frames = false;
  for (const auto& kv : section) {
    const std::string k = keyOf(path, kv.first);
    const Entry e{path, "online_tuner." + k, kv.second, kv.first};
    if (const OnlineSettingSpec* spec = findOnlineSetting(k)) {
      readOnlineSetting(e, *spec, rc.online);
      have_min_window = have_min_window || k == "min_window";
      have_restore_frames = have_restore_frames || k == "restore_frames";
    } else if (k == "enabled") rc.online_enabled = e.boolean();
    else if (k == "knob") rc.online_knob = e.text();
    else if (k == "fitness") rc.online_fitness = e.text();
    else if (k == "target_survivors") rc.online_target_survivors = e.num(1, 100000);
    else if (k == "cpu") rc.online_cpu = cpuSetting(path, kv.second);
    else if (k == "opencv_threads") rc.online_opencv_threads = e.integer(0, 256);
    else throw ConfigError(where(path, kv.first) + ": unknown key " + shown(e.full));
  }
  // Left out: at most the window (a short window still gets jobs and restore checks).
  const OnlineTunerSettings d;
  if (!have_min_window) rc.online.min_window = std::min(d.min_window, rc.online.window);
  if (!have_restore_frames) rc.online.restore_frames = std::min(d.restore_frames, rc.online.window);
}

// Two kinds of message on one channel would be decoded as each other by every subscriber.
void refuseSharedChannels(const RunConfig& rc, const std::map<std::string, std::string>& channel_lines) {
  const std::pair<const char*, const std::string*> channels[] = {{"lcm.pose_channel", &rc.pose_channel},
                                                                 {"lcm.odometry_channel", &rc.odometry_channel},
                                                                 {"lcm.tuning_channel", &rc.tuning_channel},
                                                                 {"lcm.info_channel", &rc.info_channel}};
  for (size_t i = 0; i < 4; ++i)
    for (size_t j = i + 1; j < 4; ++j)
      if (*channels[i].second == *channels[j].second) {
        // Named at the one the file sets (the defaults differ, so one of them is set; the later
        // one when both are).
        const bool j_set = channel_lines.count(channels[j].first) > 0;
        const auto& set = j_set ? channels[j] : channels[i];
        const auto& other = j_set ? channels[i] : channels[j];
        const auto it = channel_lines.find(other.first);
        throw ConfigError(channel_lines.at(set.first) + ": " + set.first + " = " + shown(*set.second) + ": the same as " +
                          other.first + " (" + (it != channel_lines.end() ? it->second : std::string("default")) +
                          "), expected a channel of its own");
      }
}

// camera: a preset name or a camera map.
CameraIntrinsics runCamera(const std::string& path, const YAML::Node& v) {
  if (!v.IsScalar()) return cameraFromNode(path, v);
  try {
    return CameraIntrinsics::preset(asString(path, "camera", v));
  } catch (const std::invalid_argument& e) {
    throw ConfigError(where(path, v) + ": " + e.what());
  }
}

// params: a named set, a file (relative to the config's folder) or a map of parameters.
VoParams runParams(const std::string& path, const std::filesystem::path& dir, const YAML::Node& v, const VoParams& base) {
  if (!v.IsScalar()) return paramsFromNode(path, v, base);
  std::string s = asString(path, "params", v);
  if (!isNamedParams(s) && std::filesystem::path(s).is_relative()) s = (dir / s).string();
  try {
    return resolveParams(s, base);
  } catch (const ConfigError& e) {
    throw ConfigError(where(path, v) + ": " + e.what());
  }
}

}  // namespace

VoParams loadParamsFile(const std::string& path, const VoParams& base) {
  YAML::Node root = loadFile(path);
  if (root.IsMap() && root["params"]) root = root["params"];
  return paramsFromNode(path, root, base);
}

VoParams resolveParams(const std::string& s, const VoParams& base) {
  if (isNamedParams(s)) {
    // A named set fixes its method and that method's tuned values; the rest stays the base's.
    VoParams named = namedParams(s);
    VoParams p = base;
    selectMethod(&p, named.vo_method());
    for (const auto& n : tunableNames(named.vo_method())) setParam(p, *findParam(n), getParam(named, *findParam(n)));
    return p;
  }
  if (const std::string why = regularFileProblem(s); !why.empty())
    throw ConfigError("parameters " + shown(s) + ": expected keyframe, manual, op1, op2 or a YAML file (" + why + ")");
  return loadParamsFile(s, base);
}

CameraIntrinsics loadCameraFile(const std::string& path) {
  YAML::Node root = loadFile(path);
  if (root.IsMap() && root["camera"]) root = root["camera"];
  return cameraFromNode(path, root);
}

RunConfig loadRunConfig(const std::string& path) {
  const YAML::Node root = loadFile(path);
  if (!root.IsMap()) throw ConfigError(path + ": expected a map with sections source, camera, params, runtime, lcm, online_tuner");
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  RunConfig rc;
  std::map<std::string, std::string> channel_lines;  // lcm.*_channel key -> "path:line"
  for (const auto& kv : root) {
    const std::string key = keyOf(path, kv.first);
    const YAML::Node& v = kv.second;
    if (key == "source") {
      rc.source = asString(path, "source", v);
    } else if (key == "camera") {
      rc.has_camera = true;
      rc.camera = runCamera(path, v);
    } else if (key == "params") {
      rc.params = runParams(path, dir, v, rc.params);
    } else if (key == "T_body_camera") {
      rc.T_body_camera = extrinsicFromNode(path, v);
    } else if (key == "runtime" || key == "lcm" || key == "online_tuner") {
      if (!v.IsMap()) throw ConfigError(where(path, v) + ": " + key + ": expected a map");
      if (key == "online_tuner") {
        readOnlineTuner(path, v, rc);
        continue;
      }
      for (const auto& kv2 : v)
        readRuntimeOrLcm(Entry{path, key + "." + keyOf(path, kv2.first), kv2.second, kv2.first}, rc, channel_lines);
    } else {
      throw ConfigError(where(path, kv.first) + ": unknown section " + shown(key) + " (known: source, camera, params, T_body_camera, runtime, lcm, online_tuner)");
    }
  }
  refuseSharedChannels(rc, channel_lines);
  return rc;
}

std::string configDir() {
  namespace fs = std::filesystem;
  if (const char* e = std::getenv("RGBDVO_CONFIG_DIR"); e && *e) return e;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "rgbdvo" / "config";
    if (fs::is_directory(installed, ec)) return installed.string();
  }
  if (fs::is_directory(RGBDVO_SOURCE_CONFIG_DIR, ec)) return RGBDVO_SOURCE_CONFIG_DIR;
  return RGBDVO_INSTALL_CONFIG_DIR;
}

}  // namespace rgbdvo
