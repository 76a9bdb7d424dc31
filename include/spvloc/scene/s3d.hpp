// SPDX-License-Identifier: Apache-2.0
/// @file Structured3D scene folders: annotation_3d.json, bbox_3d.json, appearance.json and
/// 2D_rendering/<id>/panorama/ read into a Scene and written back (millimetres in files).
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <spvloc/core/error.hpp>
#include <spvloc/core/file.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/scene/builder.hpp>
#include <spvloc/scene/scene.hpp>
#include <spvloc/scene/triangulate.hpp>

namespace spvloc::scene {

/// Largest distance (metres) of a junction from its plane before a polygon counts as
/// non-planar. Structured3D's own annotations stay well below it.
inline constexpr double planarity_tolerance_m = 0.05;

/// NYU-40 class id of a furniture category (Structured3D's bbox_3d.json `class`), 40 when unknown.
[[nodiscard]] inline int nyu40_class_id(const std::string& category) {
    static const std::map<std::string, int> ids{
        {"cabinet", 3},  {"bed", 4},         {"chair", 5},      {"sofa", 6},  {"table", 7},
        {"door", 8},     {"window", 9},      {"bookshelf", 10}, {"desk", 14}, {"shelves", 15},
        {"dresser", 17}, {"television", 25}, {"lamp", 35}};
    const auto it = ids.find(category);
    return it == ids.end() ? 40 : it->second;
}

/// Category name of an NYU-40 class id, "class_<id>" when it is not one of ours.
[[nodiscard]] inline std::string nyu40_category(int id) {
    for (const char* name : {"cabinet", "bed", "chair", "sofa", "table", "door", "window",
                             "bookshelf", "desk", "shelves", "dresser", "television", "lamp"})
        if (nyu40_class_id(name) == id)
            return name;
    return "class_" + std::to_string(id);
}

/// Reads and parses the JSON file at `path` (annotation_3d.json, zind_data.json, ...). Throws
/// io_error when it cannot be read and format_error naming it when it is not JSON.
[[nodiscard]] inline nlohmann::json read_json(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in)
        throw io_error(path.string() + ": cannot open file");
    try {
        return nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) { // parse_error, or out_of_range for 1e999
        std::string msg = e.what();
        std::replace(msg.begin(), msg.end(), '\n', ' ');
        throw format_error(path.string() + ": malformed JSON: " + msg);
    }
}

namespace detail {

using nlohmann::json;

/// Field access that names the file and the JSON path in every error.
class Reader {
  public:
    explicit Reader(std::string path) : path_(std::move(path)) {}

    [[noreturn]] void fail(const std::string& where, const std::string& what) const {
        throw format_error(path_ + ": field '" + where + "': " + what);
    }
    const json& get(const json& obj, const std::string& key, const std::string& where) const {
        if (!obj.is_object())
            fail(where, "expected an object");
        const auto it = obj.find(key);
        if (it == obj.end())
            fail(where + "." + key, "missing");
        return *it;
    }
    const json& array(const json& obj, const std::string& key, const std::string& where) const {
        const json& a = get(obj, key, where);
        if (!a.is_array())
            fail(where + "." + key, "expected an array");
        return a;
    }
    double number(const json& v, const std::string& where) const {
        if (!v.is_number())
            fail(where, "expected a number");
        const double d = v.get<double>();
        if (!std::isfinite(d))
            fail(where, "not finite");
        return d;
    }
    long integer(const json& v, const std::string& where) const {
        if (!v.is_number_integer() &&
            !(v.is_number() && v.get<double>() == std::floor(v.get<double>())))
            fail(where, "expected an integer");
        // A float beyond long's range would be undefined behaviour to convert.
        if (v.is_number_float() && !(std::fabs(v.get<double>()) < 9.2e18))
            fail(where, "integer out of range");
        return v.get<long>();
    }
    Eigen::Vector3d vec3(const json& v, const std::string& where) const {
        if (!v.is_array() || v.size() != 3)
            fail(where, "expected an array of 3 numbers");
        return {number(v[0], where + "[0]"), number(v[1], where + "[1]"),
                number(v[2], where + "[2]")};
    }
    std::string string(const json& v, const std::string& where) const {
        if (!v.is_string())
            fail(where, "expected a string");
        return v.get<std::string>();
    }
    [[nodiscard]] const std::string& path() const { return path_; }

