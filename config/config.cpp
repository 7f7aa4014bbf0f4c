#include "config/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <sstream>

namespace rgbdvo {

namespace {

std::string where(const std::string& path, const YAML::Node& n) {
  return path + ":" + std::to_string(n.Mark().line + 1);
}

YAML::Node loadFile(const std::string& path) {
  if (!std::filesystem::exists(path)) throw ConfigError(path + ": no such file");
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
}

double asNumber(const std::string& path, const std::string& key, const YAML::Node& v) {
  if (!v.IsScalar()) throw ConfigError(where(path, v) + ": " + key + ": expected a number");
  const std::string s = v.Scalar();
  char* end = nullptr;
  const double d = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0') throw ConfigError(where(path, v) + ": " + key + " = '" + s + "': expected a number");
  return d;
}

std::string knownParams() {
  std::string k;
  for (const auto& s : paramTable()) k += (k.empty() ? "" : ", ") + std::string(s.name);
  return k;
}

VoParams paramsFromNode(const std::string& path, const YAML::Node& map, VoParams p) {
  if (!map.IsMap()) throw ConfigError(where(path, map) + ": expected a map of parameter: value");
  for (const auto& kv : map) {
    const std::string key = kv.first.as<std::string>();
    const ParamSpec* s = findParam(key);
    if (!s) throw ConfigError(where(path, kv.first) + ": unknown key '" + key + "' (known: " + knownParams() + ")");
    if (key == "method") {
      VoMethod m;
      if (!kv.second.IsScalar() || !parseMethod(kv.second.Scalar(), &m))
        throw ConfigError(where(path, kv.second) + ": method: expected paper or keyframe");
      p.method = static_cast<int>(m);
      continue;
    }
    const double v = asNumber(path, key, kv.second);
    if (!(v >= s->lo && v <= s->hi)) {
      std::ostringstream os;
      os << where(path, kv.second) << ": " << key << " = " << v << ": must be in [" << s->lo << ", " << s->hi << "]";
      throw ConfigError(os.str());
    }
    setParam(p, *s, v);
  }
  if (std::string err = validate(p); !err.empty()) throw ConfigError(path + ": " + err);
  return p;
}

CameraIntrinsics cameraFromNode(const std::string& path, const YAML::Node& m) {
  if (!m.IsMap()) throw ConfigError(where(path, m) + ": camera: expected a map");
  CameraIntrinsics c;
  if (m["preset"]) {
    try {
      c = CameraIntrinsics::preset(m["preset"].as<std::string>());
    } catch (const std::invalid_argument& e) {
      throw ConfigError(where(path, m["preset"]) + ": " + e.what());
    }
  }
  for (const auto& kv : m) {
    const std::string key = kv.first.as<std::string>();
    if (key == "preset") continue;
    if (key == "distortion") {
      if (!kv.second.IsSequence() || kv.second.size() != 5)
        throw ConfigError(where(path, kv.second) + ": distortion: expected a list of 5 numbers [k1, k2, p1, p2, k3]");
      for (int i = 0; i < 5; ++i) c.distortion[i] = asNumber(path, "distortion", kv.second[i]);
      continue;
    }
    const double v = asNumber(path, key, kv.second);
    if (key == "fx") c.fx = v;
    else if (key == "fy") c.fy = v;
    else if (key == "cx") c.cx = v;
    else if (key == "cy") c.cy = v;
    else if (key == "width") c.width = static_cast<int>(v);
    else if (key == "height") c.height = static_cast<int>(v);
    else if (key == "depth_scale") c.depth_scale = v;
    else throw ConfigError(where(path, kv.first) + ": unknown camera key '" + key + "' (known: preset, fx, fy, cx, cy, width, height, depth_scale, distortion)");
  }
  if (std::string err = c.validate(); !err.empty()) throw ConfigError(path + ": " + err);
  return c;
}

// T_body_camera: {translation: [x, y, z], rpy_deg: [roll, pitch, yaw]} (R = Rz Ry Rx) or
// {translation: [...], quaternion_wxyz: [w, x, y, z]}.
Eigen::Isometry3d extrinsicFromNode(const std::string& path, const YAML::Node& m) {
  const std::string key = "T_body_camera";
  if (!m.IsMap()) throw ConfigError(where(path, m) + ": " + key + ": expected a map with translation and rpy_deg or quaternion_wxyz");
  auto vec = [&](const YAML::Node& v, const std::string& name, size_t n) {
    if (!v.IsSequence() || v.size() != n)
      throw ConfigError(where(path, v) + ": " + key + "." + name + ": expected a list of " + std::to_string(n) + " numbers");
    std::vector<double> out;
    for (size_t i = 0; i < n; ++i) out.push_back(asNumber(path, key + "." + name, v[i]));
    return out;
  };
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  bool have_rotation = false;
  for (const auto& kv : m) {
    const std::string k = kv.first.as<std::string>();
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
    p.method = named.method;
    for (const auto& n : tunableNames(named.vo_method())) setParam(p, *findParam(n), getParam(named, *findParam(n)));
    return p;
  }
  if (!std::filesystem::exists(s))
    throw ConfigError("parameters '" + s + "': expected keyframe, manual, op1, op2 or an existing YAML file");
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
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    if (key == "source") {
      rc.source = v.as<std::string>();
    } else if (key == "camera") {
      rc.has_camera = true;
      if (v.IsScalar()) {
        try {
          rc.camera = CameraIntrinsics::preset(v.as<std::string>());
        } catch (const std::invalid_argument& e) {
          throw ConfigError(where(path, v) + ": " + e.what());
        }
      } else {
        rc.camera = cameraFromNode(path, v);
      }
    } else if (key == "params") {
      if (v.IsScalar()) {
        std::string s = v.as<std::string>();
        if (!isNamedParams(s) && std::filesystem::path(s).is_relative()) s = (dir / s).string();
        try {
          rc.params = resolveParams(s, rc.params);
        } catch (const ConfigError& e) {
          throw ConfigError(where(path, v) + ": " + e.what());
        }
      } else {
        rc.params = paramsFromNode(path, v, rc.params);
      }
    } else if (key == "T_body_camera") {
      rc.T_body_camera = extrinsicFromNode(path, v);
    } else if (key == "runtime" || key == "lcm" || key == "online_tuner") {
      if (!v.IsMap()) throw ConfigError(where(path, v) + ": " + key + ": expected a map");
      for (const auto& kv2 : v) {
        const std::string k2 = kv2.first.as<std::string>();
        const YAML::Node& v2 = kv2.second;
        auto num = [&](double lo, double hi) {
          const double d = asNumber(path, key + "." + k2, v2);
          if (!(d >= lo && d <= hi)) {
            std::ostringstream os;
            os << where(path, v2) << ": " << key << "." << k2 << " = " << d << ": must be in [" << lo << ", " << hi << "]";
            throw ConfigError(os.str());
          }
          return d;
        };
        auto boolean = [&]() {
          try {
            return v2.as<bool>();
          } catch (const YAML::Exception&) {
            throw ConfigError(where(path, v2) + ": " + key + "." + k2 + ": expected true or false");
          }
        };
        const std::string full = key + "." + k2;
        if (full == "runtime.queue_capacity") rc.queue_capacity = static_cast<int>(num(1, 1000));
        else if (full == "runtime.realtime") rc.realtime = boolean();
        else if (full == "lcm.url") rc.lcm_url = v2.as<std::string>();
        else if (full == "lcm.pose_channel") rc.pose_channel = v2.as<std::string>();
        else if (full == "lcm.odometry_channel") rc.odometry_channel = v2.as<std::string>();
        else if (full == "lcm.tuning_channel") rc.tuning_channel = v2.as<std::string>();
        else if (full == "lcm.info_channel") rc.info_channel = v2.as<std::string>();
        else if (full == "online_tuner.enabled") rc.online_enabled = boolean();
        else if (full == "online_tuner.trigger_survivors") rc.online_trigger_survivors = static_cast<int>(num(1, 100000));
        else if (full == "online_tuner.window") rc.online_window = static_cast<int>(num(2, 1000));
        else if (full == "online_tuner.budget_ms") rc.online_budget_ms = num(1, 600000);
        else if (full == "online_tuner.cooldown_s") rc.online_cooldown_s = num(0, 3600);
        else if (full == "online_tuner.threads") rc.online_threads = static_cast<int>(num(1, 64));
        else if (full == "online_tuner.particles") rc.online_particles = static_cast<int>(num(1, 1000));
        else if (full == "online_tuner.iterations") rc.online_iterations = static_cast<int>(num(0, 1000));
        else if (full == "online_tuner.tau_lo") rc.online_tau_lo = num(1e-5, 0.01);
        else if (full == "online_tuner.tau_hi") rc.online_tau_hi = num(1e-5, 0.01);
        else if (full == "online_tuner.knob") rc.online_knob = v2.as<std::string>();
        else if (full == "online_tuner.tune_ransac") rc.online_tune_ransac = boolean();
        else if (full == "online_tuner.apply_early") rc.online_apply_early = boolean();
        else if (full == "online_tuner.cpu") rc.online_cpu = v2.as<std::string>();
        else if (full == "online_tuner.fitness") rc.online_fitness = v2.as<std::string>();
        else if (full == "online_tuner.target_survivors") rc.online_target_survivors = num(1, 100000);
        else if (full == "online_tuner.nice") rc.online_nice = static_cast<int>(num(-20, 19));
        else if (full == "online_tuner.opencv_threads") rc.online_opencv_threads = static_cast<int>(num(0, 256));
        else throw ConfigError(where(path, kv2.first) + ": unknown key '" + full + "'");
      }
    } else {
      throw ConfigError(where(path, kv.first) + ": unknown section '" + key + "' (known: source, camera, params, T_body_camera, runtime, lcm, online_tuner)");
    }
  }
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
