// SPDX-License-Identifier: Apache-2.0
/// @file spvloc_py: Python bindings of the procedural home generator, the renderers and the
/// training-sample synthesis, so that training data comes from the code that runs at inference.
#include <cstdint>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <spvloc/core/error.hpp>
#include <spvloc/core/parallel.hpp>
#include <spvloc/data/training_sample.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/localize/grid.hpp>
#include <spvloc/localize/preprocess.hpp>
#include <spvloc/version.hpp>

namespace py = pybind11;
using namespace spvloc;

namespace {

/// A numpy array of `shape` holding a copy of `data`.
template <class T>
py::array_t<T> to_numpy(const std::vector<T>& data, std::vector<py::ssize_t> shape) {
    py::array_t<T> a(shape);
    std::copy(data.begin(), data.end(), a.mutable_data());
    return a;
}

Eigen::Vector3d vec3(const std::vector<double>& v, const char* what) {
    if (v.size() != 3)
        throw shape_error(std::string(what) + ": expected 3 values, got " +
                          std::to_string(v.size()));
    return {v[0], v[1], v[2]};
}

render::Extent extent_of(const std::string& e) {
    if (e == "room")
        return render::Extent::room;
    if (e == "home")
        return render::Extent::home;
    throw config_error("extent '" + e + "': expected 'room' or 'home'");
}

/// semantic (H,W) uint8, depth (H,W) float32 metres, or normal (H,W,3) float32 world frame.
py::array gbuffer_channel(const render::GBuffer& g, const std::string& kind) {
    const auto h = py::ssize_t(g.height), w = py::ssize_t(g.width);
    if (kind == "semantic")
        return to_numpy(g.semantic, {h, w});
    if (kind == "depth")
        return to_numpy(g.depth_m, {h, w});
    std::vector<float> n;
    n.reserve(g.normal.size() * 3);
    for (const auto& v : g.normal)
        n.insert(n.end(), {v.x(), v.y(), v.z()});
    return to_numpy(n, {h, w, 3});
}

render::Channels channels_of(const std::string& kind) {
    if (kind == "semantic")
        return {true, false, false};
    if (kind == "depth")
        return {false, true, false};
    if (kind == "normal")
        return {false, false, true};
    throw config_error("kind '" + kind + "': expected 'semantic', 'depth' or 'normal'");
}

render::PhotoOptions photo_options(bool furnished, std::uint64_t seed) {
    render::PhotoOptions o;
    o.seed = seed;
    o.furnished = furnished;
    return o;
}

/// (H, W, 3) uint8 array of the RGB image `render()` returns, rendered without the GIL.
template <class Fn> py::array_t<std::uint8_t> rgb_without_gil(Fn&& render) {
    geometry::ImageU8 img;
    {
        py::gil_scoped_release nogil;
        img = render();
    }
    return to_numpy(img.pixels, {img.height, img.width, 3});
}

geometry::Pose query_pose_deg(const std::vector<double>& position, double yaw, double pitch,
                              double roll) {
    return geometry::query_pose(vec3(position, "position"),
                                {deg_to_rad(yaw), deg_to_rad(pitch), deg_to_rad(roll)});
}

} // namespace