  private:
    std::string path_;
};

inline std::string at(const std::string& name, std::size_t i) {
    return name + "[" + std::to_string(i) + "]";
}

inline SemanticClass plane_class(const Reader& r, const std::string& type,
                                 const std::string& where) {
    auto starts = [&](const char* p) { return type.rfind(p, 0) == 0; };
    if (starts("floor"))
        return SemanticClass::floor;
    if (starts("ceiling"))
        return SemanticClass::ceiling;
    if (starts("wall"))
        return SemanticClass::wall;
    if (starts("door"))
        return SemanticClass::door;
    if (starts("window"))
        return SemanticClass::window;
    r.fail(where, "unknown plane type '" + type + "'");
}

inline const char* class_name(SemanticClass c) {
    switch (c) {
    case SemanticClass::floor:
        return "floor";
    case SemanticClass::ceiling:
        return "ceiling";
    case SemanticClass::door:
        return "door";
    case SemanticClass::window:
        return "window";
    default:
        return "wall";
    }
}

/// Semantics types that are not rooms (reference section 9).
inline bool is_room_type(const std::string& type) {
    static const std::set<std::string> not_rooms{"outwall", "door", "window", "wall",
                                                 "bb",      "room", "column"};
    return !not_rooms.count(type);
}

inline json material_json(const Material& m) {
    return {{"kind", m.kind},
            {"albedo", {m.albedo.x(), m.albedo.y(), m.albedo.z()}},
            {"albedo_secondary",
             {m.albedo_secondary.x(), m.albedo_secondary.y(), m.albedo_secondary.z()}},
            {"pattern_scale_mm", double(m.pattern_scale_m) * 1000.0},
            {"roughness", m.roughness}};
}

inline Material material_from(const Reader& r, const json& j, const std::string& where) {
    Material m;
    m.kind = r.string(r.get(j, "kind", where), where + ".kind");
    m.albedo = r.vec3(r.get(j, "albedo", where), where + ".albedo").cast<float>();
    m.albedo_secondary =
        r.vec3(r.get(j, "albedo_secondary", where), where + ".albedo_secondary").cast<float>();
    m.pattern_scale_m =
        float(r.number(r.get(j, "pattern_scale_mm", where), where + ".pattern_scale_mm") / 1000.0);
    m.roughness = float(r.number(r.get(j, "roughness", where), where + ".roughness"));
    return m;
}

} // namespace detail

