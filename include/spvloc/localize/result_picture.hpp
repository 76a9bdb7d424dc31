// SPDX-License-Identifier: Apache-2.0
/// @file One picture of a localization result: the query photo; the model's semantics rendered
/// at the estimated pose blended over it; the chosen reference panorama with the predicted
/// viewport box (drawn twice when it crosses the seam) and mask; and a floor plan with rooms
/// and their names, doors, windows, open passages (gaps in the walls), every reference position
/// coloured by its score, the estimate with its viewing direction, the other candidates
/// numbered in ranking order, the ground truth when known, a scale bar, and the legend below it.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/geometry/metrics.hpp>
#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/localize/confidence.hpp>
#include <spvloc/localize/grid.hpp>
#include <spvloc/localize/localizer.hpp>
#include <spvloc/localize/reference_set.hpp>
#include <spvloc/render/colorize.hpp>
#include <spvloc/render/scene_renderer.hpp>

namespace spvloc::localize {

using Rgb = std::array<std::uint8_t, 3>;

/// An RGB canvas with the few drawing primitives the result picture needs.
class Canvas {
  public:
    Canvas(int width, int height, Rgb background)
        : img_{width, height, 3, std::vector<std::uint8_t>(std::size_t(width) * height * 3)} {
        for (std::size_t i = 0; i < img_.pixels.size(); i += 3)
            std::copy(background.begin(), background.end(),
                      img_.pixels.begin() + std::ptrdiff_t(i));
    }

    [[nodiscard]] const geometry::ImageU8& image() const noexcept { return img_; }
    [[nodiscard]] int width() const noexcept { return img_.width; }
    [[nodiscard]] int height() const noexcept { return img_.height; }

    /// Blends colour c into pixel (x, y) with opacity alpha; outside pixels are ignored.
    void blend(int x, int y, Rgb c, float alpha = 1.0f) {
        if (x < 0 || y < 0 || x >= img_.width || y >= img_.height)
            return;
        std::uint8_t* p = img_.pixels.data() + (std::size_t(y) * img_.width + std::size_t(x)) * 3;
        for (int k = 0; k < 3; ++k)
            p[k] = std::uint8_t(std::lround(p[k] * (1.0f - alpha) + c[std::size_t(k)] * alpha));
    }

    /// Copies an RGB or grey image scaled (bilinear) into the rectangle at (x0, y0), w × h.
    void blit(const geometry::ImageU8& src, int x0, int y0, int w, int h, float alpha = 1.0f) {
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const double sx = (x + 0.5) * src.width / w - 0.5,
                             sy = (y + 0.5) * src.height / h - 0.5;
                const int ix = std::clamp(int(std::floor(sx)), 0, src.width - 1);
                const int iy = std::clamp(int(std::floor(sy)), 0, src.height - 1);
                const int jx = std::min(ix + 1, src.width - 1),
                          jy = std::min(iy + 1, src.height - 1);
                const double fx = std::clamp(sx - ix, 0.0, 1.0), fy = std::clamp(sy - iy, 0.0, 1.0);
                Rgb c{};
                for (int k = 0; k < 3; ++k) {
                    const int ch = std::min(k, src.channels - 1);
                    const double v =
                        (1 - fy) * ((1 - fx) * src.at(ix, iy, ch) + fx * src.at(jx, iy, ch)) +
                        fy * ((1 - fx) * src.at(ix, jy, ch) + fx * src.at(jx, jy, ch));
                    c[std::size_t(k)] = std::uint8_t(std::lround(v));
                }
                blend(x0 + x, y0 + y, c, alpha);
            }
    }

