// SPDX-License-Identifier: Apache-2.0
/// @file Photo-like RGB renders of a home, so that synthetic queries look like photographs and
/// the network has to bridge a domain gap: per-room materials from the scene's appearance
/// sidecar with procedural textures, skirting boards and door/window frames that the semantic
/// model lacks, ceiling lamps and window light with soft shadows, ambient occlusion, bright
/// windows showing an exterior, furniture boxes as occluders, and a camera model with exposure,
/// white balance and sensor noise. Equirectangular panoramas and perspective views share the
/// ray-casting core (render::cast_image); shadow and AO rays use the any-hit traversal.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <spvloc/core/parallel.hpp>
#include <spvloc/core/rng.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/geometry/equirect.hpp>
#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/render/raycaster.hpp>
#include <spvloc/render/scene_renderer.hpp>
#include <spvloc/scene/scene.hpp>
#include <spvloc/scene/triangulate.hpp>

namespace spvloc::render {

/// Per-image variation and quality knobs of the photo renderer.
struct PhotoOptions {
    std::uint64_t seed = 0;        ///< drives exposure, white balance, noise and light jitter
    bool furnished = true;         ///< furniture boxes (bbox_3d) as occluders
    int ao_rays = 1;               ///< ambient-occlusion rays per pixel
    float ao_radius_m = 0.5f;      ///< occluders farther than this do not darken
    bool camera_variation = true;  ///< random exposure and white balance from `seed`
    float noise_sigma_max = 0.02f; ///< sensor noise σ is drawn from [0, this] (display units)
    /// Extra bounce light from every direction (linear units; the base ambient is 0.2): real
    /// interiors are lit by many bounces, so their ceilings and shaded walls are bright.
    float fill_light = 0.0f;
    /// Light samples per pixel (each: the AO rays, one lamp and one window shadow ray), averaged:
    /// 1 gives the grain of a one-sample render, more give the smooth light of a real photo.
    int light_samples = 1;
    /// Direct sunlight through the window glass (linear units; 0: none): the sharp bright
    /// patches that daylit rooms have on their floors and walls. Its direction comes from
    /// `seed`: 15–55° above the horizon, shining in through a window of the camera's room.
    float sun = 0.0f;
    /// Strength of the windows as area lights into their rooms (0: off, the renders of before
    /// the window lights worked; 1: their designed strength): daylight through the windows.
    float window_light = 0.0f;
    /// Share of the home's doors that are glass in this photo (0: none, 1: all; each door
    /// decided from `seed`): a frame and bars around panes that show what lies behind, as the
    /// glass balcony and patio doors of real apartments. The semantic model's doors are
    /// unchanged, so the network has to tell a glass door from a window.
    float glass_doors = 0.0f;
};

/// The largest PhotoOptions::fill_light the CLI and the training sampler accept (five times
/// the lamp-lit brightness of a wall: beyond it every render is white).
inline constexpr float max_fill_light = 10.0f;
/// The most PhotoOptions::light_samples the CLI and the training sampler accept.
inline constexpr int max_light_samples = 64;
/// The largest PhotoOptions::sun the CLI and the training sampler accept.
inline constexpr float max_sun = 20.0f;
/// The largest PhotoOptions::window_light the CLI and the training sampler accept.
inline constexpr float max_window_light = 10.0f;

namespace detail {

/// Smooth 2-D value noise in [0, 1] on an integer lattice.
inline float value_noise(float x, float y, std::uint64_t seed) noexcept {
    const float fx = std::floor(x), fy = std::floor(y);
    const auto ix = std::uint64_t(std::int64_t(fx)), iy = std::uint64_t(std::int64_t(fy));
    const float tx = x - fx, ty = y - fy;
    const float sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
    const float a = hash01(seed, ix, iy), b = hash01(seed, ix + 1, iy);
    const float c = hash01(seed, ix, iy + 1), d = hash01(seed, ix + 1, iy + 1);
    return (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy;
}
/// Two octaves of value noise.
inline float fbm(float x, float y, std::uint64_t seed) noexcept {
    return 0.65f * value_noise(x, y, seed) + 0.35f * value_noise(2.1f * x, 2.1f * y, seed + 7);
}

/// Procedural pattern of a material (scene::Material::kind, resolved once).
enum class Pattern : std::uint8_t { paint, wallpaper, plaster, wood, tile, carpet, stone };

/// A material ready for shading: pattern, two colours, period.
struct Texture {
    Pattern pattern = Pattern::paint;
    Eigen::Vector3f a = Eigen::Vector3f::Constant(0.8f);
    Eigen::Vector3f b = Eigen::Vector3f::Constant(0.7f);
    float scale = 0.2f;
};

/// The texture of a sidecar material; unknown kinds shade as paint.
inline Texture texture_of(const scene::Material& m) {
    static const std::array<std::pair<const char*, Pattern>, 7> kinds{
        {{"paint", Pattern::paint},
         {"wallpaper", Pattern::wallpaper},
         {"plaster", Pattern::plaster},
         {"wood", Pattern::wood},
         {"tile", Pattern::tile},
         {"carpet", Pattern::carpet},
         {"stone", Pattern::stone}}};
    Texture t{Pattern::paint, m.albedo, m.albedo_secondary, std::max(0.02f, m.pattern_scale_m)};
    for (const auto& [name, pattern] : kinds)
        if (m.kind == name)
            t.pattern = pattern;
    return t;
}

/// Albedo (display-referred, [0, 1]) of a texture at surface coordinates (s, t) in metres.
inline Eigen::Vector3f material_albedo(const Texture& m, float s, float t, std::uint64_t seed) {
    const float scale = m.scale;
    const Eigen::Vector3f& a = m.a;
    const Eigen::Vector3f& b = m.b;
    const Pattern kind = m.pattern;
    if (kind == Pattern::wallpaper) {
        const float f = s / scale - std::floor(s / scale);
        return (f < 0.5f ? a : b) * (0.97f + 0.06f * value_noise(s * 20, t * 20, seed));
    }
    if (kind == Pattern::wood) {
        // Planks of width `scale` along s, staggered board ends every ~1.2 m.
        const float row = std::floor(t / scale);
        const float along = s + 0.37f * row;
        const float board = std::floor(along / 1.2f);
        const float tint =
            hash01(seed, std::uint64_t(std::int64_t(row)), std::uint64_t(std::int64_t(board)));
        const float grain = value_noise(along * 1.5f, t * 60.0f, seed + 3);
        const float fr = t / scale - row, fa = along / 1.2f - board;
        const float gap = (fr < 0.03f || fa < 0.004f) ? 0.6f : 1.0f;
        return (a + (b - a) * tint) * (0.85f + 0.3f * grain) * gap;
    }
    if (kind == Pattern::tile) {
        const float fs = s / scale - std::floor(s / scale), ft = t / scale - std::floor(t / scale);
        const float grout = 0.006f / scale;
        if (fs < grout || ft < grout)
            return b;
        const float tint = hash01(seed, std::uint64_t(std::int64_t(std::floor(s / scale))),
                                  std::uint64_t(std::int64_t(std::floor(t / scale))));
        return a * (0.94f + 0.1f * tint);
    }
    if (kind == Pattern::carpet)
        return a * (0.8f + 0.35f * value_noise(s * 70, t * 70, seed)) *
               (0.92f + 0.12f * value_noise(s * 3, t * 3, seed + 1));
    if (kind == Pattern::stone) {
        const float f = fbm(s / scale, t / scale, seed);
        return a + (b - a) * f;
    }
    if (kind == Pattern::plaster)
        return a * (0.9f + 0.16f * fbm(s * 4, t * 4, seed));
    return a * (0.97f + 0.05f * fbm(s * 2, t * 2, seed)); // paint
}

/// The exterior seen through a window along direction d: sky gradient, sun-lit haze, ground.
inline Eigen::Vector3f exterior_radiance(const Eigen::Vector3f& d, std::uint64_t seed) {
    const float z = d.z();
    if (z < -0.02f) { // ground: lawn or paving
        const float g = 0.8f + 0.4f * value_noise(d.x() / -z * 2, d.y() / -z * 2, seed);
        return Eigen::Vector3f(0.25f, 0.32f, 0.18f) * g * 2.0f;
    }
    // Distant buildings / trees as a band above the horizon.
    const float lon = std::atan2(d.x(), d.y());
    const float skyline = 0.08f * value_noise(lon * 6.0f, 0.0f, seed + 11);
    if (z < skyline)
        return Eigen::Vector3f(0.35f, 0.38f, 0.33f) * 1.6f;
    const float h = std::min(1.0f, z);
    return (Eigen::Vector3f(0.9f, 0.95f, 1.0f) * (1 - h) +
            Eigen::Vector3f(0.45f, 0.62f, 0.9f) * h) *
           4.0f;
}

/// Linear-light camera output to 8 bits: a soft shoulder, then gamma 2 (a cheap stand-in for
/// the sRGB curve, which costs a pow per channel).
inline std::uint8_t encode_display(float linear) noexcept {
    const float x = std::max(0.0f, linear);
    const float mapped = x / (1.0f + 0.25f * x) * 1.25f; // ≈ identity near 0, soft shoulder
    return std::uint8_t(std::clamp(std::sqrt(mapped) * 255.0f + 0.5f, 0.0f, 255.0f));
}

/// Display-referred albedo to linear light, gamma 2 (the inverse of encode_display's curve).
inline Eigen::Vector3f display_to_linear(const Eigen::Vector3f& c) {
    return c.cwiseProduct(c);
}

} // namespace detail

/// What a triangle of the photo mesh is made of.
enum class Surface : std::uint8_t { floor, ceiling, wall, door, window, furniture };

/// Photo-like renderer of one scene: builds the furnished and empty meshes (clipped geometry
/// plus furniture boxes) and their BVHs once; renders are const and thread-safe.
class PhotoRenderer {
  public:
    /// The scene must outlive the renderer. Throws like SceneRenderer.
    explicit PhotoRenderer(const scene::Scene& scene) : scene_(&scene), semantic_(scene) {
        scene::TriangleMesh mesh = scene::home_mesh(scene, scene::MeshKind::clipped);
        base_triangles_ = mesh.triangles.size();
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
            surface_.push_back(surface_of(mesh.semantic[t]));
        // Two rooms sharing a wall each have their own coplanar wall polygon; moving every wall
        // 2 mm along its normal (into its room) lets each side see its own wall instead of a
        // per-pixel mix of both. Polygons own their vertices, so each moves once.
        std::vector<std::uint8_t> moved(mesh.positions.size(), 0);
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
            if (surface_[t] != Surface::wall || mesh.polygon[t] < 0)
                continue;
            const Eigen::Vector3f n =
                scene.polygons[std::size_t(mesh.polygon[t])].normal.normalized().cast<float>();
            for (std::uint32_t v : mesh.triangles[t])
                if (!moved[v]) {
                    moved[v] = 1;
                    mesh.positions[v] += 2e-3f * n;
                }
        }
        furniture_.clear();
        for (std::size_t o = 0; o < scene.objects.size(); ++o)
            append_box(mesh, scene.objects[o], int(o));
        room_of_triangle_ = mesh.room;
        polygon_of_triangle_ = mesh.polygon;
        furnished_ = std::make_unique<MeshBvh>(mesh);
        std::vector<std::array<std::uint32_t, 3>> empty_tris(
            mesh.triangles.begin(), mesh.triangles.begin() + std::ptrdiff_t(base_triangles_));
        empty_ = std::make_unique<Bvh>(mesh.positions, empty_tris);
        // Shadow and AO rays start and end inside one room: per-room occluder BVHs (the room's
        // triangles, with or without its furniture) keep them short.
        std::vector<std::vector<std::array<std::uint32_t, 3>>> with(scene.rooms.size()),
            without(scene.rooms.size());
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
            const int r = mesh.room[t];
            if (r < 0)
                continue;
            with[std::size_t(r)].push_back(mesh.triangles[t]);
            if (t < base_triangles_)
                without[std::size_t(r)].push_back(mesh.triangles[t]);
        }
        for (std::size_t r = 0; r < scene.rooms.size(); ++r) {
            room_occluders_furnished_.emplace_back(mesh.positions, with[r]);
            room_occluders_empty_.emplace_back(mesh.positions, without[r]);
        }
        prepare_lights();
        prepare_holes();
        prepare_doors();
        prepare_textures();
    }