/// Parses a Structured3D annotation_3d.json document (mm) into polygons, rooms and openings
/// (metres), as reference section 9 describes: each plane's lines are chained into closed
/// loops, the largest loop is the boundary and the others are holes, filled by the door/window
/// plane sharing a junction with them (open passages share none). Every error is a
/// format_error naming `path` and the field.
[[nodiscard]] inline Scene parse_annotation(const nlohmann::json& doc, const std::string& path) {
    using namespace detail;
    const Reader r(path);
    if (!doc.is_object() || !doc.contains("junctions") || !doc.contains("planes"))
        throw format_error(path +
                           ": not a Structured3D annotation (needs fields 'junctions', "
                           "'planes', 'semantics', 'planeLineMatrix', 'lineJunctionMatrix')");
    const json& junctions = r.array(doc, "junctions", "");
    const json& planes = r.array(doc, "planes", "");
    const json& semantics = r.array(doc, "semantics", "");
    const json& plm = r.array(doc, "planeLineMatrix", "");
    const json& ljm = r.array(doc, "lineJunctionMatrix", "");

    std::vector<Eigen::Vector3d> points;
    for (std::size_t i = 0; i < junctions.size(); ++i)
        points.push_back(r.vec3(r.get(junctions[i], "coordinate", at("junctions", i)),
                                at("junctions", i) + ".coordinate") *
                         1e-3);
    std::vector<std::array<int, 2>> lines;
    for (std::size_t l = 0; l < ljm.size(); ++l) {
        const std::string where = at("lineJunctionMatrix", l);
        if (!ljm[l].is_array() || ljm[l].size() != points.size())
            r.fail(where, "expected a row of " + std::to_string(points.size()) +
                              " entries (one per junction)");
        std::vector<int> ends;
        for (std::size_t j = 0; j < ljm[l].size(); ++j)
            if (r.number(ljm[l][j], at(where, j)) != 0)
                ends.push_back(int(j));
        if (ends.size() != 2)
            r.fail(where, "line has " + std::to_string(ends.size()) + " junctions, expected 2");
        lines.push_back({ends[0], ends[1]});
    }
    if (plm.size() != planes.size())
        r.fail("planeLineMatrix", "has " + std::to_string(plm.size()) + " rows, expected " +
                                      std::to_string(planes.size()) + " (one per plane)");

    Scene scene;
    std::vector<std::vector<std::vector<int>>> plane_loops(planes.size());
    for (std::size_t p = 0; p < planes.size(); ++p) {
        const std::string where = at("planes", p);
        Polygon poly;
        poly.plane_id = int(p);
        poly.semantic = plane_class(r, r.string(r.get(planes[p], "type", where), where + ".type"),
                                    where + ".type");
        const bool corrected = planes[p].is_object() && planes[p].contains("corrected_normal");
        const std::string nkey = corrected ? "corrected_normal" : "normal";
        poly.normal = r.vec3(r.get(planes[p], nkey, where), where + "." + nkey);
        if (poly.normal.norm() < 1e-9)
            r.fail(where + "." + nkey, "zero normal");
        poly.offset_m = r.number(r.get(planes[p], "offset", where), where + ".offset") * 1e-3;

        const std::string row_where = at("planeLineMatrix", p);
        if (!plm[p].is_array() || plm[p].size() != lines.size())
            r.fail(row_where,
                   "expected a row of " + std::to_string(lines.size()) + " entries (one per line)");
        std::vector<int> my_lines;
        for (std::size_t l = 0; l < plm[p].size(); ++l)
            if (r.number(plm[p][l], at(row_where, l)) != 0)
                my_lines.push_back(int(l));
        // Chain lines into closed loops (reference convert_lines_to_vertices).
        std::multimap<int, int> by_junction;
        for (int l : my_lines) {
            by_junction.emplace(lines[std::size_t(l)][0], l);
            by_junction.emplace(lines[std::size_t(l)][1], l);
        }
        for (const auto& [j, l] : by_junction)
            if (by_junction.count(j) % 2 != 0)
                r.fail(row_where, "lines of plane " + std::to_string(p) +
                                      " do not form closed loops (junction " + std::to_string(j) +
                                      " ends " + std::to_string(by_junction.count(j)) +
                                      " of them)");
        std::set<int> used;
        for (int first : my_lines) {
            if (used.count(first))
                continue;
            std::vector<int> loop;
            int line = first, junction = lines[std::size_t(first)][0];
            while (!used.count(line)) {
                used.insert(line);
                loop.push_back(junction);
                const auto& ends = lines[std::size_t(line)];
                junction = ends[0] == junction ? ends[1] : ends[0];
                const auto range = by_junction.equal_range(junction);
                for (auto it = range.first; it != range.second; ++it)
                    if (!used.count(it->second)) {
                        line = it->second;
                        break;
                    }
            }
            plane_loops[p].push_back(loop);
        }
        for (const auto& loop : plane_loops[p])
            for (int j : loop) {
                const double d = std::abs(poly.normal.dot(points[std::size_t(j)]) + poly.offset_m) /
                                 poly.normal.norm();
                if (d > planarity_tolerance_m)
                    r.fail(where, "polygon is not planar: junction " + std::to_string(j) + " is " +
                                      std::to_string(d) + " m off the plane");
            }
        scene.polygons.push_back(std::move(poly));
    }

    std::set<std::string> seen_ids;
    for (std::size_t s = 0; s < semantics.size(); ++s) {
        const std::string where = at("semantics", s);
        const std::string type = r.string(r.get(semantics[s], "type", where), where + ".type");
        const int id = int(r.integer(r.get(semantics[s], "ID", where), where + ".ID"));
        const json& ids = r.array(semantics[s], "planeID", where);
        std::vector<int> indices;
        for (std::size_t k = 0; k < ids.size(); ++k) {
            const long pi = r.integer(ids[k], at(where + ".planeID", k));
            if (pi < 0 || std::size_t(pi) >= planes.size())
                r.fail(at(where + ".planeID", k), "plane index " + std::to_string(pi) +
                                                      " out of range (" +
                                                      std::to_string(planes.size()) + " planes)");
            indices.push_back(int(pi));
        }
        if (type == "door" || type == "window") {
            const SemanticClass c = type == "door" ? SemanticClass::door : SemanticClass::window;
            for (int pi : indices)
                scene.polygons[std::size_t(pi)].semantic = c;
            scene.openings.push_back({id, c, indices});
        } else if (is_room_type(type)) {
            Room room;
            room.id = id;
            room.type = type;
            room.polygon_indices = indices;
            scene.rooms.push_back(std::move(room));
        }
    }

    // Loops to polygons: boundary = largest loop, holes filled by door/window planes.
    std::map<int, int> opening_plane_of_junction;
    for (std::size_t p = 0; p < planes.size(); ++p) {
        const SemanticClass c = scene.polygons[p].semantic;
        if (c == SemanticClass::door || c == SemanticClass::window)
            for (const auto& loop : plane_loops[p])
                for (int j : loop)
                    opening_plane_of_junction.emplace(j, int(p));
    }
    for (std::size_t p = 0; p < planes.size(); ++p) {
        Polygon& poly = scene.polygons[p];
        auto& loops = plane_loops[p];
        auto to_points = [&](const std::vector<int>& loop) {
            std::vector<Eigen::Vector3d> pts;
            for (int j : loop)
                pts.push_back(points[std::size_t(j)]);
            return pts;
        };
        std::vector<double> areas;
        for (const auto& loop : loops)
            areas.push_back(loop_area_m2(to_points(loop)));
        if (loops.empty()) {
            scene.warnings.push_back(path + ": plane " + std::to_string(p) +
                                     " has no lines; skipped");
            continue;
        }
        const std::size_t outer =
            std::size_t(std::max_element(areas.begin(), areas.end()) - areas.begin());
        if (areas[outer] <= 1e-9)
            r.fail(at("planes", p), "degenerate polygon (zero area)");
        poly.outer = to_points(loops[outer]);
        for (std::size_t k = 0; k < loops.size(); ++k) {
            if (k == outer)
                continue;
            int fill = -1;
            if (poly.semantic == SemanticClass::wall)
                for (int j : loops[k])
                    if (const auto it = opening_plane_of_junction.find(j);
                        it != opening_plane_of_junction.end() && it->second != int(p)) {
                        fill = it->second;
                        break;
                    }
            poly.holes.push_back(to_points(loops[k]));
            poly.hole_fill.push_back(fill);
        }
        canonicalize(poly);
        try {
            (void)triangulate_planar(poly.outer, poly.holes, poly.normal, poly.offset_m,
                                     "plane " + std::to_string(p));
        } catch (const format_error& e) {
            throw format_error(path + ": field 'planes[" + std::to_string(p) + "]': " + e.what());
        }
    }
    for (auto& room : scene.rooms)
        for (int pi : room.polygon_indices)
            if (scene.polygons[std::size_t(pi)].semantic == SemanticClass::floor &&
                !scene.polygons[std::size_t(pi)].outer.empty()) {
                room.floor_xy = loop_xy(scene.polygons[std::size_t(pi)].outer);
                break;
            }
    return scene;
}