    /// A filled disc of radius r (pixels).
    void disc(double cx, double cy, double r, Rgb c, float alpha = 1.0f) {
        for (int y = int(std::floor(cy - r)); y <= int(std::ceil(cy + r)); ++y)
            for (int x = int(std::floor(cx - r)); x <= int(std::ceil(cx + r)); ++x)
                if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r)
                    blend(x, y, c, alpha);
    }

    /// A line of the given width (pixels), drawn as discs along it.
    void line(double x0, double y0, double x1, double y1, Rgb c, double width = 1.0) {
        const double len = std::hypot(x1 - x0, y1 - y0);
        const int steps = std::max(1, int(std::ceil(len * 2)));
        for (int i = 0; i <= steps; ++i) {
            const double t = double(i) / steps;
            disc(x0 + t * (x1 - x0), y0 + t * (y1 - y0), 0.5 * width, c);
        }
    }

    /// An axis-aligned rectangle outline (inclusive corners).
    void rect(double x0, double y0, double x1, double y1, Rgb c, double width = 2.0) {
        line(x0, y0, x1, y0, c, width);
        line(x1, y0, x1, y1, c, width);
        line(x1, y1, x0, y1, c, width);
        line(x0, y1, x0, y0, c, width);
    }

    /// Text in a 5×7 pixel font scaled by `scale`; lower case is drawn as upper case and
    /// characters outside the font as spaces. Returns the x after the text.
    int text(int x, int y, const std::string& s, Rgb c, int scale = 2) {
        for (char ch : s) {
            const auto& g = glyph(ch);
            for (int col = 0; col < 5; ++col)
                for (int row = 0; row < 7; ++row)
                    if (g[std::size_t(col)] >> row & 1)
                        for (int dy = 0; dy < scale; ++dy)
                            for (int dx = 0; dx < scale; ++dx)
                                blend(x + col * scale + dx, y + row * scale + dy, c);
            x += 6 * scale;
        }
        return x;
    }

  private:
    /// Column-major 5×7 glyphs (bit 0 = top row) for ' '..'Z' (the classic LCD font).
    static const std::array<std::uint8_t, 5>& glyph(char ch) {
        static constexpr std::array<std::array<std::uint8_t, 5>, 59> font{{
            {0x00, 0x00, 0x00, 0x00, 0x00}, {0x00, 0x00, 0x5F, 0x00, 0x00},
            {0x00, 0x07, 0x00, 0x07, 0x00}, {0x14, 0x7F, 0x14, 0x7F, 0x14},
            {0x24, 0x2A, 0x7F, 0x2A, 0x12}, {0x23, 0x13, 0x08, 0x64, 0x62},
            {0x36, 0x49, 0x55, 0x22, 0x50}, {0x00, 0x05, 0x03, 0x00, 0x00},
            {0x00, 0x1C, 0x22, 0x41, 0x00}, {0x00, 0x41, 0x22, 0x1C, 0x00},
            {0x08, 0x2A, 0x1C, 0x2A, 0x08}, {0x08, 0x08, 0x3E, 0x08, 0x08},
            {0x00, 0x50, 0x30, 0x00, 0x00}, {0x08, 0x08, 0x08, 0x08, 0x08},
            {0x00, 0x60, 0x60, 0x00, 0x00}, {0x20, 0x10, 0x08, 0x04, 0x02},
            {0x3E, 0x51, 0x49, 0x45, 0x3E}, {0x00, 0x42, 0x7F, 0x40, 0x00},
            {0x42, 0x61, 0x51, 0x49, 0x46}, {0x21, 0x41, 0x45, 0x4B, 0x31},
            {0x18, 0x14, 0x12, 0x7F, 0x10}, {0x27, 0x45, 0x45, 0x45, 0x39},
            {0x3C, 0x4A, 0x49, 0x49, 0x30}, {0x01, 0x71, 0x09, 0x05, 0x03},
            {0x36, 0x49, 0x49, 0x49, 0x36}, {0x06, 0x49, 0x49, 0x29, 0x1E},
            {0x00, 0x36, 0x36, 0x00, 0x00}, {0x00, 0x56, 0x36, 0x00, 0x00},
            {0x00, 0x08, 0x14, 0x22, 0x41}, {0x14, 0x14, 0x14, 0x14, 0x14},
            {0x41, 0x22, 0x14, 0x08, 0x00}, {0x02, 0x01, 0x51, 0x09, 0x06},
            {0x32, 0x49, 0x79, 0x41, 0x3E}, {0x7E, 0x11, 0x11, 0x11, 0x7E},
            {0x7F, 0x49, 0x49, 0x49, 0x36}, {0x3E, 0x41, 0x41, 0x41, 0x22},
            {0x7F, 0x41, 0x41, 0x22, 0x1C}, {0x7F, 0x49, 0x49, 0x49, 0x41},
            {0x7F, 0x09, 0x09, 0x01, 0x01}, {0x3E, 0x41, 0x41, 0x51, 0x32},
            {0x7F, 0x08, 0x08, 0x08, 0x7F}, {0x00, 0x41, 0x7F, 0x41, 0x00},
            {0x20, 0x40, 0x41, 0x3F, 0x01}, {0x7F, 0x08, 0x14, 0x22, 0x41},
            {0x7F, 0x40, 0x40, 0x40, 0x40}, {0x7F, 0x02, 0x04, 0x02, 0x7F},
            {0x7F, 0x04, 0x08, 0x10, 0x7F}, {0x3E, 0x41, 0x41, 0x41, 0x3E},
            {0x7F, 0x09, 0x09, 0x09, 0x06}, {0x3E, 0x41, 0x51, 0x21, 0x5E},
            {0x7F, 0x09, 0x19, 0x29, 0x46}, {0x46, 0x49, 0x49, 0x49, 0x31},
            {0x01, 0x01, 0x7F, 0x01, 0x01}, {0x3F, 0x40, 0x40, 0x40, 0x3F},
            {0x1F, 0x20, 0x40, 0x20, 0x1F}, {0x7F, 0x20, 0x18, 0x20, 0x7F},
            {0x63, 0x14, 0x08, 0x14, 0x63}, {0x03, 0x04, 0x78, 0x04, 0x03},
            {0x61, 0x51, 0x49, 0x45, 0x43},
        }};
        if (ch >= 'a' && ch <= 'z')
            ch = char(ch - 'a' + 'A');
        return ch >= ' ' && ch <= 'Z' ? font[std::size_t(ch - ' ')] : font[0];
    }

    geometry::ImageU8 img_;
};

