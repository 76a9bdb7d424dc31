// SPDX-License-Identifier: Apache-2.0
/// @file Semantic, depth and normal images of a Scene: equirectangular panoramas from a position
/// and perspective views from a Pose, of one room (as the reference renders every reference
/// panorama) or of the whole home. Both go through render::cast_image.
///
/// Geometry follows reference section 9: semantics are cast against the clipped mesh (walls with
/// door/window holes, holes filled with their class), depth and normals against the unclipped
/// mesh (walls without holes).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/geometry/equirect.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/render/bvh.hpp>
#include <spvloc/render/raycaster.hpp>
#include <spvloc/scene/scene.hpp>
#include <spvloc/scene/triangulate.hpp>

namespace spvloc::render {

/// Which geometry a view sees.
enum class Extent {
    room, ///< only the room containing the camera (reference panoramas and query targets)
    home, ///< the whole home: rays go on through open doors into other rooms
};

/// Channels to render; semantics and depth/normals need one cast each.
struct Channels {
    bool semantic = true;
    bool depth = false;
    bool normal = false;
};

/// Per-pixel images, row-major (element row·width + col), row 0 at the top. Channels that were
/// not requested are empty.
struct GBuffer {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> semantic; ///< scene::SemanticClass ids; 0 where nothing is hit
    std::vector<float> depth_m;         ///< Euclidean range from the camera, 0 where nothing is hit
    std::vector<Eigen::Vector3f> normal; ///< unit world-frame normal facing the camera; 0 if no hit
};

/// Unit world rays of every pixel of a pinhole camera at `pose`, row-major.
[[nodiscard]] inline std::vector<Eigen::Vector3f>
perspective_rays(const geometry::Pose& pose, const geometry::PinholeCamera& camera) {
    std::vector<Eigen::Vector3f> rays(std::size_t(camera.width()) * std::size_t(camera.height()));
    for (int r = 0; r < camera.height(); ++r)
        for (int c = 0; c < camera.width(); ++c)
            rays[std::size_t(r) * std::size_t(camera.width()) + std::size_t(c)] =
                geometry::world_ray(pose, camera, {double(c), double(r)}).cast<float>();
    return rays;
}

/// A mesh with its BVH.
struct MeshBvh {
    scene::TriangleMesh mesh;
    Bvh bvh;
    explicit MeshBvh(scene::TriangleMesh m)
        : mesh(std::move(m)), bvh(mesh.positions, mesh.triangles) {}
};

/// Renders semantic/depth/normal images of one scene. Builds the clipped and unclipped meshes
/// of the home and of every room once; renders are const and thread-safe. The scene must
/// outlive the renderer.
class SceneRenderer {
  public:
    /// Triangulates the scene (scene::format_error on bad polygons) and builds the BVHs.
    explicit SceneRenderer(const scene::Scene& scene)
        : scene_(&scene), home_clipped_(scene::home_mesh(scene, scene::MeshKind::clipped)),
          home_unclipped_(scene::home_mesh(scene, scene::MeshKind::unclipped)) {
        for (int r = 0; r < int(scene.rooms.size()); ++r) {
            rooms_clipped_.emplace_back(scene::room_mesh(scene, r, scene::MeshKind::clipped));
            rooms_unclipped_.emplace_back(scene::room_mesh(scene, r, scene::MeshKind::unclipped));
        }
        bounds_ = scene::scene_bounds(scene);
    }

    [[nodiscard]] const scene::Scene& scene() const noexcept { return *scene_; }

    /// Index of the room containing the position (metres), or throws config_error naming the
    /// position when it lies outside every room's floor or outside the model's height range.
    [[nodiscard]] int room_of(const Eigen::Vector3d& position_m) const {
        const int room = scene::room_at(*scene_, position_m.x(), position_m.y());
        if (room < 0 || !position_m.allFinite() || position_m.z() < bounds_.min_m.z() ||
            position_m.z() > bounds_.max_m.z())
            throw config_error("render: position (" + std::to_string(position_m.x()) + ", " +
                               std::to_string(position_m.y()) + ", " +
                               std::to_string(position_m.z()) +
                               ") m lies outside every room of the scene");
        return room;
    }