/// Reads an annotation_3d.json file (see parse_annotation).
[[nodiscard]] inline Scene read_annotation(const std::filesystem::path& path) {
    return parse_annotation(read_json(path), path.string());
}

/// The annotation_3d.json document of a scene (mm): junctions deduplicated by exact position,
/// lines by junction pair, planes in polygon order; door/window planes get plane type
/// "door"/"window" so that they keep their class without a semantics entry.
[[nodiscard]] inline nlohmann::json annotation_json(const Scene& scene) {
    using nlohmann::json;
    std::map<std::tuple<double, double, double>, int> junction_index;
    std::vector<Eigen::Vector3d> junctions;
    auto junction = [&](const Eigen::Vector3d& p) {
        const auto key = std::make_tuple(p.x(), p.y(), p.z());
        const auto [it, inserted] = junction_index.emplace(key, int(junctions.size()));
        if (inserted)
            junctions.push_back(p);
        return it->second;
    };
    std::map<std::pair<int, int>, int> line_index;
    std::vector<std::pair<int, int>> lines;
    std::vector<std::vector<int>> plane_lines(scene.polygons.size());
    for (std::size_t p = 0; p < scene.polygons.size(); ++p) {
        const Polygon& poly = scene.polygons[p];
        auto add_loop = [&](const std::vector<Eigen::Vector3d>& loop) {
            for (std::size_t k = 0; k < loop.size(); ++k) {
                const int a = junction(loop[k]), b = junction(loop[(k + 1) % loop.size()]);
                const auto key = std::minmax(a, b);
                const auto [it, inserted] = line_index.emplace(key, int(lines.size()));
                if (inserted)
                    lines.push_back(key);
                plane_lines[p].push_back(it->second);
            }
        };
        if (!poly.outer.empty())
            add_loop(poly.outer);
        for (const auto& h : poly.holes)
            add_loop(h);
    }
    json doc;
    json& js = doc["junctions"] = json::array();
    for (std::size_t j = 0; j < junctions.size(); ++j)
        js.push_back(
            {{"ID", j},
             {"coordinate",
              {m_to_mm(junctions[j].x()), m_to_mm(junctions[j].y()), m_to_mm(junctions[j].z())}}});
    json& ls = doc["lines"] = json::array();
    for (std::size_t l = 0; l < lines.size(); ++l) {
        const Eigen::Vector3d a = junctions[std::size_t(lines[l].first)] * 1e3;
        const Eigen::Vector3d d = junctions[std::size_t(lines[l].second)] * 1e3 - a;
        ls.push_back(
            {{"ID", l}, {"point", {a.x(), a.y(), a.z()}}, {"direction", {d.x(), d.y(), d.z()}}});
    }
    json& ps = doc["planes"] = json::array();
    for (std::size_t p = 0; p < scene.polygons.size(); ++p) {
        const Polygon& poly = scene.polygons[p];
        ps.push_back({{"ID", p},
                      {"type", detail::class_name(poly.semantic)},
                      {"normal", {poly.normal.x(), poly.normal.y(), poly.normal.z()}},
                      {"offset", m_to_mm(poly.offset_m)}});
    }
    json& ss = doc["semantics"] = json::array();
    for (const auto& room : scene.rooms)
        ss.push_back({{"ID", room.id}, {"type", room.type}, {"planeID", room.polygon_indices}});
    for (const auto& o : scene.openings)
        ss.push_back({{"ID", o.id},
                      {"type", o.semantic == SemanticClass::window ? "window" : "door"},
                      {"planeID", o.polygon_indices}});
    json plm = json::array();
    for (std::size_t p = 0; p < scene.polygons.size(); ++p) {
        std::vector<int> row(lines.size(), 0);
        for (int l : plane_lines[p])
            row[std::size_t(l)] = 1;
        plm.push_back(row);
    }
    doc["planeLineMatrix"] = std::move(plm);
    json ljm = json::array();
    for (const auto& [a, b] : lines) {
        std::vector<int> row(junctions.size(), 0);
        row[std::size_t(a)] = row[std::size_t(b)] = 1;
        ljm.push_back(row);
    }
    doc["lineJunctionMatrix"] = std::move(ljm);
    return doc;
}