/// Score colour ramp: dark blue (low) → teal → yellow → red (high), t in [0, 1].
[[nodiscard]] inline Rgb score_colour(double t) {
    static constexpr std::array<std::array<double, 3>, 4> stops{
        {{30, 40, 140}, {20, 160, 160}, {250, 210, 40}, {220, 30, 30}}};
    t = std::clamp(t, 0.0, 1.0) * 3.0;
    const int i = std::min(int(t), 2);
    const double f = t - i;
    Rgb c{};
    for (int k = 0; k < 3; ++k)
        c[std::size_t(k)] =
            std::uint8_t(std::lround(stops[std::size_t(i)][std::size_t(k)] * (1 - f) +
                                     stops[std::size_t(i + 1)][std::size_t(k)] * f));
    return c;
}

/// What the picture shows besides the result.
struct PictureInputs {
    const geometry::ImageU8& query;
    const geometry::PinholeCamera& camera; ///< of the query photo
    const LocalizeResult& result;
    const ReferenceSet& refs;
    const render::SceneRenderer& renderer; ///< of the scene the references come from
    std::optional<geometry::Pose> truth;   ///< ground truth, when known
};

namespace detail {

/// Draws the floor plan into the rectangle (x0, y0, w, h) of the canvas.
inline void draw_floor_plan(Canvas& cv, const PictureInputs& in, int x0, int y0, int w, int h) {
    const scene::Scene& s = in.renderer.scene();
    const scene::Bounds b = scene::scene_bounds(s);
    const double margin = 24.0;
    const double sx = (w - 2 * margin) / std::max(b.max_m.x() - b.min_m.x(), 1e-6);
    const double sy = (h - 2 * margin) / std::max(b.max_m.y() - b.min_m.y(), 1e-6);
    const double scale = std::min(sx, sy);
    const double ox = x0 + 0.5 * (w - scale * (b.max_m.x() - b.min_m.x()));
    const double oy = y0 + 0.5 * (h + scale * (b.max_m.y() - b.min_m.y()));
    const auto px = [&](const Eigen::Vector2d& p) {
        return Eigen::Vector2d(ox + (p.x() - b.min_m.x()) * scale,
                               oy - (p.y() - b.min_m.y()) * scale);
    };
    const Rgb floor_colour{236, 228, 212};
    // Floors (filled by a per-pixel point-in-room test), then their outlines as walls.
    for (int y = y0; y < y0 + h; ++y)
        for (int x = x0; x < x0 + w; ++x) {
            const double wx = (x + 0.5 - ox) / scale + b.min_m.x();
            const double wy = (oy - (y + 0.5)) / scale + b.min_m.y();
            if (scene::room_at(s, wx, wy) >= 0)
                cv.blend(x, y, floor_colour);
        }
    for (int r = 0; r < int(s.rooms.size()); ++r)
        for (const auto& loop : floor_loops(s, r))
            for (std::size_t i = 0, n = loop.size(); i < n; ++i) {
                const auto a = px(loop[i]), c = px(loop[(i + 1) % n]);
                cv.line(a.x(), a.y(), c.x(), c.y(), {70, 70, 70}, 2.5);
            }
    // Doors, windows and open passages: the longest horizontal extent of their outline.
    const auto draw_extent = [&](const std::vector<Eigen::Vector3d>& loop, const Rgb& col,
                                 double width) {
        const auto pts = scene::loop_xy(loop);
        Eigen::Vector2d a = pts.front(), c = pts.front();
        double best = -1;
        for (const auto& p : pts)
            for (const auto& q : pts)
                if ((p - q).squaredNorm() > best) {
                    best = (p - q).squaredNorm();
                    a = p;
                    c = q;
                }
        const auto pa = px(a), pc = px(c);
        cv.line(pa.x(), pa.y(), pc.x(), pc.y(), col, width);
    };
    // Open passages (wall holes that no door or window fills) are gaps in the walls.
    for (const auto& poly : s.polygons)
        for (std::size_t k = 0; k < poly.holes.size() && k < poly.hole_fill.size(); ++k)
            if (poly.hole_fill[k] < 0 && !poly.holes[k].empty())
                draw_extent(poly.holes[k], floor_colour, 3.5);
    for (const auto& op : s.openings)
        for (int pi : op.polygon_indices)
            draw_extent(s.polygons[std::size_t(pi)].outer,
                        op.semantic == scene::SemanticClass::door ? render::semantic_palette[4]
                                                                  : render::semantic_palette[5],
                        5.0);
    // References coloured by score.
    const auto& sc = in.result.scores;
    const auto [lo, hi] = std::minmax_element(sc.begin(), sc.end());
    const double span = sc.empty() ? 1.0 : std::max(double(*hi - *lo), 1e-12);
    for (int i = 0; i < in.refs.size(); ++i) {
        const auto p = px(in.refs.positions_m[std::size_t(i)].head<2>());
        const double t = sc.empty() ? 0.0 : (sc[std::size_t(i)] - *lo) / span;
        cv.disc(p.x(), p.y(), 5.0, {255, 255, 255});
        cv.disc(p.x(), p.y(), 4.0, score_colour(t));
    }
    const int best = in.result.best_reference();
    if (best >= 0) {
        const auto p = px(in.refs.positions_m[std::size_t(best)].head<2>());
        for (double r = 7.0; r < 9.0; r += 0.5)
            for (int k = 0; k < 48; ++k)
                cv.disc(p.x() + r * std::cos(k * pi / 24), p.y() + r * std::sin(k * pi / 24), 0.7,
                        {0, 0, 0});
    }
    // Room names at their floors' centres (the vertex mean, or the bounding-box centre when
    // that falls outside an L-shaped floor).
    for (int r = 0; r < int(s.rooms.size()); ++r) {
        const auto& floor = s.rooms[std::size_t(r)].floor_xy;
        if (floor.empty() || s.rooms[std::size_t(r)].type.empty())
            continue;
        Eigen::Vector2d c = Eigen::Vector2d::Zero(), box_lo = floor.front(), box_hi = floor.front();
        for (const auto& p : floor) {
            c += p;
            box_lo = box_lo.cwiseMin(p);
            box_hi = box_hi.cwiseMax(p);
        }
        c /= double(floor.size());
        if (scene::room_at(s, c.x(), c.y()) != r)
            c = 0.5 * (box_lo + box_hi);
        const std::string name = s.rooms[std::size_t(r)].type;
        const auto p = px(c);
        cv.text(int(p.x()) - 3 * int(name.size()), int(p.y()) - 14, name, {120, 110, 95}, 1);
    }
    // The other candidates (their final poses), numbered in ranking order, then the truth and
    // the final estimate on top.
    const auto pose_marker = [&](const geometry::Pose& pose, Rgb c, double radius) {
        const auto p = px(pose.position_m().head<2>());
        Eigen::Vector2d f = pose.forward().head<2>();
        if (f.norm() > 1e-9)
            f.normalize();
        const auto q = px(pose.position_m().head<2>() + 0.8 * f);
        cv.line(p.x(), p.y(), q.x(), q.y(), c, 3.0);
        cv.disc(p.x(), p.y(), radius + 1.5, {255, 255, 255});
        cv.disc(p.x(), p.y(), radius, c);
        return p;
    };
    const Rgb other{240, 140, 20};
    const auto ranking = in.result.ranking();
    for (std::size_t k = ranking.size(); k-- > 1;) {
        const auto p = pose_marker(in.result.candidates[ranking[k]].final_pose(), other, 4.0);
        cv.text(int(p.x()) + 7, int(p.y()) - 7, std::to_string(k + 1), other, 1);
    }
    if (in.truth)
        pose_marker(*in.truth, {30, 170, 60}, 5.0);
    pose_marker(in.result.pose, {200, 20, 160}, 5.0);
    // Scale bar: 1 m (2 m or 5 m when 1 m is short), bottom right.
    const double bar_m = scale >= 40 ? 1.0 : scale >= 20 ? 2.0 : 5.0;
    const double bx1 = x0 + w - 16, bx0 = bx1 - bar_m * scale, by = y0 + h - 14;
    cv.line(bx0, by, bx1, by, {40, 40, 40}, 2.0);
    cv.line(bx0, by - 4, bx0, by + 4, {40, 40, 40}, 1.5);
    cv.line(bx1, by - 4, bx1, by + 4, {40, 40, 40}, 1.5);
    cv.text(int(bx0), int(by) - 14, std::to_string(int(bar_m)) + " M", {40, 40, 40}, 1);
}

/// The floor plan's legend, one line at (x, y) (below the plan).
inline void draw_legend(Canvas& cv, const PictureInputs& in, int x, int y) {
    const Rgb ink{40, 40, 40};
    cv.disc(x + 5, y + 7, 5, {200, 20, 160});
    x = cv.text(x + 14, y, "ESTIMATE", ink);
    cv.disc(x + 12, y + 7, 4, {240, 140, 20});
    x = cv.text(x + 21, y, "OTHER CANDIDATES", ink);
    if (in.truth) {
        cv.disc(x + 12, y + 7, 5, {30, 170, 60});
        x = cv.text(x + 21, y, "TRUTH", ink);
    }
    x = cv.text(x + 12, y, "SCORE", ink);
    for (int k = 0; k < 60; ++k)
        for (int yy = 0; yy < 14; ++yy)
            cv.blend(x + 4 + k, y + yy, score_colour(k / 59.0));
    x = cv.text(x + 70, y, "DOOR", render::semantic_palette[4]);
    cv.text(x + 12, y, "WINDOW", render::semantic_palette[5]);
}

inline std::string fixed(double v, int digits) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

} // namespace detail