PYBIND11_MODULE(spvloc_py, m) {
    m.doc() = "spvloc: procedural homes, renderers and SPVLoc training-sample synthesis";
    m.attr("__version__") = std::to_string(SPVLOC_VERSION_MAJOR) + "." +
                            std::to_string(SPVLOC_VERSION_MINOR) + "." +
                            std::to_string(SPVLOC_VERSION_PATCH);
    py::register_exception<spvloc::error>(m, "Error", PyExc_RuntimeError);

    m.def("set_threads", &set_thread_count, py::arg("n"),
          "Threads of the C++ code (its thread team); n <= 0 keeps the current setting.");
    m.def("thread_count", &thread_count);
    m.def(
        "rotation_target",
        [](double yaw_deg, double pitch_deg, double roll_deg) {
            const auto l = geometry::network_rotation_target(
                query_pose_deg({0, 0, 0}, yaw_deg, pitch_deg, roll_deg));
            return std::vector<double>{l.x(), l.y(), l.z()};
        },
        py::arg("yaw_deg"), py::arg("pitch_deg"), py::arg("roll_deg"),
        "Network rotation target (half-angle log-quaternion of R_w2c) of a query's angles, as "
        "test sets give them (corrected roll axis).");

    py::class_<data::TrainingHome>(m, "Home",
                                   "A generated home (furnished; the photo renderer can hide "
                                   "the furniture) with its renderers. Metres, world z up.")
        .def(py::init<std::uint64_t, int>(), py::arg("seed"),
             py::arg("max_rooms") = scene::SynthOptions{}.max_rooms)
        .def_property_readonly("seed", &data::TrainingHome::seed)
        .def_property_readonly("room_count",
                               [](const data::TrainingHome& h) { return h.scene().rooms.size(); })
        .def_property_readonly("usable_rooms", &data::TrainingHome::rooms)
        .def_property_readonly("bounds",
                               [](const data::TrainingHome& h) {
                                   const auto& b = h.bounds();
                                   return py::make_tuple(
                                       std::vector<double>{b.min_m.x(), b.min_m.y(), b.min_m.z()},
                                       std::vector<double>{b.max_m.x(), b.max_m.y(), b.max_m.z()});
                               })
        .def_property_readonly(
            "panoramas",
            [](const data::TrainingHome& h) {
                std::vector<std::vector<double>> out;
                for (const auto& p : h.scene().panoramas)
                    out.push_back({p.position_m.x(), p.position_m.y(), p.position_m.z()});
                return out;
            })
        .def(
            "room_at",
            [](const data::TrainingHome& h, double x, double y) {
                return scene::room_at(h.scene(), x, y);
            },
            py::arg("x"), py::arg("y"), "Room index whose floor contains (x, y), or -1.")
        .def(
            "grid",
            [](const data::TrainingHome& h, double step_m, double height_m) {
                localize::GridOverrides o;
                o.step_m = step_m;
                o.height_m = height_m;
                const localize::GridSpec spec =
                    localize::apply_overrides(localize::reference_grid, o);
                std::vector<std::vector<double>> out;
                for (const auto& g : localize::global_grid(h.scene(), spec))
                    out.push_back({g.position_m.x(), g.position_m.y(), g.position_m.z()});
                return out;
            },
            py::arg("step_m"), py::arg("height_m"),
            "Reference positions of the evaluation's global grid (localize::global_grid): a "
            "step_m lattice over the home at absolute height height_m, on room floors.")
        .def(
            "render_panorama",
            [](const data::TrainingHome& h, const std::vector<double>& position, int height,
               int width, const std::string& kind, const std::string& extent) {
                render::GBuffer g;
                {
                    py::gil_scoped_release nogil;
                    g = h.renderer().panorama(vec3(position, "position"), width, height,
                                              extent_of(extent), channels_of(kind));
                }
                return gbuffer_channel(g, kind);
            },
            py::arg("position"), py::arg("height") = 128, py::arg("width") = 256,
            py::arg("kind") = "semantic", py::arg("extent") = "room",
            "Equirectangular semantic (uint8 ids), depth (float32 m) or normal panorama.")
        .def(
            "render_semantic_panorama",
            [](const data::TrainingHome& h, const std::vector<double>& position, int height,
               int width) {
                render::GBuffer g;
                {
                    py::gil_scoped_release nogil;
                    g = h.renderer().panorama(vec3(position, "position"), width, height);
                }
                return gbuffer_channel(g, "semantic");
            },
            py::arg("position"), py::arg("height") = 128, py::arg("width") = 256,
            "The network's reference input: semantic panorama of the position's own room.")
        .def(
            "render_perspective",
            [](const data::TrainingHome& h, const std::vector<double>& position, double yaw_deg,
               double pitch_deg, double roll_deg, double fov_deg, int size, const std::string& kind,
               const std::string& extent) {
                const auto pose = query_pose_deg(position, yaw_deg, pitch_deg, roll_deg);
                const auto cam = geometry::PinholeCamera::from_fov(deg_to_rad(fov_deg), size, size);
                render::GBuffer g;
                {
                    py::gil_scoped_release nogil;
                    g = h.renderer().perspective(pose, cam, extent_of(extent), channels_of(kind));
                }
                return gbuffer_channel(g, kind);
            },
            py::arg("position"), py::arg("yaw_deg"), py::arg("pitch_deg"), py::arg("roll_deg"),
            py::arg("fov_deg"), py::arg("size"), py::arg("kind") = "semantic",
            py::arg("extent") = "room",
            "Square perspective semantic/depth/normal view with the reference's yaw/pitch/roll.")
        .def(
            "render_rgb",
            [](const data::TrainingHome& h, const std::vector<double>& position, double yaw_deg,
               double pitch_deg, double roll_deg, double fov_deg, int size, bool furnished,
               std::uint64_t seed) {
                const auto pose = query_pose_deg(position, yaw_deg, pitch_deg, roll_deg);
                const auto cam = geometry::PinholeCamera::from_fov(deg_to_rad(fov_deg), size, size);
                return rgb_without_gil([&] {
                    return h.photo().perspective(pose, cam, photo_options(furnished, seed));
                });
            },
            py::arg("position"), py::arg("yaw_deg"), py::arg("pitch_deg"), py::arg("roll_deg"),
            py::arg("fov_deg"), py::arg("size"), py::arg("furnished") = true, py::arg("seed") = 0,
            "Photo-like RGB perspective view, (size, size, 3) uint8.")
        .def(
            "render_rgb_panorama",
            [](const data::TrainingHome& h, const std::vector<double>& position, int height,
               int width, bool furnished, std::uint64_t seed) {
                const Eigen::Vector3d p = vec3(position, "position");
                return rgb_without_gil([&] {
                    return h.photo().panorama(p, width, height, photo_options(furnished, seed));
                });
            },
            py::arg("position"), py::arg("height") = 128, py::arg("width") = 256,
            py::arg("furnished") = true, py::arg("seed") = 0,
            "Photo-like RGB equirectangular panorama, (height, width, 3) uint8.")
        .def(
            "viewport",
            [](const data::TrainingHome& h, const std::vector<double>& query_position,
               double yaw_deg, double pitch_deg, double roll_deg, double fov_deg, int size,
               const std::vector<double>& pano_position, int height, int width) {
                const auto pose = query_pose_deg(query_position, yaw_deg, pitch_deg, roll_deg);
                const auto cam = geometry::PinholeCamera::from_fov(deg_to_rad(fov_deg), size, size);
                render::ViewportOptions vo;
                vo.width = width;
                vo.height = height;
                render::Viewport v;
                {
                    py::gil_scoped_release nogil;
                    v = render::viewport_truth(h.renderer(), pose, cam,
                                               vec3(pano_position, "pano_position"), vo);
                }
                return py::make_tuple(to_numpy(v.mask, {height, width}),
                                      std::vector<int>{v.box.x1, v.box.y1, v.box.x2, v.box.y2});
            },
            py::arg("query_position"), py::arg("yaw_deg"), py::arg("pitch_deg"),
            py::arg("roll_deg"), py::arg("fov_deg"), py::arg("size"), py::arg("pano_position"),
            py::arg("height") = 128, py::arg("width") = 256,
            "Viewport ground truth: (mask (H, W) uint8, box [x1, y1, x2, y2] inclusive).");

    m.def(
        "preprocess_query",
        [](const py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>& rgb,
           int size, const std::string& normalization) {
            if (rgb.ndim() != 3 || rgb.shape(2) != 3)
                throw shape_error("preprocess_query: rgb must be (H, W, 3) uint8");
            geometry::ImageU8 img;
            img.height = int(rgb.shape(0));
            img.width = int(rgb.shape(1));
            img.channels = 3;
            img.pixels.assign(rgb.data(), rgb.data() + rgb.size());
            const auto t = localize::preprocess_query(
                img, size, nn::query_normalization_of(normalization, "preprocess_query"));
            return to_numpy(std::vector<float>(t.data(), t.data() + t.size()),
                            {3, py::ssize_t(size), py::ssize_t(size)});
        },
        py::arg("rgb"), py::arg("size"), py::arg("normalization") = "imagenet",
        "The localizer's network input (3, size, size) float32 of an (H, W, 3) uint8 photo.");

    m.def(
        "make_batch",
        [](const std::vector<std::uint64_t>& home_seeds, std::uint64_t seed, int query_size,
           int pano_height, int pano_width, double fov_min_deg, double fov_max_deg,
           int pitch_range_deg, int roll_range_deg, bool valid_yaw, bool paper_roll,
           double furnished_prob, double capture_min_m, double capture_max_m, int near_samples,
           int far_samples, const std::vector<double>& offsets_m, bool filter_samples, int threads,
           int photo_size, double fov_focus_prob, const std::vector<double>& fov_focus_deg,
           int home_max_rooms, double plain_finish_prob, double fill_light_prob,
           double fill_light_max, double sun_prob, double sun_max, double window_light_prob,
           double window_light_max, double glass_door_prob, double glass_door_max) {
            data::TrainingSampleOptions o;
            o.home_max_rooms = home_max_rooms;
            o.plain_finish_prob = plain_finish_prob;
            o.fill_light_prob = fill_light_prob;
            o.fill_light_max = float(fill_light_max);
            o.sun_prob = sun_prob;
            o.sun_max = float(sun_max);
            o.window_light_prob = window_light_prob;
            o.window_light_max = float(window_light_max);
            o.glass_door_prob = glass_door_prob;
            o.glass_door_max = float(glass_door_max);
            o.query_size = query_size;
            o.photo_size = photo_size;
            o.fov_focus_prob = fov_focus_prob;
            if (fov_focus_deg.size() != 2)
                throw config_error("make_batch: fov_focus_deg needs 2 values (min, max), got " +
                                   std::to_string(fov_focus_deg.size()));
            o.fov_focus_min_deg = fov_focus_deg[0];
            o.fov_focus_max_deg = fov_focus_deg[1];
            o.pano_height = pano_height;
            o.pano_width = pano_width;
            o.fov_min_deg = fov_min_deg;
            o.fov_max_deg = fov_max_deg;
            o.pitch_range_deg = pitch_range_deg;
            o.roll_range_deg = roll_range_deg;
            o.valid_yaw = valid_yaw;
            o.roll_axis = paper_roll ? geometry::RollAxis::paper : geometry::RollAxis::corrected;
            o.furnished_prob = furnished_prob;
            o.capture_min_m = capture_min_m;
            o.capture_max_m = capture_max_m;
            o.near_samples = near_samples;
            o.far_samples = far_samples;
            o.near_offsets_m = vec3(offsets_m, "offsets_m");
            o.filter = filter_samples;
            if (near_samples < 0 || far_samples < 0 || near_samples + far_samples == 0)
                throw config_error("make_batch: need at least one reference (near_samples=" +
                                   std::to_string(near_samples) +
                                   ", far_samples=" + std::to_string(far_samples) + ")");
            data::TrainingBatch t;
            {
                py::gil_scoped_release nogil;
                set_thread_count(threads);
                t = data::make_training_batch(home_seeds, seed, o);
            }
            const auto b = py::ssize_t(t.batch), k = py::ssize_t(t.references);
            const auto s = py::ssize_t(t.query_size), ps = py::ssize_t(t.photo_size),
                       h = py::ssize_t(t.pano_height), w = py::ssize_t(t.pano_width);
            py::dict d;
            d["query_rgb"] = to_numpy(t.query_rgb, {b, ps, ps, 3});
            d["query_semantic"] = to_numpy(t.query_semantic, {b, s, s});
            d["query_normal"] = to_numpy(t.query_normal, {b, s, s, 3});
            d["fov_rad"] = to_numpy(t.fov_rad, {b});
            d["query_position"] = to_numpy(t.query_position_m, {b, 3});
            d["query_rotation"] = to_numpy(t.query_rotation, {b, 3, 3});
            d["ypr_deg"] = to_numpy(t.ypr_deg, {b, 3});
            d["log_q"] = to_numpy(t.log_q, {b, 3});
            d["query_room"] = to_numpy(t.query_room, {b});
            d["furnished"] = to_numpy(t.furnished, {b});
            d["passed_filter"] = to_numpy(t.passed_filter, {b});
            d["home_seed"] = to_numpy(t.home_seed, {b});
            d["pano_semantic"] = to_numpy(t.pano_semantic, {b, k, h, w});
            d["viewport_mask"] = to_numpy(t.viewport_mask, {b, k, h, w});
            d["box"] = to_numpy(t.box, {b, k, 4});
            d["box_label"] = to_numpy(t.box_label, {b, k});
            d["pano_position"] = to_numpy(t.pano_position_m, {b, k, 3});
            d["pano_room"] = to_numpy(t.pano_room, {b, k});
            d["delta_t"] = to_numpy(t.delta_t, {b, k, 3});
            d["near"] = to_numpy(t.near, {b, k});
            return d;
        },
        py::arg("home_seeds"), py::arg("seed"), py::arg("query_size") = 128,
        py::arg("pano_height") = 128, py::arg("pano_width") = 256, py::arg("fov_min_deg") = 45.0,
        py::arg("fov_max_deg") = 135.0, py::arg("pitch_range_deg") = 10,
        py::arg("roll_range_deg") = 10, py::arg("valid_yaw") = true, py::arg("paper_roll") = false,
        py::arg("furnished_prob") = 0.5, py::arg("capture_min_m") = 1.2,
        py::arg("capture_max_m") = 1.8, py::arg("near_samples") = 4, py::arg("far_samples") = 1,
        py::arg("offsets_m") = std::vector<double>{1.4, 1.4, 0.3}, py::arg("filter_samples") = true,
        py::arg("threads") = 0, py::arg("photo_size") = 0, py::arg("fov_focus_prob") = 0.0,
        py::arg("fov_focus_deg") = std::vector<double>{75.0, 105.0},
        py::arg("home_max_rooms") = scene::SynthOptions{}.max_rooms,
        py::arg("plain_finish_prob") = 0.0, py::arg("fill_light_prob") = 0.0,
        py::arg("fill_light_max") = 1.0, py::arg("sun_prob") = 0.0, py::arg("sun_max") = 6.0,
        py::arg("window_light_prob") = 0.0, py::arg("window_light_max") = 2.0,
        py::arg("glass_door_prob") = 0.0, py::arg("glass_door_max") = 1.0,
        "Synthesises a training batch (one sample per home seed) without the GIL; returns a dict "
        "of numpy arrays (see docs/training.md).");
}