/// Writes annotation_3d.json.
inline void write_annotation(const Scene& scene, const std::filesystem::path& path) {
    write_file_atomic(path, annotation_json(scene).dump());
}

/// bbox_3d.json of the scene's furniture (Structured3D layout, mm; adds our `category`).
[[nodiscard]] inline nlohmann::json objects_json(const Scene& scene) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& o : scene.objects) {
        nlohmann::json basis = nlohmann::json::array();
        for (int r = 0; r < 3; ++r)
            basis.push_back({o.basis(r, 0), o.basis(r, 1), o.basis(r, 2)});
        out.push_back(
            {{"ID", o.id},
             {"class", nyu40_class_id(o.category)},
             {"category", o.category},
             {"basis", basis},
             {"coeffs",
              {m_to_mm(o.half_size_m.x()), m_to_mm(o.half_size_m.y()), m_to_mm(o.half_size_m.z())}},
             {"centroid",
              {m_to_mm(o.centroid_m.x()), m_to_mm(o.centroid_m.y()), m_to_mm(o.centroid_m.z())}}});
    }
    return out;
}

/// Parses bbox_3d.json.
[[nodiscard]] inline std::vector<ObjectBox> parse_objects(const nlohmann::json& doc,
                                                          const std::string& path) {
    using namespace detail;
    const Reader r(path);
    if (!doc.is_array())
        r.fail("", "expected an array of boxes");
    std::vector<ObjectBox> out;
    for (std::size_t i = 0; i < doc.size(); ++i) {
        const std::string where = at("", i);
        ObjectBox b;
        b.id = int(r.integer(r.get(doc[i], "ID", where), where + ".ID"));
        b.category =
            doc[i].contains("category")
                ? r.string(doc[i]["category"], where + ".category")
                : nyu40_category(int(r.integer(r.get(doc[i], "class", where), where + ".class")));
        const json& basis = r.get(doc[i], "basis", where);
        if (!basis.is_array() || basis.size() != 3)
            r.fail(where + ".basis", "expected 3 rows");
        for (int k = 0; k < 3; ++k)
            b.basis.row(k) =
                r.vec3(basis[std::size_t(k)], at(where + ".basis", std::size_t(k))).transpose();
        b.half_size_m = r.vec3(r.get(doc[i], "coeffs", where), where + ".coeffs") * 1e-3;
        b.centroid_m = r.vec3(r.get(doc[i], "centroid", where), where + ".centroid") * 1e-3;
        out.push_back(b);
    }
    return out;
}