    /// RGB equirectangular panorama (width×height, world-axis aligned) from a position inside
    /// the model. Throws config_error for positions outside the model or a non-positive size.
    [[nodiscard]] geometry::ImageU8 panorama(const Eigen::Vector3d& position_m, int width = 256,
                                             int height = 128,
                                             const PhotoOptions& options = {}) const {
        const geometry::EquirectRayTable table(width, height);
        return render(position_m, table.rays(), width, height, options);
    }

    /// RGB perspective view of a camera at `pose` with intrinsics `camera`.
    [[nodiscard]] geometry::ImageU8 perspective(const geometry::Pose& pose,
                                                const geometry::PinholeCamera& camera,
                                                const PhotoOptions& options = {}) const {
        return render(pose.position_m(), perspective_rays(pose, camera), camera.width(),
                      camera.height(), options);
    }

    /// Renders from a position along unit directions (row-major width×height).
    [[nodiscard]] geometry::ImageU8 render(const Eigen::Vector3d& position_m,
                                           std::span<const Eigen::Vector3f> directions, int width,
                                           int height, const PhotoOptions& options) const {
        const int room = semantic_.room_of(position_m); // throws for positions outside the model
        const Eigen::Vector3f to_sun = sun_direction(options.seed, std::size_t(room));
        const std::size_t n = std::size_t(width) * std::size_t(height);
        std::vector<Hit> hits(n);
        const Eigen::Vector3f origin = position_m.cast<float>();
        cast_image(home_bvh(options), origin, directions, width, height, hits);
        const Camera cam = camera_response(options);
        geometry::ImageU8 img{width, height, 3, std::vector<std::uint8_t>(n * 3)};
        parallel_for(0, height, [&](std::int64_t r) {
            for (int c = 0; c < width; ++c) {
                const std::size_t i = std::size_t(r) * std::size_t(width) + std::size_t(c);
                const Eigen::Vector3f rad =
                    shade(origin, directions[i], hits[i], i, to_sun, options);
                write_pixel(img, i, rad, cam, options.seed);
            }
        });
        return img;
    }

