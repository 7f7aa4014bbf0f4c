// rgbdvo._rgbdvo: the Python bindings (pybind11) over rgbdvo_core, rgbdvo_config and
// rgbdvo_drivers. python/rgbdvo/__init__.py re-exports everything; __init__.pyi is the typed stub.
//
// Images cross as numpy arrays: colour uint8 HxWx3 in RGB order (converted to OpenCV's BGR
// here), depth uint16 HxW in the camera's raw units or float32 HxW in metres (converted with the
// camera's depth_scale). Arrays are copied into OpenCV matrices the odometry owns (a keyframe
// keeps its frame's images), so the caller may reuse its buffers. The GIL is released while the
// odometry, a source or a metric computes.
#include "config/config.hpp"
#include "core/camera.hpp"
#include "core/frame.hpp"
#include "core/metrics.hpp"
#include "core/odometry.hpp"
#include "core/params.hpp"
#include "core/trajectory.hpp"
#include "drivers/frame_source.hpp"
#include "rgbdvo/version.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

// Trajectory is a class of its own in Python (not a list copied at every access).
PYBIND11_MAKE_OPAQUE(std::vector<rgbdvo::StampedPose>)

namespace py = pybind11;
using namespace rgbdvo;

namespace {

using Mat4 = py::array_t<double>;

Mat4 toNumpy(const Eigen::Isometry3d& T) {
  Mat4 a({4, 4});
  auto m = a.mutable_unchecked<2>();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = T.matrix()(r, c);
  return a;
}

Eigen::Isometry3d fromNumpy(const py::array& obj, const char* what) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4)
    throw py::value_error(std::string(what) + ": expected a 4x4 array");
  auto m = a.unchecked<2>();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m(r, c);
  return T;
}

std::string shapeOf(const py::array& a) {
  std::string s;
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? "x" : "") + std::to_string(a.shape(i));
  return s.empty() ? "scalar" : s;
}