/// appearance.json of the scene (materials, lights in mm).
[[nodiscard]] inline nlohmann::json appearance_json(const Appearance& a) {
    using detail::material_json;
    nlohmann::json doc;
    doc["version"] = 1;
    doc["defaults"] = {{"wall", material_json(a.wall_default)},
                       {"floor", material_json(a.floor_default)},
                       {"ceiling", material_json(a.ceiling_default)},
                       {"door", material_json(a.door)},
                       {"window", material_json(a.window)}};
    doc["rooms"] = nlohmann::json::array();
    for (const auto& r : a.rooms)
        doc["rooms"].push_back({{"room_id", r.room_id},
                                {"wall", material_json(r.wall)},
                                {"floor", material_json(r.floor)},
                                {"ceiling", material_json(r.ceiling)}});
    doc["lights"] = nlohmann::json::array();
    for (const auto& l : a.lights)
        doc["lights"].push_back(
            {{"position",
              {m_to_mm(l.position_m.x()), m_to_mm(l.position_m.y()), m_to_mm(l.position_m.z())}},
             {"color", {l.color.x(), l.color.y(), l.color.z()}},
             {"intensity", l.intensity},
             {"room", l.room}});
    return doc;
}

/// Parses appearance.json.
[[nodiscard]] inline Appearance parse_appearance(const nlohmann::json& doc,
                                                 const std::string& path) {
    using namespace detail;
    const Reader r(path);
    Appearance a;
    a.present = true;
    const json& d = r.get(doc, "defaults", "");
    a.wall_default = material_from(r, r.get(d, "wall", "defaults"), "defaults.wall");
    a.floor_default = material_from(r, r.get(d, "floor", "defaults"), "defaults.floor");
    a.ceiling_default = material_from(r, r.get(d, "ceiling", "defaults"), "defaults.ceiling");
    a.door = material_from(r, r.get(d, "door", "defaults"), "defaults.door");
    a.window = material_from(r, r.get(d, "window", "defaults"), "defaults.window");
    const json& rooms = r.array(doc, "rooms", "");
    for (std::size_t i = 0; i < rooms.size(); ++i) {
        const std::string where = at("rooms", i);
        RoomAppearance ra;
        ra.room_id = int(r.integer(r.get(rooms[i], "room_id", where), where + ".room_id"));
        ra.wall = material_from(r, r.get(rooms[i], "wall", where), where + ".wall");
        ra.floor = material_from(r, r.get(rooms[i], "floor", where), where + ".floor");
        ra.ceiling = material_from(r, r.get(rooms[i], "ceiling", where), where + ".ceiling");
        a.rooms.push_back(ra);
    }
    const json& lights = r.array(doc, "lights", "");
    for (std::size_t i = 0; i < lights.size(); ++i) {
        const std::string where = at("lights", i);
        Light l;
        l.position_m = r.vec3(r.get(lights[i], "position", where), where + ".position") * 1e-3;
        l.color = r.vec3(r.get(lights[i], "color", where), where + ".color").cast<float>();
        l.intensity = float(r.number(r.get(lights[i], "intensity", where), where + ".intensity"));
        l.room = int(r.integer(r.get(lights[i], "room", where), where + ".room"));
        a.lights.push_back(l);
    }
    return a;
}

