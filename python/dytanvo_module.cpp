// The Python module `dytanvo`: Odometry over dytanvo::Tracker (include/dytanvo/dytanvo.h), taking
// NumPy BGR frames (what cv2.imread returns) and returning NumPy arrays. Frames are read in place
// when their rows are packed BGR; results are handed over without a copy.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <dytanvo/dytanvo.h>

namespace py = pybind11;

namespace {

// The Array's vector becomes the NumPy array's memory (freed with it).
py::object to_numpy(dytanvo::Array&& a) {
  if (a.empty()) return py::none();
  auto* owned = new std::vector<float>(std::move(a.data));
  py::capsule free_when_done(owned, [](void* p) { delete static_cast<std::vector<float>*>(p); });
  return py::array_t<float>(a.shape, owned->data(), free_when_done);
}

py::array_t<float> motions_array(const std::vector<std::array<float, 6>>& motions) {
  py::array_t<float> out({py::ssize_t(motions.size()), py::ssize_t(6)});
  auto v = out.mutable_unchecked<2>();
  for (size_t i = 0; i < motions.size(); ++i)
    for (int j = 0; j < 6; ++j) v(i, j) = motions[i][j];
  return out;
}

py::array_t<double> pose_array(const dytanvo::Pose& p) {
  return py::array_t<double>(7, std::array<double, 7>{p.position[0], p.position[1], p.position[2], p.quaternion[0],
                                                      p.quaternion[1], p.quaternion[2], p.quaternion[3]}.data());
}

py::dict result_dict(dytanvo::TrackResult&& r) {
  py::dict d;
  d["frame"] = r.frame;
  d["has_motion"] = r.has_motion;
  d["motion"] = r.has_motion ? py::object(py::array_t<float>(6, r.motion.data())) : py::none();
  d["pose"] = pose_array(r.pose);
  d["pass_motions"] = motions_array(r.pass_motions);
  d["flow"] = to_numpy(std::move(r.flow));
  d["mask_probabilities"] = to_numpy(std::move(r.mask_probabilities));
  d["mask"] = to_numpy(std::move(r.mask));
  d["depth"] = to_numpy(std::move(r.depth));
  return d;
}

// An H x W x 3 uint8 array whose pixels are packed BGR triples (any row stride) is read in place.
dytanvo::ImageView view_of(const py::array_t<uint8_t>& bgr) {
  if (bgr.ndim() != 3 || bgr.shape(2) != 3)
    throw dytanvo::Error(dytanvo::Error::Kind::Configuration,
                         "track(): expected an H x W x 3 uint8 BGR array (cv2.imread), got shape " +
                             std::string(py::str(py::tuple(py::cast(std::vector<py::ssize_t>(
                                 bgr.shape(), bgr.shape() + bgr.ndim()))))));
  return {bgr.data(), int(bgr.shape(1)), int(bgr.shape(0)), size_t(bgr.strides(0))};
}

class Odometry {
 public:
  explicit Odometry(const dytanvo::Config& config) : tracker_(config) {}

  py::dict track(const py::array& frame) {
    if (!frame.dtype().is(py::dtype::of<uint8_t>()))
      throw dytanvo::Error(dytanvo::Error::Kind::Configuration,
                           "track(): expected a uint8 BGR frame (cv2.imread), got dtype " +
                               std::string(py::str(frame.dtype())));
    // Packed BGR triples are read in place (any row stride); another layout is copied once.
    py::array_t<uint8_t> bgr = py::array_t<uint8_t>::ensure(frame);
    if (bgr.ndim() == 3 && (bgr.strides(2) != 1 || bgr.strides(1) != 3))
      bgr = py::array_t<uint8_t, py::array::c_style>::ensure(frame);
    const dytanvo::ImageView view = view_of(bgr);
    dytanvo::TrackResult r;
    {
      py::gil_scoped_release release;
      r = tracker_.track(view);
    }
    return result_dict(std::move(r));
  }

  py::array_t<double> trajectory() const {
    const auto poses = tracker_.trajectory();
    py::array_t<double> out({py::ssize_t(poses.size()), py::ssize_t(7)});
    auto v = out.mutable_unchecked<2>();
    for (size_t i = 0; i < poses.size(); ++i) {
      for (int j = 0; j < 3; ++j) v(i, j) = poses[i].position[j];
      for (int j = 0; j < 4; ++j) v(i, 3 + j) = poses[i].quaternion[j];
    }
    return out;
  }

  dytanvo::Tracker& tracker() { return tracker_; }

 private:
  dytanvo::Tracker tracker_;
};

}  // namespace