/// uint8 HxWx3 RGB -> CV_8UC3 BGR (a new matrix).
cv::Mat rgbFromNumpy(const py::array& obj) {
  if (!py::isinstance<py::array_t<uint8_t>>(obj))
    throw py::type_error("rgb: expected a uint8 array (HxWx3, RGB), got dtype " + std::string(py::str(obj.dtype())));
  const auto a = py::array_t<uint8_t, py::array::c_style>::ensure(obj);
  if (a.ndim() != 3 || a.shape(2) != 3) throw py::value_error("rgb: expected shape HxWx3 (RGB), got " + shapeOf(obj));
  const cv::Mat view(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC3, const_cast<uint8_t*>(a.data()));
  cv::Mat bgr;
  cv::cvtColor(view, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

/// uint16 HxW raw units (copied) or float32 HxW metres (x depth_scale, rounded; 0, negative,
/// NaN and out-of-range values become 0 = no depth) -> CV_16UC1.
cv::Mat depthFromNumpy(const py::array& obj, double depth_scale) {
  if (obj.ndim() != 2) throw py::value_error("depth: expected shape HxW, got " + shapeOf(obj));
  const int h = static_cast<int>(obj.shape(0)), w = static_cast<int>(obj.shape(1));
  cv::Mat out(h, w, CV_16UC1);
  if (py::isinstance<py::array_t<uint16_t>>(obj)) {
    const auto a = py::array_t<uint16_t, py::array::c_style>::ensure(obj);
    std::memcpy(out.data, a.data(), static_cast<size_t>(h) * w * sizeof(uint16_t));
  } else if (py::isinstance<py::array_t<float>>(obj)) {
    const auto a = py::array_t<float, py::array::c_style>::ensure(obj);
    const float* src = a.data();
    for (int v = 0; v < h; ++v) {
      uint16_t* row = out.ptr<uint16_t>(v);
      for (int u = 0; u < w; ++u) {
        const double raw = std::round(static_cast<double>(src[static_cast<size_t>(v) * w + u]) * depth_scale);
        row[u] = (raw > 0 && raw <= 65535) ? static_cast<uint16_t>(raw) : 0;
      }
    }
  } else {
    throw py::type_error("depth: expected a uint16 (raw units) or float32 (metres) array, got dtype " +
                         std::string(py::str(obj.dtype())));
  }
  return out;
}

int64_t utimeOf(double stamp_s) {
  if (!std::isfinite(stamp_s) || std::fabs(stamp_s) > 9.2e12) throw py::value_error("stamp = " + std::to_string(stamp_s) + ": expected finite seconds");
  return std::llround(stamp_s * 1e6);
}

py::array rgbToNumpy(const cv::Mat& bgr) {
  py::array_t<uint8_t> a({bgr.rows, bgr.cols, 3});
  cv::Mat view(bgr.rows, bgr.cols, CV_8UC3, a.mutable_data());
  cv::cvtColor(bgr, view, cv::COLOR_BGR2RGB);
  return std::move(a);
}

py::array depthToNumpy(const cv::Mat& d) {
  py::array_t<uint16_t> a({d.rows, d.cols});
  cv::Mat view(d.rows, d.cols, CV_16UC1, a.mutable_data());
  d.copyTo(view);
  return std::move(a);
}

/// What Odometry.process returns.
struct PyResult {
  FrameResult r;
};

/// Odometry plus the trajectory of what it processed (as `rgbdvo run --trajectory` writes it).
class PyOdometry {
 public:
  PyOdometry(const CameraIntrinsics& cam, const VoParams& p) : vo_(cam, p) {}
  PyResult process(const Frame& f) {
    PyResult out;
    {
      py::gil_scoped_release nogil;
      out.r = vo_.process(f);
    }
    if (out.r.status != VoStatus::kBadFrame) traj_.push_back({static_cast<double>(out.r.utime) * 1e-6, out.r.T_world_cur});
    return out;
  }
  PyResult processArrays(const py::array& rgb, const py::array& depth, double stamp, std::optional<double> depth_stamp) {
    Frame f;
    f.seq = next_seq_++;
    f.utime = utimeOf(stamp);
    f.depth_utime = depth_stamp ? utimeOf(*depth_stamp) : 0;
    f.rgb = rgbFromNumpy(rgb);
    f.depth = depthFromNumpy(depth, vo_.camera().depth_scale);
    f.source_name = "numpy";
    return process(f);
  }
  PyResult processFrame(const Frame& f) {
    next_seq_ = f.seq + 1;
    return process(f);
  }
  Odometry vo_;
  Trajectory traj_;
  uint64_t next_seq_ = 0;
};

/// A frame source as a Python iterator of frames (bad frames are skipped and counted).
class PySource {
 public:
  PySource(const std::string& spec, const SourceOptions& opt) : spec_(spec) {
    py::gil_scoped_release nogil;
    src_ = openSource(spec, opt);
  }
  Frame next() {
    for (;;) {
      SourceItem it;
      {
        py::gil_scoped_release nogil;
        it = src_->next();
      }
      switch (it.kind) {
        case SourceItem::Kind::kFrame: return std::move(it.frame);
        case SourceItem::Kind::kBadFrame: ++skipped_; continue;
        case SourceItem::Kind::kEnd: throw py::stop_iteration();
        case SourceItem::Kind::kFailed: throw std::runtime_error(spec_ + ": " + (it.error.empty() ? "source failed" : it.error));
      }
    }
  }
  std::string spec_;
  std::unique_ptr<FrameSource> src_;
  int skipped_ = 0;
};

/// A str or an os.PathLike (pathlib.Path) as a path string.
std::string pathArg(const py::object& o) {
  const py::object s = py::module_::import("os").attr("fspath")(o);
  if (!py::isinstance<py::str>(s)) throw py::type_error("expected a str path, got bytes");
  return s.cast<std::string>();
}

bool isPath(const py::object& o) {
  return py::isinstance<py::str>(o) || py::isinstance(o, py::module_::import("os").attr("PathLike"));
}

/// A Trajectory, or a TUM file read by its path.
Trajectory trajectoryArg(const py::object& o) {
  if (isPath(o)) return readTumTrajectory(pathArg(o));
  return o.cast<Trajectory>();
}

/// The odometry over `frames` in C++ (a fresh Odometry each repetition); wall seconds per
/// repetition. The C++ side of python/bench_python.py.
std::vector<double> cppProcessSeconds(const CameraIntrinsics& cam, const VoParams& p, const std::vector<Frame>& frames, int reps) {
  std::vector<double> out;
  py::gil_scoped_release nogil;
  for (int k = 0; k < reps; ++k) {
    Odometry vo(cam, p);
    const auto t0 = std::chrono::steady_clock::now();
    for (const Frame& f : frames) vo.process(f);
    out.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return out;
}

}  // namespace

namespace {

// Camera: intrinsics, presets, camera files.
void bindCamera(py::module_& m) {
  py::class_<CameraIntrinsics>(m, "Camera", "Pinhole intrinsics and depth scale of a registered RGB-D camera.")
      .def(py::init([](double fx, double fy, double cx, double cy, int width, int height, double depth_scale,
                       std::array<double, 5> distortion, double rolling_shutter_ms) {
             CameraIntrinsics c;
             c.fx = fx, c.fy = fy, c.cx = cx, c.cy = cy, c.width = width, c.height = height;
             c.depth_scale = depth_scale, c.distortion = distortion, c.rolling_shutter_ms = rolling_shutter_ms;
             if (const std::string why = c.validate(); !why.empty()) throw py::value_error("camera: " + why);
             return c;
           }),
           py::arg("fx") = 525.0, py::arg("fy") = 525.0, py::arg("cx") = 319.5, py::arg("cy") = 239.5, py::arg("width") = 640,
           py::arg("height") = 480, py::arg("depth_scale") = 5000.0, py::arg("distortion") = std::array<double, 5>{{0, 0, 0, 0, 0}},
           py::arg("rolling_shutter_ms") = 15.0, "Intrinsics in pixels; depth_scale raw units per metre.")
      .def_static("preset", &CameraIntrinsics::preset, py::arg("name"), "A named preset (see Camera.presets()).")
      .def_static("presets", &CameraIntrinsics::presetNames, "Names of the presets.")
      .def_static("from_yaml", [](const py::object& p) { return loadCameraFile(pathArg(p)); }, py::arg("path"),
                  "A camera file: `preset: NAME` and/or fx, fy, cx, cy, width, height, depth_scale, distortion.")
      .def_readwrite("fx", &CameraIntrinsics::fx)
      .def_readwrite("fy", &CameraIntrinsics::fy)
      .def_readwrite("cx", &CameraIntrinsics::cx)
      .def_readwrite("cy", &CameraIntrinsics::cy)
      .def_readwrite("width", &CameraIntrinsics::width)
      .def_readwrite("height", &CameraIntrinsics::height)
      .def_readwrite("depth_scale", &CameraIntrinsics::depth_scale)
      .def_readwrite("distortion", &CameraIntrinsics::distortion)
      .def_readwrite("rolling_shutter_ms", &CameraIntrinsics::rolling_shutter_ms)
      .def("__repr__", [](const CameraIntrinsics& c) {
        return "Camera(fx=" + std::to_string(c.fx) + ", fy=" + std::to_string(c.fy) + ", cx=" + std::to_string(c.cx) +
               ", cy=" + std::to_string(c.cy) + ", width=" + std::to_string(c.width) + ", height=" + std::to_string(c.height) +
               ", depth_scale=" + std::to_string(c.depth_scale) + ")";
      });
}

// Params: one attribute per row of the parameter table; the named sets.
void bindParams(py::module_& m) {
  auto params = py::class_<VoParams>(m, "Params", "The odometry's parameters (rgbdvo's parameter table: one attribute per row).");
  params.def(py::init<>(), "The built-in defaults (keyframe method).")
      .def_static("names", [] {
        std::vector<std::string> n;
        for (const auto& s : paramTable()) n.push_back(s.name);
        return n;
      }, "Attribute names, in the table's order.")
      .def("to_dict", [](const VoParams& p) {
        py::dict d;
        for (const auto& s : paramTable()) d[s.name] = getParam(p, s);
        return d;
      })
      .def("validate", [](const VoParams& p) { return validate(p); }, "Empty when valid, else what is wrong.")
      .def_property("method_name", [](const VoParams& p) { return std::string(toString(p.vo_method())); },
                    [](VoParams& p, const std::string& name) {
                      VoMethod meth;
                      if (!parseMethod(name, &meth)) throw py::value_error("method = '" + name + "': expected keyframe or paper");
                      selectMethod(&p, meth);
                    }, "\"keyframe\" or \"paper\" (setting it applies that method's defaults, as --method does).");
  for (const ParamSpec& spec : paramTable()) {
    const ParamSpec* s = &spec;
    params.def_property(spec.name, [s](const VoParams& p) { return getParam(p, *s); },
                        [s](VoParams& p, double v) {
                          if (!std::isfinite(v) || v < s->lo || v > s->hi)
                            throw py::value_error(std::string(s->name) + " = " + std::to_string(v) + ": must be in [" +
                                                  std::to_string(s->lo) + ", " + std::to_string(s->hi) + "]");
                          setParam(p, *s, v);
                        }, spec.doc);
  }

  m.def("load_params", [](const py::object& s) { return resolveParams(pathArg(s)); }, py::arg("name_or_path"),
        "A named parameter set (keyframe, manual, op1, op2) or a YAML file, as `rgbdvo run --params`.");
  m.def("default_params", [] { return resolveParams(kDefaultParams); }, "The parameters `rgbdvo run` uses when none are given.");
  m.def("config_dir", &configDir, "Where the shipped parameter sets are found.");
}

// Frame, Source and open_source: frames from TUM folders, renders and devices.
void bindSources(py::module_& m) {
  py::class_<Frame>(m, "Frame", "One RGB-D frame as a source delivers it.")
      .def_readonly("seq", &Frame::seq)
      .def_readonly("utime", &Frame::utime, "Capture time of the colour image, microseconds.")
      .def_property_readonly("stamp", [](const Frame& f) { return static_cast<double>(f.utime) * 1e-6; }, "Seconds.")
      .def_property_readonly("depth_stamp", [](const Frame& f) -> std::optional<double> {
        if (f.depth_utime == 0) return std::nullopt;
        return static_cast<double>(f.depth_utime) * 1e-6;
      }, "Capture time of the depth image, seconds (None: the colour image's).")
      .def_property_readonly("rgb", [](const Frame& f) { return rgbToNumpy(f.rgb); }, "uint8 HxWx3, RGB order (a copy).")
      .def_property_readonly("depth", [](const Frame& f) { return depthToNumpy(f.depth); }, "uint16 HxW, raw units (a copy).")
      .def_readonly("source_name", &Frame::source_name);

  py::class_<PySource>(m, "Source", "Frames of a source, as an iterator: for frame in rgbdvo.open_source('tum:DIR'): ...")
      .def("__iter__", [](PySource& s) -> PySource& { return s; })
      .def("__next__", &PySource::next)
      .def("__len__", [](const PySource& s) {
        const int64_t n = s.src_->frameCount();
        if (n < 0) throw py::type_error("a live source has no length");
        return n;
      })
      .def_property_readonly("camera", [](const PySource& s) { return s.src_->camera(); })
      .def_property_readonly("skipped", [](const PySource& s) { return s.skipped_; }, "Bad frames skipped so far.")
      .def("describe", [](const PySource& s) { return s.src_->describe(); });

  m.def("open_source", [](const std::string& spec, const std::string& camera, const py::object& camera_file, uint64_t seed, int frames) {
          SourceOptions o;
          o.camera_preset = camera, o.seed = seed, o.frames = frames;
          if (!camera_file.is_none()) o.camera_file = pathArg(camera_file);
          return std::make_unique<PySource>(spec, o);
        }, py::arg("spec"), py::arg("camera") = "", py::arg("camera_file") = py::none(), py::arg("seed") = 0, py::arg("frames") = 0,
        "\"tum:DIR\", \"synth:NAME\" or \"openni2:...\", as `rgbdvo run --source`.");
}

// Result and Odometry: the odometry frame by frame.
void bindOdometry(py::module_& m) {
  py::class_<PyResult>(m, "Result", "What Odometry.process returns for a frame.")
      .def_property_readonly("pose", [](const PyResult& r) { return toNumpy(r.r.T_world_cur); }, "Camera to world, 4x4.")
      .def_property_readonly("motion", [](const PyResult& r) { return toNumpy(r.r.T_ref_cur); }, "Current frame into the reference's, 4x4.")
      .def_property_readonly("status", [](const PyResult& r) { return std::string(toString(r.r.status)); })
      .def_property_readonly("ok", [](const PyResult& r) { return r.r.status == VoStatus::kSuccess; })
      .def_property_readonly("reason", [](const PyResult& r) { return r.r.reason; })
      .def_property_readonly("seq", [](const PyResult& r) { return r.r.seq; })
      .def_property_readonly("stamp", [](const PyResult& r) { return static_cast<double>(r.r.utime) * 1e-6; })
      .def_property_readonly("utime", [](const PyResult& r) { return r.r.utime; })
      .def_property_readonly("detected", [](const PyResult& r) { return r.r.n_detected; }, "AKAZE keypoints above tau_a.")
      .def_property_readonly("with_depth", [](const PyResult& r) { return r.r.n_with_depth; })
      .def_property_readonly("matched", [](const PyResult& r) { return r.r.n_matched; })
      .def_property_readonly("inliers", [](const PyResult& r) { return r.r.n_loop2; }, "Pairs the final estimate used.")
      .def_property_readonly("is_keyframe", [](const PyResult& r) { return r.r.is_keyframe; })
      .def_property_readonly("ref_seq", [](const PyResult& r) { return r.r.ref_seq; })
      .def_property_readonly("residual_rms_m", [](const PyResult& r) { return r.r.residual_rms_m; })
      .def_property_readonly("time_ms", [](const PyResult& r) { return r.r.times.total; })
      .def("__repr__", [](const PyResult& r) {
        return "Result(seq=" + std::to_string(r.r.seq) + ", status=" + toString(r.r.status) + ", inliers=" + std::to_string(r.r.n_loop2) + ")";
      });

  py::class_<PyOdometry>(m, "Odometry", "The odometry. process() frame by frame; poses are camera to world.")
      .def(py::init([](const CameraIntrinsics& cam, std::optional<VoParams> p) {
             return std::make_unique<PyOdometry>(cam, p ? *p : resolveParams(kDefaultParams));
           }),
           py::arg("camera"), py::arg("params") = py::none(), "params None: the defaults of `rgbdvo run`.")
      .def("process", &PyOdometry::processArrays, py::arg("rgb"), py::arg("depth"), py::arg("stamp"), py::arg("depth_stamp") = py::none(),
           "rgb uint8 HxWx3 (RGB), depth uint16 HxW (raw units) or float32 HxW (metres), stamp in seconds.")
      .def("process", &PyOdometry::processFrame, py::arg("frame"), "A frame from a source.")
      .def_property_readonly("pose", [](const PyOdometry& o) { return toNumpy(o.vo_.pose()); })
      .def_property_readonly("camera", [](const PyOdometry& o) { return o.vo_.camera(); })
      .def_property("params", [](const PyOdometry& o) { return o.vo_.params(); },
                    [](PyOdometry& o, const VoParams& p) { o.vo_.setParams(p); }, "Setting takes effect from the next frame.")
      .def_property_readonly("trajectory", [](const PyOdometry& o) { return o.traj_; }, "Poses of every processed frame (a copy).")
      .def("reset", [](PyOdometry& o) {
        o.vo_.reset();
        o.traj_.clear();
        o.next_seq_ = 0;
      });
}

// Trajectory: stamped poses, TUM files.
void bindTrajectory(py::module_& m) {
  py::class_<Trajectory>(m, "Trajectory", "Stamped camera-to-world poses (TUM format on disk).")
      .def(py::init<>())
      .def_static("read_tum", [](const py::object& p) { return readTumTrajectory(pathArg(p)); }, py::arg("path"))
      .def("write_tum", [](const Trajectory& t, const py::object& p) { writeTumTrajectory(pathArg(p), t); }, py::arg("path"))
      .def("tum_lines", [](const Trajectory& t) {
        std::vector<std::string> l;
        for (const auto& p : t) l.push_back(formatTumPose(p.t_s, p.T_world_cam));
        return l;
      }, "One 'timestamp tx ty tz qx qy qz qw' line per pose, as `rgbdvo run --trajectory` writes them.")
      .def("append", [](Trajectory& t, double stamp, const py::array& pose) { t.push_back({stamp, fromNumpy(pose, "pose")}); },
           py::arg("stamp"), py::arg("pose"))
      .def("__len__", [](const Trajectory& t) { return t.size(); })
      .def("__getitem__", [](const Trajectory& t, py::ssize_t i) {
        if (i < 0) i += static_cast<py::ssize_t>(t.size());
        if (i < 0 || i >= static_cast<py::ssize_t>(t.size())) throw py::index_error("trajectory index out of range");
        return py::make_tuple(t[i].t_s, toNumpy(t[i].T_world_cam));
      })
      .def_property_readonly("stamps", [](const Trajectory& t) {
        py::array_t<double> a(static_cast<py::ssize_t>(t.size()));
        for (size_t i = 0; i < t.size(); ++i) a.mutable_at(i) = t[i].t_s;
        return a;
      })
      .def_property_readonly("poses", [](const Trajectory& t) {
        py::array_t<double> a({static_cast<py::ssize_t>(t.size()), py::ssize_t(4), py::ssize_t(4)});
        auto m = a.mutable_unchecked<3>();
        for (size_t i = 0; i < t.size(); ++i)
          for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) m(i, r, c) = t[i].T_world_cam.matrix()(r, c);
        return a;
      }, "Nx4x4.");
}

// ATE and RPE, as `rgbdvo eval`.
void bindMetrics(py::module_& m) {
  py::class_<AteResult>(m, "AteResult", "Absolute trajectory error after SE(3) alignment (evo_ape -a).")
      .def_readonly("rmse_m", &AteResult::rmse_m)
      .def_readonly("mean_m", &AteResult::mean_m)
      .def_readonly("median_m", &AteResult::median_m)
      .def_readonly("min_m", &AteResult::min_m)
      .def_readonly("max_m", &AteResult::max_m)
      .def_readonly("rot_rmse_deg", &AteResult::rot_rmse_deg)
      .def_readonly("matched", &AteResult::matched)
      .def_readonly("errors_m", &AteResult::errors_m)
      .def_property_readonly("T_gt_est", [](const AteResult& a) { return toNumpy(a.T_gt_est); });
  py::class_<RpeResult>(m, "RpeResult", "Relative pose error (evo_rpe, or TUM's evaluate_rpe.py over seconds).")
      .def_readonly("trans_rmse_m", &RpeResult::trans_rmse_m)
      .def_readonly("trans_mean_m", &RpeResult::trans_mean_m)
      .def_readonly("trans_max_m", &RpeResult::trans_max_m)
      .def_readonly("rot_rmse_deg", &RpeResult::rot_rmse_deg)
      .def_readonly("rot_mean_deg", &RpeResult::rot_mean_deg)
      .def_readonly("rot_max_deg", &RpeResult::rot_max_deg)
      .def_readonly("pairs", &RpeResult::pairs);

  m.def("ate", [](const py::object& gt, const py::object& est, double max_dt) {
          const Trajectory g = trajectoryArg(gt), e = trajectoryArg(est);
          py::gil_scoped_release nogil;
          return computeAte(g, e, max_dt);
        }, py::arg("gt"), py::arg("est"), py::arg("max_dt") = 0.02,
        "ATE of est against gt (Trajectory objects or TUM file paths), as `rgbdvo eval`.");
  m.def("rpe", [](const py::object& gt, const py::object& est, int delta_frames, std::optional<double> delta_seconds, double max_dt) {
          const Trajectory g = trajectoryArg(gt), e = trajectoryArg(est);
          py::gil_scoped_release nogil;
          if (delta_seconds) return computeRpeSeconds(g, e, *delta_seconds, max_dt);
          return computeRpeFrames(g, e, delta_frames, max_dt);
        }, py::arg("gt"), py::arg("est"), py::arg("delta_frames") = 1, py::arg("delta_seconds") = py::none(), py::arg("max_dt") = 0.02,
        "RPE over delta_frames associated poses (evo_rpe --delta N), or over delta_seconds (evaluate_rpe.py --fixed_delta).");

  m.def("_cpp_process_seconds", &cppProcessSeconds, py::arg("camera"), py::arg("params"), py::arg("frames"), py::arg("reps") = 1,
        "Benchmark baseline: Odometry::process over the frames in a C++ loop, wall seconds per repetition.");
}

}  // namespace

PYBIND11_MODULE(_rgbdvo, m) {
  m.doc() = "rgbdvo: RGB-D visual odometry (AKAZE + RANSAC/Kabsch, keyframe or the paper's method) on numpy arrays";
  m.attr("__version__") = kVersion;

  py::register_exception<ConfigError>(m, "ConfigError", PyExc_ValueError);
  py::register_exception<SourceError>(m, "SourceError", PyExc_OSError);

  bindCamera(m);
  bindParams(m);
  bindSources(m);
  bindOdometry(m);
  bindTrajectory(m);
  bindMetrics(m);
}