/// The result picture: top row query | estimate overlay | chosen panorama; bottom the floor plan.
[[nodiscard]] inline geometry::ImageU8 result_picture(const PictureInputs& in) {
    constexpr int panel = 256, gap = 12, label = 22;
    const double qscale = double(panel) / in.query.height;
    const int qw = std::max(1, int(std::lround(in.query.width * qscale)));
    const int width = std::max(gap + qw + gap + qw + gap + 2 * 256 + gap, 900);
    const int plan_h = 460, legend = 22;
    Canvas cv(width, label + panel + gap + label + plan_h + legend + gap, {250, 250, 250});
    const Rgb ink{30, 30, 30};

    int x = gap, y = label;
    cv.text(x, 4, "QUERY", ink);
    cv.blit(in.query, x, y, qw, panel);
    x += qw + gap;

    // The model's semantics seen from the estimate, blended over the photo.
    cv.text(x, 4, "MODEL AT ESTIMATE", ink);
    cv.blit(in.query, x, y, qw, panel);
    try {
        const auto cam = in.camera.scaled(qscale, qw, panel);
        const auto g = in.renderer.perspective(in.result.pose, cam, render::Extent::home);
        cv.blit(render::colorize_semantic(g), x, y, qw, panel, 0.55f);
    } catch (const config_error&) {
        cv.text(x + 8, y + panel / 2, "OUTSIDE THE MODEL", {200, 0, 0});
    }
    x += qw + gap;

    // Chosen panorama with the predicted mask and box.
    const int best = in.result.best_reference();
    cv.text(x, 4,
            "REFERENCE " + std::to_string(best) + " SCORE " +
                detail::fixed(best >= 0 ? in.result.candidates[0].score : 0.0, 3),
            ink);
    if (best >= 0) {
        render::GBuffer g;
        g.width = nn::NetworkSizes::width;
        g.height = nn::NetworkSizes::height;
        std::vector<float> ids(std::size_t(g.width) * g.height);
        render::render_reference_panorama(in.renderer, reference_rays(),
                                          in.refs.positions_m[std::size_t(best)],
                                          in.refs.rooms[std::size_t(best)], ids);
        g.semantic.assign(ids.begin(), ids.end());
        // Drawn on its own canvas, so that a box crossing the seam is clipped at the edges.
        const int pw = 2 * g.width, ph = 2 * g.height;
        Canvas pc(pw, ph, {0, 0, 0});
        pc.blit(render::colorize_semantic(g), 0, 0, pw, ph);
        const auto& m = in.result.mask;
        if (m.size() == ids.size())
            for (int r = 0; r < ph; ++r)
                for (int c = 0; c < pw; ++c)
                    if (m[std::size_t(r / 2) * std::size_t(g.width) + std::size_t(c / 2)])
                        pc.blend(c, r, {255, 255, 255}, 0.45f);
        const auto& bx = in.result.box_px;
        if (bx[2] > bx[0]) {
            for (const double off : {0.0, -double(g.width)})
                if (off == 0.0 || bx[2] > g.width)
                    pc.rect(2 * (bx[0] + off), 2 * bx[1], 2 * (bx[2] + off), 2 * bx[3], {230, 0, 0},
                            3.0);
        }
        cv.blit(pc.image(), x, y, pw, ph);
    }

    // Floor plan and the numbers.
    y = label + panel + gap;
    const auto& pose = in.result.pose;
    std::string caption = "ESTIMATE (" + detail::fixed(pose.position_m().x(), 2) + ", " +
                          detail::fixed(pose.position_m().y(), 2) + ", " +
                          detail::fixed(pose.position_m().z(), 2) + ") M  YAW " +
                          detail::fixed(rad_to_deg(geometry::yaw_rad(pose)), 1);
    if (std::isfinite(in.result.confidence))
        caption += "   CONFIDENCE " + detail::fixed(in.result.confidence, 2);
    if (in.result.ambiguous)
        caption += "   AMBIGUOUS";
    if (in.truth) {
        const auto e = geometry::pose_error(pose, *in.truth);
        caption += "   ERROR " + detail::fixed(e.translation_m, 2) + " M  YAW " +
                   detail::fixed(e.yaw_deg, 1);
    }
    cv.text(gap, y, caption, ink);
    cv.rect(gap, y + label, width - gap, y + label + plan_h - 1, {200, 200, 200}, 1.0);
    detail::draw_floor_plan(cv, in, gap + 1, y + label + 1, width - 2 * gap - 2, plan_h - 2);
    detail::draw_legend(cv, in, gap, y + label + plan_h + 6);
    return cv.image();
}