PYBIND11_MODULE(dytanvo, m) {
  m.doc() = "DytanVO visual odometry for dynamic scenes on Vulkan";
  static py::exception<dytanvo::Error> runtime_error(m, "Error", PyExc_RuntimeError);
  static py::exception<dytanvo::Error> configuration_error(m, "ConfigurationError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const dytanvo::Error& e) {
      (e.kind() == dytanvo::Error::Kind::Configuration ? configuration_error : runtime_error)(e.what());
    }
  });

  py::class_<dytanvo::Intrinsics>(m, "Intrinsics", "pinhole intrinsics at the raw frame size")
      .def(py::init([](double fx, double fy, double cx, double cy, std::optional<double> baseline) {
             return dytanvo::Intrinsics{fx, fy, cx, cy, baseline};
           }),
           py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"), py::arg("baseline") = py::none())
      .def_readwrite("fx", &dytanvo::Intrinsics::fx)
      .def_readwrite("fy", &dytanvo::Intrinsics::fy)
      .def_readwrite("cx", &dytanvo::Intrinsics::cx)
      .def_readwrite("cy", &dytanvo::Intrinsics::cy)
      .def_readwrite("baseline", &dytanvo::Intrinsics::baseline)
      .def("__repr__", [](const dytanvo::Intrinsics& k) {
        return "Intrinsics(fx=" + std::to_string(k.fx) + ", fy=" + std::to_string(k.fy) + ", cx=" +
               std::to_string(k.cx) + ", cy=" + std::to_string(k.cy) + ")";
      });
  m.def("preset_intrinsics", &dytanvo::preset_intrinsics, py::arg("dataset"), py::arg("sceneflow_15mm") = false,
        "the command's --dataset presets: kitti, airdos, tartanair, sceneflow, rs_d435, commaai");
  m.def(
      "ned_to_camera",
      [](const std::array<double, 7>& p) {
        return pose_array(dytanvo::ned_to_camera({{p[0], p[1], p[2]}, {p[3], p[4], p[5], p[6]}}));
      },
      py::arg("pose"), "x y z qx qy qz qw in NED (trajectory.txt) -> the same pose in the camera frame "
                       "(x right, y down, z forward)");
  m.def("kitti_intrinsics", &dytanvo::kitti_intrinsics, py::arg("calib_path"), "from a KITTI calib.txt");

  py::class_<Odometry>(m, "Odometry",
                       "One frame sequence on one Vulkan device. track(frame) -> dict with frame, has_motion, motion "
                       "(6,) float32 tx ty tz rx ry rz, pose (7,) x y z qx qy qz qw (NED, as trajectory.txt), "
                       "pass_motions (P, 6), and flow / mask_probabilities / mask / depth when asked (else None).")
      .def(py::init([](const dytanvo::Intrinsics& intrinsics, const std::string& vo_weights,
                       const std::string& flow_weights, const std::string& pose_weights,
                       const std::string& seg_weights, const std::string& midas_weights, std::pair<int, int> size,
                       int iterations, double stop_eps, float seg_thresh, const std::string& init_mask, uint32_t seed,
                       bool kitti, const std::string& seg_variant, bool fp16, const std::string& device,
                       bool validation, bool flow, bool mask, bool depth) {
             dytanvo::Config c;
             c.vo_weights = vo_weights;
             c.flow_weights = flow_weights;
             c.pose_weights = pose_weights;
             c.seg_weights = seg_weights;
             c.midas_weights = midas_weights;
             c.intrinsics = intrinsics;
             c.height = size.first;
             c.width = size.second;
             c.iterations = iterations;
             c.stop_eps = stop_eps;
             c.seg_thresh = seg_thresh;
             if (init_mask != "cow" && init_mask != "none")
               throw dytanvo::Error(dytanvo::Error::Kind::Configuration,
                                    "init_mask '" + init_mask + "': expected cow or none");
             c.cow_initial_mask = init_mask == "cow";
             c.seed = seed;
             c.kitti_geometry = kitti;
             c.seg_variant = seg_variant;
             c.fp16 = fp16;
             c.device = device;
             c.validation = validation;
             c.want_flow = flow;
             c.want_mask = mask;
             c.want_depth = depth;
             return std::make_unique<Odometry>(c);
           }),
           py::arg("intrinsics"), py::kw_only(), py::arg("vo_weights") = "", py::arg("flow_weights") = "",
           py::arg("pose_weights") = "", py::arg("seg_weights") = "", py::arg("midas_weights") = "",
           py::arg("size") = std::pair<int, int>(448, 640), py::arg("iterations") = 0, py::arg("stop_eps") = 0.0,
           py::arg("seg_thresh") = 0.7f, py::arg("init_mask") = "cow", py::arg("seed") = 0, py::arg("kitti") = false,
           py::arg("seg_variant") = "", py::arg("fp16") = false, py::arg("device") = "", py::arg("validation") = false,
           py::arg("flow") = false, py::arg("mask") = false, py::arg("depth") = false)
      .def("track", &Odometry::track, py::arg("frame"), "the next H x W x 3 uint8 BGR frame")
      .def("reset", [](Odometry& o) { o.tracker().reset(); }, "start a new sequence")
      .def("trajectory", &Odometry::trajectory, "(N, 7) poses of the frames so far, as trajectory.txt")
      .def_property_readonly("frames", [](Odometry& o) { return o.tracker().frames(); })
      .def_property_readonly("iterations", [](Odometry& o) { return o.tracker().iterations(); })
      .def_property_readonly("device", [](Odometry& o) { return o.tracker().device_name(); })
      .def_property_readonly("validation_messages", [](Odometry& o) { return o.tracker().validation_messages(); });
}