/// The files a scene location is read from: its annotation_3d.json (the location itself when
/// it is a file) and, for a folder, its optional bbox_3d.json and appearance.json (empty paths
/// for a file).
struct SceneFiles {
    std::filesystem::path annotation, objects, appearance;
};

[[nodiscard]] inline SceneFiles scene_files(const std::filesystem::path& location) {
    std::error_code ec;
    if (!std::filesystem::is_directory(location, ec))
        return {location, {}, {}};
    return {location / "annotation_3d.json", location / "bbox_3d.json",
            location / "appearance.json"};
}

/// The folder of a scene folder that holds one folder per panorama (its id).
inline constexpr std::string_view renderings_folder = "2D_rendering";

/// The panorama folder of `pano` in a scene folder: <folder>/2D_rendering/<id>/panorama.
[[nodiscard]] inline std::filesystem::path panorama_dir(const std::filesystem::path& folder,
                                                        const Panorama& pano) {
    return folder / renderings_folder / pano.id / "panorama";
}

/// Its RGB panorama: <panorama_dir>/full|empty/rgb_rawlight.<ext> (furnished or empty).
[[nodiscard]] inline std::filesystem::path panorama_rgb_path(const std::filesystem::path& folder,
                                                             const Panorama& pano, bool furnished,
                                                             std::string_view ext = "png") {
    return panorama_dir(folder, pano) / (furnished ? "full" : "empty") /
           ("rgb_rawlight." + std::string(ext));
}