/// The reliability diagram of a Calibration: per bin, a bar of the fraction of hits over the
/// bin's confidences, a dot at its mean confidence, its query count below; the diagonal is
/// perfect calibration; ECE and AUROC in the title.
[[nodiscard]] inline geometry::ImageU8 reliability_diagram(const Calibration& c) {
    constexpr int size = 520, left = 70, top = 50, plot = 400;
    Canvas cv(size, size + 20, {250, 250, 250});
    const Rgb ink{30, 30, 30}, bar{70, 120, 200}, dot{220, 60, 30};
    cv.text(left, 14,
            "RELIABILITY  ECE " + detail::fixed(c.ece, 3) + "  AUROC " + detail::fixed(c.auroc, 3),
            ink);
    const auto x_px = [&](double v) { return left + v * plot; };
    const auto y_px = [&](double v) { return top + (1.0 - v) * plot; };
    for (const ReliabilityBin& b : c.bins) {
        const double x0 = x_px(b.lo) + 2, x1 = x_px(b.hi) - 2;
        if (b.count > 0) {
            for (int y = int(y_px(b.accuracy)); y < int(y_px(0.0)); ++y)
                for (int x = int(x0); x <= int(x1); ++x)
                    cv.blend(x, y, bar, 0.8f);
            cv.disc(x_px(b.mean_confidence), y_px(b.accuracy), 4.0, dot);
        }
        cv.text(int(x0), top + plot + 26, std::to_string(b.count), ink, 1);
    }
    cv.line(x_px(0), y_px(0), x_px(1), y_px(1), {150, 150, 150}, 1.5);
    cv.rect(x_px(0), y_px(1), x_px(1), y_px(0), ink, 1.5);
    for (const double v : {0.0, 0.5, 1.0}) {
        cv.text(int(x_px(v)) - 8, top + plot + 8, detail::fixed(v, 1), ink, 1);
        cv.text(left - 30, int(y_px(v)) - 3, detail::fixed(v, 1), ink, 1);
    }
    cv.text(left + plot / 2 - 90, top + plot + 44, "CONFIDENCE (QUERIES PER BIN ABOVE)", ink, 1);
    cv.text(8, top - 20, "WITHIN 1 M", ink, 1);
    return cv.image();
}

} // namespace spvloc::localize