    /// The clipped (semantic) or unclipped (depth/normal) geometry a camera in `room` sees.
    [[nodiscard]] const MeshBvh& geometry(Extent extent, int room, bool clipped) const {
        if (extent == Extent::home)
            return clipped ? home_clipped_ : home_unclipped_;
        SPVLOC_ASSERT(room >= 0 && std::size_t(room) < rooms_clipped_.size());
        return clipped ? rooms_clipped_[std::size_t(room)] : rooms_unclipped_[std::size_t(room)];
    }

    /// Equirectangular width×height panorama (world-axis aligned, DESIGN.md section 3) from a
    /// position inside a room. Throws config_error for a position outside the model or a
    /// non-positive size.
    [[nodiscard]] GBuffer panorama(const Eigen::Vector3d& position_m, int width = 256,
                                   int height = 128, Extent extent = Extent::room,
                                   Channels channels = {}) const {
        const geometry::EquirectRayTable table(width, height);
        return render(position_m, table.rays(), width, height, extent, channels);
    }

    /// Perspective view of a camera at `pose` (OpenCV axes) with intrinsics `camera`. Depth is
    /// the Euclidean range, not the z coordinate. Throws config_error for a camera outside the
    /// model.
    [[nodiscard]] GBuffer perspective(const geometry::Pose& pose,
                                      const geometry::PinholeCamera& camera,
                                      Extent extent = Extent::room, Channels channels = {}) const {
        return render(pose.position_m(), perspective_rays(pose, camera), camera.width(),
                      camera.height(), extent, channels);
    }

    /// Casts rays from a position with the room/extent rules above (directions row-major, unit
    /// length for metric depth).
    [[nodiscard]] GBuffer render(const Eigen::Vector3d& position_m,
                                 std::span<const Eigen::Vector3f> directions, int width, int height,
                                 Extent extent, Channels channels) const {
        const int room = room_of(position_m);
        GBuffer out;
        out.width = width;
        out.height = height;
        const std::size_t n = std::size_t(width) * std::size_t(height);
        std::vector<Hit> hits(n);
        const Eigen::Vector3f origin = position_m.cast<float>();
        if (channels.semantic) {
            const MeshBvh& g = geometry(extent, room, true);
            cast_image(g.bvh, origin, directions, width, height, hits);
            out.semantic.resize(n);
            for (std::size_t i = 0; i < n; ++i)
                out.semantic[i] =
                    hits[i].valid() ? std::uint8_t(g.mesh.semantic[hits[i].triangle]) : 0;
        }
        if (channels.depth || channels.normal) {
            const MeshBvh& g = geometry(extent, room, false);
            cast_image(g.bvh, origin, directions, width, height, hits);
            if (channels.depth) {
                out.depth_m.resize(n);
                for (std::size_t i = 0; i < n; ++i)
                    out.depth_m[i] = hits[i].valid() ? hits[i].distance : 0.0f;
            }
            if (channels.normal) {
                out.normal.assign(n, Eigen::Vector3f::Zero());
                for (std::size_t i = 0; i < n; ++i)
                    if (hits[i].valid())
                        out.normal[i] = facing_normal(g.mesh, hits[i].triangle, directions[i]);
            }
        }
        return out;
    }

  private:
    static Eigen::Vector3f facing_normal(const scene::TriangleMesh& mesh, std::uint32_t tri,
                                         const Eigen::Vector3f& dir) {
        const auto& t = mesh.triangles[tri];
        const Eigen::Vector3f& a = mesh.positions[t[0]];
        Eigen::Vector3f nrm = (mesh.positions[t[1]] - a).cross(mesh.positions[t[2]] - a);
        nrm.normalize();
        return nrm.dot(dir) > 0.0f ? Eigen::Vector3f(-nrm) : nrm;
    }

    const scene::Scene* scene_;
    MeshBvh home_clipped_, home_unclipped_;
    std::vector<MeshBvh> rooms_clipped_, rooms_unclipped_;
    scene::Bounds bounds_;
};

} // namespace spvloc::render