  private:
    /// Panes of glass doors one camera ray passes through at most (a door's two faces, then
    /// another door behind it).
    static constexpr int max_glass_depth = 4;

    struct Camera {
        Eigen::Vector3f gain; ///< exposure × white balance
        float noise_sigma;
    };
    struct PointLight {
        Eigen::Vector3f position, color;
        float power;
    };
    struct WindowLight {
        Eigen::Vector3f corner, edge_s, edge_t, normal; ///< rectangle and its room-side normal
    };
    struct HoleRect {
        int polygon;
        float s0, s1, z0, z1; ///< in the wall's (s, z) coordinates
        bool door;
    };

    static Surface surface_of(scene::SemanticClass c) {
        switch (c) {
        case scene::SemanticClass::floor:
            return Surface::floor;
        case scene::SemanticClass::ceiling:
            return Surface::ceiling;
        case scene::SemanticClass::door:
            return Surface::door;
        case scene::SemanticClass::window:
            return Surface::window;
        default:
            return Surface::wall;
        }
    }

    void append_box(scene::TriangleMesh& mesh, const scene::ObjectBox& box, int index) {
        const auto base = std::uint32_t(mesh.positions.size());
        for (int k = 0; k < 8; ++k) {
            Eigen::Vector3d p = box.centroid_m;
            for (int a = 0; a < 3; ++a)
                p +=
                    ((k >> a) & 1 ? 1.0 : -1.0) * box.half_size_m[a] * box.basis.row(a).transpose();
            mesh.positions.push_back(p.cast<float>());
        }
        static constexpr std::array<std::array<std::uint32_t, 4>, 6> faces{
            {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}}};
        const int room = scene::room_at(*scene_, box.centroid_m.x(), box.centroid_m.y());
        for (const auto& f : faces)
            for (const auto& tri : {std::array<std::uint32_t, 3>{f[0], f[1], f[2]},
                                    std::array<std::uint32_t, 3>{f[0], f[2], f[3]}}) {
                mesh.triangles.push_back({base + tri[0], base + tri[1], base + tri[2]});
                mesh.semantic.push_back(scene::SemanticClass::void_);
                mesh.room.push_back(room);
                mesh.polygon.push_back(-1);
                surface_.push_back(Surface::furniture);
                furniture_.push_back(index);
            }
    }

    /// Lamps from the sidecar, or one ceiling lamp per room when it has none; windows as area
    /// lights of the rooms listing them.
    void prepare_lights() {
        const scene::Scene& s = *scene_;
        lamps_.assign(s.rooms.size(), {});
        windows_.assign(s.rooms.size(), {});
        for (const auto& l : s.appearance.lights)
            if (l.room >= 0 && std::size_t(l.room) < s.rooms.size())
                lamps_[std::size_t(l.room)].push_back(
                    {l.position_m.cast<float>(), l.color, std::max(0.0f, l.intensity)});
        for (std::size_t r = 0; r < s.rooms.size(); ++r) {
            float top = -1e30f, bottom = 1e30f;
            Eigen::Vector2d centre = Eigen::Vector2d::Zero();
            for (const auto& p : s.rooms[r].floor_xy)
                centre += p;
            if (!s.rooms[r].floor_xy.empty())
                centre /= double(s.rooms[r].floor_xy.size());
            for (int pi : s.rooms[r].polygon_indices) {
                const scene::Polygon& poly = s.polygons[std::size_t(pi)];
                for (const auto& p : poly.outer) {
                    top = std::max(top, float(p.z()));
                    bottom = std::min(bottom, float(p.z()));
                }
            }
            if (lamps_[r].empty() && top > bottom)
                lamps_[r].push_back(
                    {Eigen::Vector3f(float(centre.x()), float(centre.y()), top - 0.25f),
                     Eigen::Vector3f(1.0f, 0.93f, 0.82f), 1.0f});
            floor_z_.push_back(bottom);
            ceiling_z_.push_back(top);
        }
        // Windows belong to no room's polygon list: each lights the room(s) on either side of it,
        // found 10 cm from its centre along its normal.
        for (const scene::Polygon& poly : s.polygons) {
            if (poly.semantic != scene::SemanticClass::window || poly.outer.size() < 3)
                continue;
            Eigen::Vector3d lo = poly.outer[0], hi = poly.outer[0];
            for (const auto& p : poly.outer) {
                lo = lo.cwiseMin(p);
                hi = hi.cwiseMax(p);
            }
            const Eigen::Vector3d n = poly.normal.normalized(), centre = 0.5 * (lo + hi);
            WindowLight w;
            w.corner = lo.cast<float>();
            w.edge_s = (hi - lo).cwiseProduct(Eigen::Vector3d(1, 1, 0)).cast<float>();
            w.edge_t = Eigen::Vector3f(0, 0, float(hi.z() - lo.z()));
            for (const double side : {1.0, -1.0}) {
                const Eigen::Vector3d q = centre + 0.1 * side * n;
                const int r = scene::room_at(s, q.x(), q.y());
                if (r < 0)
                    continue;
                w.normal = (side * n).cast<float>(); // into room r
                windows_[std::size_t(r)].push_back(w);
            }
        }
    }

    /// Door/window holes of every wall, in the wall's (s, z) coordinates, for frames.
    void prepare_holes() {
        const scene::Scene& s = *scene_;
        holes_.assign(s.polygons.size(), {});
        for (std::size_t pi = 0; pi < s.polygons.size(); ++pi) {
            const scene::Polygon& poly = s.polygons[pi];
            const Eigen::Vector3d horiz = wall_axis(poly.normal);
            const auto rect = [&](const std::vector<Eigen::Vector3d>& loop, bool door) {
                HoleRect h{int(pi), 1e30f, -1e30f, 1e30f, -1e30f, door};
                for (const auto& p : loop) {
                    h.s0 = std::min(h.s0, float(horiz.dot(p)));
                    h.s1 = std::max(h.s1, float(horiz.dot(p)));
                    h.z0 = std::min(h.z0, float(p.z()));
                    h.z1 = std::max(h.z1, float(p.z()));
                }
                return h;
            };
            if (poly.semantic == scene::SemanticClass::door ||
                poly.semantic == scene::SemanticClass::window) {
                holes_[pi].push_back(rect(poly.outer, poly.semantic == scene::SemanticClass::door));
                continue;
            }
            for (std::size_t h = 0; h < poly.holes.size(); ++h) {
                const int fill = h < poly.hole_fill.size() ? poly.hole_fill[h] : -1;
                const bool door = fill < 0 || s.polygons[std::size_t(fill)].semantic ==
                                                  scene::SemanticClass::door;
                holes_[pi].push_back(rect(poly.holes[h], door));
            }
        }
    }

    /// One id per door (its opening, so that the faces of one door agree; a door polygon in no
    /// opening is its own door) and each door's look when glass: frame colour and a bar.
    void prepare_doors() {
        const scene::Scene& s = *scene_;
        door_id_.resize(s.polygons.size());
        for (std::size_t pi = 0; pi < s.polygons.size(); ++pi)
            door_id_[pi] = std::uint64_t(s.openings.size() + pi);
        for (std::size_t o = 0; o < s.openings.size(); ++o)
            for (int pi : s.openings[o].polygon_indices)
                if (pi >= 0 && std::size_t(pi) < s.polygons.size())
                    door_id_[std::size_t(pi)] = std::uint64_t(o);
    }

    /// Whether door polygon `polygon` is glass in this photo (PhotoOptions::glass_doors).
    bool glass_door(int polygon, const PhotoOptions& o) const {
        return o.glass_doors > 0.0f && polygon >= 0 &&
               hash01(o.seed, 0x91a55, door_id_[std::size_t(polygon)]) < o.glass_doors;
    }

    /// Whether point p of glass door `polygon` is its 7 cm frame or a 5 cm bar, not glass: a
    /// vertical bar in doors wider than 1.2 m (a pair of doors), and in half the doors a
    /// horizontal one 0.9 m above the floor.
    bool glass_door_frame(int polygon, const Eigen::Vector3f& p) const {
        bool door = false;
        const HoleRect* near = nullptr;
        if (hole_distance(polygon, p, door, near) > -0.07f || !near)
            return true;
        const float s = along_polygon(polygon, p), width = near->s1 - near->s0;
        const bool rail = hash01(door_id_[std::size_t(polygon)], 0x91a56) < 0.5f;
        return (width > 1.2f && std::abs(s - 0.5f * (near->s0 + near->s1)) < 0.025f) ||
               (rail && std::abs(p.z() - (near->z0 + 0.9f)) < 0.025f);
    }

    /// Whether a ray meeting triangle `tri` at q passes through glass: a window pane or the
    /// pane of a glass door, not their frames.
    bool through_glass(std::uint32_t tri, const Eigen::Vector3f& q, const PhotoOptions& o) const {
        const int polygon = polygon_of_triangle_[tri];
        if (surface_[tri] == Surface::window)
            return !window_frame(polygon, q);
        return surface_[tri] == Surface::door && glass_door(polygon, o) &&
               !glass_door_frame(polygon, q);
    }

    static Eigen::Vector3d wall_axis(const Eigen::Vector3d& normal) {
        const Eigen::Vector3d h = Eigen::Vector3d::UnitZ().cross(normal);
        return h.norm() > 1e-6 ? Eigen::Vector3d(h.normalized()) : Eigen::Vector3d::UnitX();
    }

    Camera camera_response(const PhotoOptions& o) const {
        Camera cam{Eigen::Vector3f::Ones(), 0.5f * o.noise_sigma_max};
        if (o.camera_variation) {
            const float ev = -0.8f + 1.6f * hash01(o.seed, 1);
            const float temp = -1.0f + 2.0f * hash01(o.seed, 2); // warm..cool
            const float tint = -1.0f + 2.0f * hash01(o.seed, 3);
            cam.gain = std::exp2(ev) * Eigen::Vector3f(1.0f + 0.12f * temp, 1.0f + 0.04f * tint,
                                                       1.0f - 0.12f * temp);
            cam.noise_sigma = o.noise_sigma_max * hash01(o.seed, 4);
        }
        return cam;
    }

    static void write_pixel(geometry::ImageU8& img, std::size_t i, const Eigen::Vector3f& rad,
                            const Camera& cam, std::uint64_t seed) {
        // Gaussian-ish noise: per channel the sum of two 10-bit uniforms from one 64-bit hash
        // (triangular distribution, σ-scaled).
        const std::uint64_t bits = mix64(seed ^ mix64(i + 0x5bd1e995u));
        for (int ch = 0; ch < 3; ++ch) {
            const auto u10 = [&](int k) { return float((bits >> (10 * k)) & 1023u) / 1024.0f; };
            const float u = u10(2 * ch) + u10(2 * ch + 1) - 1.0f;
            const float v = rad[ch] * cam.gain[ch];
            const std::uint8_t enc = detail::encode_display(v);
            img.pixels[3 * i + std::size_t(ch)] = std::uint8_t(
                std::clamp(float(enc) + 255.0f * cam.noise_sigma * 2.45f * u, 0.0f, 255.0f));
        }
    }

    /// The texture of every triangle: the room's wall/floor/ceiling material from the
    /// appearance sidecar, the home's door material, or a furniture colour.
    void prepare_textures() {
        const scene::Appearance& app = scene_->appearance;
        static const std::array<Eigen::Vector3f, 6> palette{
            Eigen::Vector3f(0.45f, 0.3f, 0.2f),   Eigen::Vector3f(0.62f, 0.6f, 0.56f),
            Eigen::Vector3f(0.25f, 0.28f, 0.35f), Eigen::Vector3f(0.7f, 0.62f, 0.5f),
            Eigen::Vector3f(0.35f, 0.42f, 0.3f),  Eigen::Vector3f(0.15f, 0.14f, 0.14f)};
        std::vector<scene::RoomAppearance> rooms;
        for (const auto& r : scene_->rooms)
            rooms.push_back(app.for_room(r.id));
        const scene::RoomAppearance fallback = app.for_room(-1);
        tex_.resize(surface_.size());
        tex_seed_.resize(surface_.size());
        for (std::size_t t = 0; t < surface_.size(); ++t) {
            const int room = room_of_triangle_[t];
            const scene::RoomAppearance& ra = room >= 0 ? rooms[std::size_t(room)] : fallback;
            tex_seed_[t] = std::uint64_t(room + 17) * 131u + std::uint64_t(surface_[t]);
            switch (surface_[t]) {
            case Surface::floor:
                tex_[t] = detail::texture_of(ra.floor);
                break;
            case Surface::ceiling:
                tex_[t] = detail::texture_of(ra.ceiling);
                break;
            case Surface::door:
                tex_[t] = detail::texture_of(app.door);
                break;
            case Surface::window:
                tex_[t] = detail::texture_of(app.window);
                break;
            case Surface::wall:
                tex_[t] = detail::texture_of(ra.wall);
                break;
            case Surface::furniture: {
                const int f = furniture_[t - base_triangles_];
                const Eigen::Vector3f c =
                    palette[std::size_t(hash01(std::uint64_t(f), 77) * 6) % 6];
                tex_[t] = {detail::Pattern::plaster, c, c, 0.2f};
                tex_seed_[t] = std::uint64_t(f) * 7919u;
                break;
            }
            }
        }
    }

    /// Albedo of triangle `tri` at p: its texture in surface coordinates (walls and doors:
    /// along the wall and z; floors, ceilings: x, y; furniture: the two axes across n).
    Eigen::Vector3f albedo(std::uint32_t tri, const Eigen::Vector3f& p,
                           const Eigen::Vector3f& n) const {
        const Surface surf = surface_[tri];
        const detail::Texture& tex = tex_[tri];
        const std::uint64_t seed = tex_seed_[tri];
        if (surf == Surface::floor || surf == Surface::ceiling)
            return detail::material_albedo(tex, p.x(), p.y(), seed);
        if (surf == Surface::furniture) {
            const float s = std::abs(n.x()) > 0.5f ? p.y() : p.x();
            const float t = std::abs(n.z()) > 0.5f ? p.y() : p.z();
            return detail::material_albedo(tex, s * 4, t * 4, seed);
        }
        const float s = wall_coordinate(n, p);
        if (surf == Surface::door)
            return detail::material_albedo(tex, p.z(), s, seed);
        return detail::material_albedo(tex, s, p.z(), seed);
    }

    /// Horizontal coordinate along a wall with normal n (metres).
    static float wall_coordinate(const Eigen::Vector3f& n, const Eigen::Vector3f& p) {
        return float(wall_axis(n.cast<double>()).dot(p.cast<double>()));
    }

    /// Horizontal coordinate of p along polygon `polygon` (metres): the axis its hole rectangles
    /// are recorded in (prepare_holes), whichever side the polygon is seen from.
    float along_polygon(int polygon, const Eigen::Vector3f& p) const {
        return float(
            wall_axis(scene_->polygons[std::size_t(polygon)].normal).dot(p.cast<double>()));
    }

    /// Distance (metres, in the wall plane) from p to the nearest door/window rectangle of the
    /// polygon, negative inside it; sets `door` for the nearest.
    float hole_distance(int polygon, const Eigen::Vector3f& p, bool& door,
                        const HoleRect*& nearest) const {
        float best = 1e30f;
        nearest = nullptr;
        if (polygon < 0)
            return best;
        const float s = along_polygon(polygon, p);
        for (const HoleRect& h : holes_[std::size_t(polygon)]) {
            const float ds = std::max(h.s0 - s, s - h.s1),
                        dz = std::max(h.z0 - p.z(), p.z() - h.z1);
            const float d = (ds > 0 || dz > 0) ? std::sqrt(std::max(ds, 0.0f) * std::max(ds, 0.0f) +
                                                           std::max(dz, 0.0f) * std::max(dz, 0.0f))
                                               : std::max(ds, dz);
            if (std::abs(d) < std::abs(best)) {
                best = d;
                door = h.door;
                nearest = &h;
            }
        }
        return best;
    }

    /// Whether point p of window polygon `polygon` is frame or mullion, not glass.
    bool window_frame(int polygon, const Eigen::Vector3f& p) const {
        bool door = false;
        const HoleRect* near = nullptr;
        bool frame = hole_distance(polygon, p, door, near) > -0.05f;
        if (near) {
            const float s = along_polygon(polygon, p);
            const float sm = 0.5f * (near->s0 + near->s1), zm = 0.5f * (near->z0 + near->z1);
            frame |= std::abs(s - sm) < 0.025f || std::abs(p.z() - zm) < 0.02f;
        }
        return frame;
    }

    /// Unit direction towards the sun for a camera in `room`: 15–55° above the horizon, within
    /// 70° of the outward direction of one of the room's windows (it shines in, as in a daylit
    /// photo), or from any side in a room without windows.
    Eigen::Vector3f sun_direction(std::uint64_t seed, std::size_t room) const {
        const float u = hash01(seed, 0x5a1);
        float azimuth = 2.0f * float(pi) * u;
        if (const auto& windows = windows_[room]; !windows.empty()) {
            const auto pick = std::min(windows.size() - 1,
                                       std::size_t(hash01(seed, 0x5a3) * float(windows.size())));
            const Eigen::Vector3f& inward = windows[pick].normal;
            azimuth =
                std::atan2(-inward.y(), -inward.x()) + float(deg_to_rad(70.0)) * (2.0f * u - 1.0f);
        }
        const float elevation = float(deg_to_rad(15.0 + 40.0 * hash01(seed, 0x5a2)));
        return {std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                std::sin(elevation)};
    }

    /// Whether the sun reaches p_off along `to_sun`: the ray leaves the model, crossing at most
    /// two panes of glass (windows or glass doors, not their frames) and nothing else.
    bool sunlit(const Eigen::Vector3f& p_off, const Eigen::Vector3f& to_sun,
                const PhotoOptions& o) const {
        Eigen::Vector3f from = p_off;
        for (int pane = 0; pane <= 2; ++pane) {
            const Hit h = home_bvh(o).intersect({from, to_sun, 0.0f, 1e30f});
            if (!h.valid())
                return true;
            const Eigen::Vector3f q = from + h.distance * to_sun;
            if (!through_glass(h.triangle, q, o))
                return false;
            from = q + 1e-3f * to_sun;
        }
        return false;
    }

    /// The whole home's BVH, with or without the furniture: what camera and sun rays meet.
    const Bvh& home_bvh(const PhotoOptions& o) const {
        return o.furnished ? furnished_->bvh : *empty_;
    }

    /// Unit normal of a triangle of the furnished mesh (either orientation).
    Eigen::Vector3f triangle_normal(std::uint32_t tri) const {
        const auto& t = furnished_->mesh.triangles[tri];
        const auto& pos = furnished_->mesh.positions;
        return (pos[t[1]] - pos[t[0]]).cross(pos[t[2]] - pos[t[0]]).normalized();
    }

    /// Linear radiance arriving along one camera ray (`depth`: glass doors it passed through).
    Eigen::Vector3f shade(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, const Hit& hit,
                          std::size_t pixel, const Eigen::Vector3f& to_sun, const PhotoOptions& o,
                          int depth = 0) const {
        if (!hit.valid())
            return detail::exterior_radiance(dir, 5);
        const std::uint32_t tri = hit.triangle;
        const Eigen::Vector3f p = origin + hit.distance * dir;
        Eigen::Vector3f n = triangle_normal(tri);
        if (n.dot(dir) > 0)
            n = -n;
        const Surface surf = surface_[tri];
        const int polygon = polygon_of_triangle_[tri];
        int room = room_of_triangle_[tri];
        if (room < 0) { // doors and windows belong to no room: light them from the camera side
            const Eigen::Vector3f q = p + 0.05f * n;
            room = scene::room_at(*scene_, q.x(), q.y());
        }
        Eigen::Vector3f alb = albedo(tri, p, n);
        // Skirting boards, door frames and window frames/mullions: not in the semantic model.
        bool door = false;
        const HoleRect* near = nullptr;
        if (surf == Surface::wall && room >= 0 && p.z() < floor_z_[std::size_t(room)] + 0.09f) {
            alb = Eigen::Vector3f(0.85f, 0.84f, 0.8f);
        } else if (surf == Surface::door && glass_door(polygon, o)) {
            if (!glass_door_frame(polygon, p)) { // glass: what lies behind, a little darker
                if (depth >= max_glass_depth)
                    return Eigen::Vector3f::Constant(0.05f);
                const Eigen::Vector3f q = p + 1e-3f * dir;
                const Hit behind = home_bvh(o).intersect({q, dir, 0.0f, 1e30f});
                return 0.85f * shade(q, dir, behind, pixel, to_sun, o, depth + 1) +
                       Eigen::Vector3f::Constant(0.02f);
            }
            alb = Eigen::Vector3f::Constant(
                hash01(door_id_[std::size_t(polygon)], 0x91a57) < 0.5f ? 0.06f : 0.9f);
        } else if (surf == Surface::wall || surf == Surface::door) {
            const float d = hole_distance(polygon, p, door, near);
            if ((surf == Surface::wall && d > 0 && d < 0.06f) ||
                (surf == Surface::door && d > -0.05f))
                alb = Eigen::Vector3f(0.9f, 0.88f, 0.84f) * (surf == Surface::door ? 0.92f : 1.0f);
            if (surf == Surface::door && near) { // a handle 0.12 m from one side, 1 m high
                const float s = along_polygon(polygon, p);
                const float hs = std::max(near->s0, near->s1) - 0.12f;
                if (std::abs(p.z() - (near->z0 + 1.0f)) < 0.025f && std::abs(s - hs) < 0.06f)
                    alb = Eigen::Vector3f(0.2f, 0.2f, 0.22f);
            }
        } else if (surf == Surface::window) {
            if (!window_frame(polygon, p)) // glass: the bright exterior, slightly tinted
                return detail::exterior_radiance(dir, 5) * 0.9f;
            alb = Eigen::Vector3f(0.92f, 0.92f, 0.9f);
        }
        // Ceiling lamp fixtures glow.
        if (surf == Surface::ceiling && room >= 0)
            for (const PointLight& l : lamps_[std::size_t(room)])
                if ((p.head<2>() - l.position.head<2>()).norm() < 0.18f)
                    return Eigen::Vector3f(6.0f, 5.6f, 5.0f) * l.power;
        const Eigen::Vector3f lin = detail::display_to_linear(alb);
        if (room < 0) // outside every room (e.g. a door seen from outside): ambient only
            return lin * 0.2f;
        const Bvh& bvh = o.furnished ? room_occluders_furnished_[std::size_t(room)]
                                     : room_occluders_empty_[std::size_t(room)];
        const Eigen::Vector3f p_off = p + 2e-3f * n;
        const std::uint64_t seed = o.seed * 0x9e37u + 1;
        Eigen::Vector3f light = Eigen::Vector3f::Zero();
        for (int k = 0; k < o.light_samples; ++k)
            light += incident_light(p_off, n, std::size_t(room), bvh, pixel,
                                    k == 0 ? seed : mix64(seed + std::uint64_t(k)), o);
        light /= float(o.light_samples);
        if (o.sun > 0.0f) {
            const float cosine = n.dot(to_sun);
            if (cosine > 0.0f && sunlit(p_off, to_sun, o))
                light += Eigen::Vector3f(1.0f, 0.96f, 0.88f) * (o.sun * cosine);
        }
        return lin.cwiseProduct(light);
    }

    /// One sample of the light arriving at p_off (normal n) in `room`: ambient with AO, one lamp
    /// and one window, each picked at random from `seed` and the pixel.
    Eigen::Vector3f incident_light(const Eigen::Vector3f& p_off, const Eigen::Vector3f& n,
                                   std::size_t room, const Bvh& bvh, std::size_t pixel,
                                   std::uint64_t seed, const PhotoOptions& o) const {
        Eigen::Vector3f light = Eigen::Vector3f::Zero();
        // Ambient (bounce light) with ambient occlusion.
        float ao = 1.0f;
        if (o.ao_rays > 0) {
            int blocked = 0;
            const Eigen::Vector3f a =
                std::abs(n.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY();
            const Eigen::Vector3f tx = n.cross(a).normalized(), ty = n.cross(tx);
            for (int k = 0; k < o.ao_rays; ++k) {
                const float u1 = hash01(seed, pixel, 10 + std::uint64_t(k));
                const float u2 = hash01(seed, pixel, 20 + std::uint64_t(k));
                const float rr = std::sqrt(u1), phi = 2.0f * float(pi) * u2;
                const Eigen::Vector3f d = rr * std::cos(phi) * tx + rr * std::sin(phi) * ty +
                                          std::sqrt(std::max(0.0f, 1 - u1)) * n;
                blocked += bvh.occluded({p_off, d, 0.0f, o.ao_radius_m});
            }
            ao = 1.0f - 0.45f * float(blocked) / float(o.ao_rays);
        }
        light +=
            (Eigen::Vector3f(0.2f, 0.2f, 0.21f) + Eigen::Vector3f::Constant(o.fill_light)) * ao;
        // One lamp and one window per pixel, picked at random and weighted by their count: two
        // shadow rays per pixel however many lights a room has.
        const auto pick = [&](std::size_t count, std::uint64_t salt) {
            return std::min(count - 1, std::size_t(hash01(seed, pixel, salt) * float(count)));
        };
        if (!lamps_[room].empty()) {
            const auto& lamps = lamps_[room];
            const float weight = float(lamps.size());
            const PointLight& l = lamps[pick(lamps.size(), 30)];
            {
                // Soft shadows: jitter the lamp over a 0.3 m square per pixel.
                const float j1 = hash01(seed, pixel, 31) - 0.5f;
                const float j2 = hash01(seed, pixel, 32) - 0.5f;
                const Eigen::Vector3f lp = l.position + Eigen::Vector3f(0.3f * j1, 0.3f * j2, 0);
                Eigen::Vector3f to = lp - p_off;
                const float dist = to.norm();
                to /= dist;
                const float cosine = n.dot(to);
                if (cosine > 0 && !bvh.occluded({p_off, to, 0.0f, dist - 0.05f}))
                    light += l.color * (weight * 1.6f * l.power * cosine / (0.6f + dist * dist));
            }
        }
        if (o.window_light > 0.0f && !windows_[room].empty()) {
            const auto& windows = windows_[room];
            const float weight = float(windows.size());
            const WindowLight& w = windows[pick(windows.size(), 40)];
            {
                const float u1 = hash01(seed, pixel, 41);
                const float u2 = hash01(seed, pixel, 42);
                const Eigen::Vector3f lp = w.corner + u1 * w.edge_s + u2 * w.edge_t;
                Eigen::Vector3f to = lp - p_off;
                const float dist = to.norm();
                to /= dist;
                const float cosine = n.dot(to), emit = -w.normal.dot(to);
                // The window itself is in the mesh: stop just before it.
                const float area = w.edge_s.norm() * w.edge_t.norm();
                if (cosine > 0 && emit > 0 && !bvh.occluded({p_off, to, 0.0f, dist - 0.05f}))
                    light += Eigen::Vector3f(1.0f, 1.0f, 1.05f) *
                             (o.window_light * weight * 1.5f * area * cosine * emit /
                              (0.3f + dist * dist));
            }
        }
        return light;
    }

    const scene::Scene* scene_;
    SceneRenderer semantic_;
    std::unique_ptr<MeshBvh> furnished_;
    std::unique_ptr<Bvh> empty_;
    std::size_t base_triangles_ = 0;
    std::vector<Surface> surface_;
    std::vector<int> furniture_;
    std::vector<std::int32_t> room_of_triangle_, polygon_of_triangle_;
    std::vector<std::vector<PointLight>> lamps_;
    std::vector<std::vector<WindowLight>> windows_;
    std::vector<float> floor_z_, ceiling_z_;
    std::vector<std::vector<HoleRect>> holes_;
    std::vector<std::uint64_t> door_id_; ///< per polygon: its door (prepare_doors)
    std::vector<Bvh> room_occluders_furnished_, room_occluders_empty_;
    std::vector<detail::Texture> tex_;
    std::vector<std::uint64_t> tex_seed_;
};

} // namespace spvloc::render