/// Reads a scene: a Structured3D folder (annotation_3d.json, optional bbox_3d.json,
/// appearance.json and 2D_rendering/<id>/panorama/{camera_xyz.txt, full|empty/rgb_rawlight.*})
/// or an annotation_3d.json file directly. Panoramas are sorted by id (numerically when all
/// ids are numbers).
[[nodiscard]] inline Scene read_scene(const std::filesystem::path& location) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::exists(location, ec))
        throw io_error(location.string() + ": no such file or folder");
    if (!fs::is_directory(location, ec))
        return read_annotation(location);
    const SceneFiles files = scene_files(location);
    if (!fs::exists(files.annotation, ec))
        throw io_error(location.string() +
                       ": not a Structured3D scene folder (no annotation_3d.json)");
    Scene scene = read_annotation(files.annotation);
    if (fs::exists(files.objects, ec))
        scene.objects = parse_objects(read_json(files.objects), files.objects.string());
    if (fs::exists(files.appearance, ec))
        scene.appearance = parse_appearance(read_json(files.appearance), files.appearance.string());
    const fs::path renders = location / renderings_folder;
    if (fs::is_directory(renders, ec)) {
        for (const auto& entry : fs::directory_iterator(renders)) {
            Panorama pano;
            pano.id = entry.path().filename().string();
            const fs::path xyz = panorama_dir(location, pano) / "camera_xyz.txt";
            if (!fs::exists(xyz, ec))
                continue;
            std::ifstream in(xyz);
            double v[3];
            if (!(in >> v[0] >> v[1] >> v[2]) || !std::isfinite(v[0] + v[1] + v[2]))
                throw format_error(xyz.string() + ": expected three numbers x y z (mm)");
            pano.position_m = Eigen::Vector3d(v[0], v[1], v[2]) * 1e-3;
            for (const char* ext : {"png", "jpg"}) {
                const fs::path full = panorama_rgb_path(location, pano, true, ext);
                const fs::path empty = panorama_rgb_path(location, pano, false, ext);
                if (pano.rgb_path_full.empty() && fs::exists(full, ec))
                    pano.rgb_path_full = full.string();
                if (pano.rgb_path_empty.empty() && fs::exists(empty, ec))
                    pano.rgb_path_empty = empty.string();
            }
            scene.panoramas.push_back(pano);
        }
        const bool numeric =
            std::all_of(scene.panoramas.begin(), scene.panoramas.end(), [](const auto& p) {
                return !p.id.empty() && p.id.size() < 18 &&
                       std::all_of(p.id.begin(), p.id.end(),
                                   [](char c) { return c >= '0' && c <= '9'; });
            });
        std::sort(scene.panoramas.begin(), scene.panoramas.end(),
                  [&](const auto& a, const auto& b) {
                      return numeric ? std::stoll(a.id) < std::stoll(b.id) : a.id < b.id;
                  });
    }
    return scene;
}

/// Writes a scene folder in Structured3D layout: annotation_3d.json, bbox_3d.json (when there
/// is furniture), appearance.json (when present) and each panorama's camera_xyz.txt (mm).
/// RGB panoramas are not written here (data::write_generated_home renders them).
inline void write_scene(const Scene& scene, const std::filesystem::path& folder) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(folder, ec);
    if (ec)
        throw io_error(folder.string() + ": cannot create folder: " + ec.message());
    write_annotation(scene, folder / "annotation_3d.json");
    if (!scene.objects.empty())
        write_file_atomic(folder / "bbox_3d.json", objects_json(scene).dump());
    if (scene.appearance.present)
        write_file_atomic(folder / "appearance.json", appearance_json(scene.appearance).dump(1));
    for (const auto& pano : scene.panoramas) {
        const fs::path dir = panorama_dir(folder, pano);
        fs::create_directories(dir, ec);
        if (ec)
            throw io_error(dir.string() + ": cannot create folder: " + ec.message());
        std::ostringstream text;
        text.precision(17);
        text << m_to_mm(pano.position_m.x()) << ' ' << m_to_mm(pano.position_m.y()) << ' '
             << m_to_mm(pano.position_m.z()) << '\n';
        write_file_atomic(dir / "camera_xyz.txt", text.str());
    }
}

} // namespace spvloc::scene
