// SPDX-License-Identifier: Apache-2.0
/// @file `spvloc info`: rooms, floor area, doors, windows, panoramas of a scene.
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include <spvloc/scene/s3d.hpp>
#include <spvloc/scene/triangulate.hpp>

#include "cli.hpp"

namespace {

const spvloc::cli::Registrar registrar{
    "info",
    {"info SCENE [--json]",
     "rooms, floor area, planes, doors/windows, panoramas and the room each lies in",
     {"json", "help"},
     [](const spvloc::cli::Args& args) {
         using namespace spvloc::scene;
         args.allow_only({"json", "help"});
         if (args.positional().size() != 1)
             throw spvloc::cli::usage_error("expected one SCENE (folder or annotation_3d.json)");
         const Scene scene = read_scene(args.positional()[0]);
         int doors = 0, windows = 0, passages = 0;
         for (const auto& o : scene.openings)
             (o.semantic == SemanticClass::window ? windows : doors)++;
         for (const auto& p : scene.polygons)
             for (int f : p.hole_fill)
                 passages += f < 0;
         double area = 0.0;
         nlohmann::json rooms = nlohmann::json::array();
         for (std::size_t r = 0; r < scene.rooms.size(); ++r) {
             const double a = room_floor_area_m2(scene, int(r));
             area += a;
             rooms.push_back({{"id", scene.rooms[r].id},
                              {"type", scene.rooms[r].type},
                              {"floor_area_m2", a},
                              {"planes", scene.rooms[r].polygon_indices.size()},
                              {"floor_vertices", scene.rooms[r].floor_xy.size()}});
         }
         // Which room each panorama lies in (by its floor outline; null: outside every room).
         nlohmann::json panoramas = nlohmann::json::array();
         for (const auto& p : scene.panoramas) {
             const int r = room_at(scene, p.position_m.x(), p.position_m.y());
             panoramas.push_back(
                 {{"id", p.id},
                  {"position_m", {p.position_m.x(), p.position_m.y(), p.position_m.z()}},
                  {"room",
                   r < 0 ? nlohmann::json() : nlohmann::json(scene.rooms[std::size_t(r)].id)}});
         }
         const std::size_t triangles = home_mesh(scene, MeshKind::clipped).triangles.size();
         const Bounds b = scene_bounds(scene);
         if (args.flag("json")) {
             nlohmann::json out{{"rooms", scene.rooms.size()},
                                {"floor_area_m2", area},
                                {"doors", doors},
                                {"windows", windows},
                                {"panoramas", scene.panoramas.size()},
                                {"planes", scene.polygons.size()},
                                {"triangles", triangles},
                                {"open_passages", passages / 2},
                                {"objects", scene.objects.size()},
                                {"room_list", rooms},
                                {"panorama_list", panoramas},
                                {"warnings", scene.warnings}};
             if (!b.empty())
                 out["bounds_m"] = {{b.min_m.x(), b.min_m.y(), b.min_m.z()},
                                    {b.max_m.x(), b.max_m.y(), b.max_m.z()}};
             std::printf("%s\n", out.dump(2).c_str());
             return 0;
         }
         std::printf("rooms: %zu\nfloor area: %.2f m2\nplanes: %zu\ntriangles: %zu\n"
                     "doors: %d\nwindows: %d\nopen passages: %d\npanoramas: %zu\nobjects: %zu\n",
                     scene.rooms.size(), area, scene.polygons.size(), triangles, doors, windows,
                     passages / 2, scene.panoramas.size(), scene.objects.size());
         for (const auto& room : rooms)
             std::printf("  room %d (%s): %.2f m2\n", room["id"].get<int>(),
                         room["type"].get<std::string>().c_str(),
                         room["floor_area_m2"].get<double>());
         for (const auto& p : panoramas)
             std::printf("  panorama %s at (%.2f, %.2f, %.2f) m: %s\n",
                         p["id"].get<std::string>().c_str(), p["position_m"][0].get<double>(),
                         p["position_m"][1].get<double>(), p["position_m"][2].get<double>(),
                         p["room"].is_null()
                             ? "outside every room"
                             : ("room " + std::to_string(p["room"].get<int>())).c_str());
         for (const auto& w : scene.warnings)
             std::fprintf(stderr, "warning: %s\n", w.c_str());
         return 0;
     },
     {{"--json", "print JSON (rooms, floor area, doors, windows, panoramas, ...)"}}}};

} // namespace
