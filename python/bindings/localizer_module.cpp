// SPDX-License-Identifier: Apache-2.0
/// @file spvloc._core: the Python API for inference (python/spvloc, README "Python"). A thin
/// user of localize::BuildingLocalizer and localize/result_json.hpp, so that `Localizer.localize`
/// returns what `spvloc localize --json` prints. The GIL is released while it works.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <spvloc/core/error.hpp>
#include <spvloc/core/parallel.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/io/exif.hpp>
#include <spvloc/localize/building_localizer.hpp>
#include <spvloc/localize/result_json.hpp>
#include <spvloc/version.hpp>

namespace py = pybind11;
using namespace spvloc;

namespace {

/// An (H, W, 3) uint8 array as an image; TypeError / ValueError naming `what` otherwise (no
/// silent conversion: a float image in [0, 1] would be read as black).
geometry::ImageU8 image_of(const py::array& a, const std::string& what) {
    if (!a.dtype().is(py::dtype::of<std::uint8_t>()))
        throw py::type_error(what + ": expected a uint8 array of shape (H, W, 3), got dtype " +
                             std::string(py::str(a.dtype())));
    if (a.ndim() != 3 || a.shape(2) != 3)
        throw py::value_error(what + ": expected shape (H, W, 3) (RGB), got " +
                              std::string(py::str(py::tuple(py::cast(
                                  std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))));
    const auto c = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(a);
    geometry::ImageU8 img{int(a.shape(1)), int(a.shape(0)), 3, {}};
    img.pixels.assign(c.data(), c.data() + c.size());
    return img;
}

/// A Python object (dict, list, float, ...) of a JSON value.
py::object to_python(const nlohmann::ordered_json& j) {
    return py::module_::import("json").attr("loads")(j.dump());
}

/// The level pose of (x, y, z, yaw_deg), the CLI's --gt.
std::optional<geometry::Pose> ground_truth(const std::optional<std::vector<double>>& gt) {
    if (!gt)
        return std::nullopt;
    if (gt->size() != 4)
        throw py::value_error("gt: expected (x, y, z, yaw_deg), got " + std::to_string(gt->size()) +
                              " values");
    const auto& v = *gt;
    return geometry::query_pose({v[0], v[1], v[2]}, {deg_to_rad(v[3]), 0.0, 0.0});
}

/// The keywords of Localizer.localize by the names of the options they set.
const localize::OptionNames keyword_names{
    "top", "refine", "refine_candidates", "candidate_spacing", "verify", "verify_weight"};

/// localize::BuildingLocalizer with the thread count it runs with.
struct PyLocalizer {
    localize::BuildingLocalizer localizer;
    int threads;

    /// Runs `fn` without the GIL, on `threads` threads.
    template <class Fn> auto without_gil(Fn&& fn) {
        py::gil_scoped_release nogil;
        set_thread_count(threads);
        return fn();
    }
};

PyLocalizer make_localizer(const std::filesystem::path& model,
                           const std::optional<std::filesystem::path>& scene,
                           const std::optional<std::filesystem::path>& cache,
                           const std::string& grid, std::optional<double> grid_step,
                           std::optional<double> height,
                           const std::optional<std::vector<std::vector<double>>>& positions,
                           bool load_scene, int threads, const std::string& precision_name) {
    if (scene.has_value() == cache.has_value())
        throw py::value_error("Localizer: give exactly one of scene= or cache=");
    if (threads < 0)
        throw py::value_error("threads: expected >= 0 (0: the default thread count), got " +
                              std::to_string(threads));
    if (cache && (grid != "global" || grid_step || height || positions))
        throw py::value_error("grid, grid_step, height and positions set how references are "
                              "prepared; a cache holds references prepared with its own grid");
    if (positions && (grid != "global" || grid_step || height))
        throw py::value_error("positions: the references go where they are listed; grid, "
                              "grid_step and height are for a lattice");
    const auto requested = tensor::gemm_precision_named(precision_name);
    if (!requested)
        throw py::value_error("precision: expected 'fp32' or 'bf16', got '" + precision_name + "'");
    // bf16 without its kernel in this build computes fp32 (Localizer.precision says which).
    const tensor::GemmPrecision precision = tensor::effective_precision(*requested);
    std::optional<localize::ListedGrid> listed;
    if (positions) {
        listed.emplace();
        for (std::size_t i = 0; i < positions->size(); ++i) {
            const auto& p = (*positions)[i];
            if (p.size() != 3)
                throw py::value_error("positions[" + std::to_string(i) +
                                      "]: expected (x, y, z) in metres, got " +
                                      std::to_string(p.size()) + " values");
            listed->positions.push_back({{p[0], p[1], p[2]}, -1});
        }
    }
    py::gil_scoped_release nogil;
    set_thread_count(threads);
    if (cache)
        return {localize::BuildingLocalizer::from_cache(model, *cache, load_scene, precision),
                threads};
    if (listed)
        return {localize::BuildingLocalizer::from_scene(model, *scene, *listed, {}, precision),
                threads};
    const localize::GridSpec spec = localize::apply_overrides(
        localize::reference_grid, {localize::parse_grid_scheme(grid), grid_step, height, {}});
    return {localize::BuildingLocalizer::from_scene(model, *scene, spec, {}, precision), threads};
}

} // namespace

PYBIND11_MODULE(_core, m) {
    m.doc() = "spvloc: 6-DoF localization of a photo in a semantic 3D building model (C++ core)";
    m.attr("__version__") = std::to_string(SPVLOC_VERSION_MAJOR) + "." +
                            std::to_string(SPVLOC_VERSION_MINOR) + "." +
                            std::to_string(SPVLOC_VERSION_PATCH);
    py::register_exception<spvloc::error>(m, "Error", PyExc_RuntimeError);

    m.def(
        "read_image",
        [](const std::string& path) {
            geometry::ImageU8 img;
            {
                py::gil_scoped_release nogil;
                img = io::read_photo_rgb(path);
            }
            py::array_t<std::uint8_t> a(
                {py::ssize_t(img.height), py::ssize_t(img.width), py::ssize_t(3)});
            std::copy(img.pixels.begin(), img.pixels.end(), a.mutable_data());
            return a;
        },
        py::arg("path"),
        "A PNG or JPEG as an (H, W, 3) uint8 RGB array, turned upright by its EXIF orientation "
        "(as `spvloc localize` reads photos).");
    m.def(
        "exif_fov",
        [](const std::string& path) -> py::object {
            geometry::ImageU8 img = io::read_photo_rgb(path);
            const auto f = io::exif_horizontal_fov(path, img.width, img.height);
            if (!f)
                return py::none();
            return py::make_tuple(f->hfov_deg, f->source);
        },
        py::arg("path"),
        "(fov_deg, source): the horizontal FoV over the upright width from the photo's EXIF "
        "focal length, or None without one.");

    py::class_<PyLocalizer>(m, "Localizer")
        .def(py::init(&make_localizer), py::arg("model"), py::kw_only(),
             py::arg("scene") = py::none(), py::arg("cache") = py::none(),
             py::arg("grid") = "global", py::arg("grid_step") = py::none(),
             py::arg("height") = py::none(), py::arg("positions") = py::none(),
             py::arg("load_scene") = true, py::arg("threads") = 0, py::arg("precision") = "fp32")
        .def(
            "localize",
            [](PyLocalizer& self, const py::array& image, double fov_deg, std::optional<int> top,
               const std::string& protocol, std::optional<int> refine,
               std::optional<int> refine_candidates, std::optional<double> candidate_spacing,
               std::optional<int> verify, std::optional<double> verify_weight,
               std::optional<std::vector<double>> gt, const std::string& fov_source) {
                if (!(fov_deg > 0.0 && fov_deg < 180.0))
                    throw py::value_error("fov_deg: " + std::to_string(fov_deg) +
                                          " must lie in (0, 180) degrees (full horizontal FoV)");
                const geometry::ImageU8 img = image_of(image, "image");
                const auto options = localize::apply_overrides(
                    localize::protocol_options(protocol),
                    {top, refine, refine_candidates, candidate_spacing, verify, verify_weight},
                    keyword_names);
                const auto truth = ground_truth(gt);
                const auto j = self.without_gil([&] {
                    const auto camera = geometry::PinholeCamera::from_fov(deg_to_rad(fov_deg),
                                                                          img.width, img.height);
                    return localize::result_json(self.localizer.localize(img, camera, options),
                                                 fov_deg, fov_source, 0.0, self.localizer.scene(),
                                                 truth);
                });
                return to_python(j);
            },
            py::arg("image"), py::arg("fov_deg"), py::kw_only(), py::arg("top") = py::none(),
            py::arg("protocol") = "recommended", py::arg("refine") = py::none(),
            py::arg("refine_candidates") = py::none(), py::arg("candidate_spacing") = py::none(),
            py::arg("verify") = py::none(), py::arg("verify_weight") = py::none(),
            py::arg("gt") = py::none(), py::arg("fov_source") = "fov_deg")
        .def(
            "localize_panorama",
            [](PyLocalizer& self, const py::array& image, int views, const std::string& protocol,
               std::optional<std::vector<double>> gt) {
                const geometry::ImageU8 img = image_of(image, "image");
                localize::PanoramaOptions o;
                o.views = views;
                o.view_options = localize::protocol_options(protocol);
                const auto truth = ground_truth(gt);
                const auto j = self.without_gil([&] {
                    return localize::panorama_json(self.localizer.localize_panorama(img, o), 0.0,
                                                   self.localizer.scene(), truth);
                });
                return to_python(j);
            },
            py::arg("image"), py::kw_only(), py::arg("views") = 8,
            py::arg("protocol") = "recommended", py::arg("gt") = py::none())
        .def_property_readonly(
            "references",
            [](const PyLocalizer& self) { return self.localizer.references().size(); })
        .def_property_readonly(
            "architecture",
            [](const PyLocalizer& self) { return self.localizer.references().architecture; })
        .def_property_readonly(
            "scene_path",
            [](const PyLocalizer& self) { return self.localizer.references().scene_path; })
        .def_property_readonly(
            "has_scene", [](const PyLocalizer& self) { return self.localizer.scene() != nullptr; })
        .def_property_readonly("prepare_ms",
                               [](const PyLocalizer& self) { return self.localizer.prepare_ms(); })
        .def_property_readonly("precision", [](const PyLocalizer& self) {
            return tensor::gemm_precision_name(self.localizer.precision());
        });
}
