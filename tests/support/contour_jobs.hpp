#pragma once
// Long contour jobs nobody tuned the planner for, in the 600 x 400 x 200 mm workspace of the
// paper's tasks: a spiral, a glue bead around a rounded rectangle, a raster, letters drawn with
// pen lifts, and random via points. Shared by the windowed-planning benchmarks and tests.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace gantry::bench {

// Archimedean spiral around (300, 200) from radius 20 to 180 mm, three turns, z rising from 50
// to 80 mm: `points` via points evenly spaced in angle.
inline Eigen::MatrixXd spiral(int points) {
  Eigen::MatrixXd p(points, 3);
  for (int i = 0; i < points; ++i) {
    const double s = static_cast<double>(i) / (points - 1);
    const double phi = 3.0 * 2.0 * M_PI * s;
    const double r = 20.0 + 160.0 * s;
    p.row(i) << 300.0 + r * std::cos(phi), 200.0 + r * std::sin(phi), 50.0 + 30.0 * s;
  }
  return p;
}

// A closed glue bead around a 400 x 250 mm rectangle with 40 mm corner radii at z = 20 mm,
// `points` via points evenly spaced along the path (the first repeated at the end).
inline Eigen::MatrixXd rounded_rectangle(int points) {
  const double w = 400.0, h = 250.0, rad = 40.0, x0 = 100.0, y0 = 75.0;
  const double straight_x = w - 2 * rad, straight_y = h - 2 * rad, arc = 0.5 * M_PI * rad;
  const double length = 2 * straight_x + 2 * straight_y + 4 * arc;
  auto at = [&](double s) -> Eigen::Vector3d {
    // Counter-clockwise from the middle of the bottom side.
    s = std::fmod(s, length);
    const double seg[9] = {straight_x / 2, arc, straight_y,    arc, straight_x, arc,
                           straight_y,     arc, straight_x / 2};
    const double cx[4] = {x0 + w - rad, x0 + w - rad, x0 + rad, x0 + rad};
    const double cy[4] = {y0 + rad, y0 + h - rad, y0 + h - rad, y0 + rad};
    double x = x0 + w / 2, y = y0;
    int part = 0;
    for (; part < 8 && s > seg[part]; ++part) s -= seg[part];
    switch (part) {
      case 0:
        return {x + s, y, 20.0};
      case 8:
        return {x0 + rad + s, y0, 20.0};
      case 2:
        return {x0 + w, y0 + rad + s, 20.0};
      case 4:
        return {x0 + w - rad - s, y0 + h, 20.0};
      case 6:
        return {x0, y0 + h - rad - s, 20.0};
      default: {
        const int c = part / 2;
        const double phi = -0.5 * M_PI + c * 0.5 * M_PI + s / rad;
        return {cx[c] + rad * std::cos(phi), cy[c] + rad * std::sin(phi), 20.0};
      }
    }
  };
  // The last half straight of the bottom side closes the loop. (Before it was among the parts,
  // the last eighth of the via points all sat at the end of the last arc: 19 coincident via
  // points and a 160 mm jump in the 161-point job.)
  Eigen::MatrixXd p(points, 3);
  for (int i = 0; i < points; ++i) {
    const double s = length * static_cast<double>(i) / (points - 1);
    p.row(i) = (i == points - 1 ? at(0.0) : at(s)).transpose();
  }
  return p;
}

// A raster (boustrophedon) over 500 x 300 mm at z = 10 mm: `lines` lines of `per_line` via points
// each, every other line run backwards; the step between lines is a 90 degree corner at each end.
inline Eigen::MatrixXd raster(int lines, int per_line) {
  Eigen::MatrixXd p(lines * per_line, 3);
  for (int l = 0; l < lines; ++l) {
    for (int i = 0; i < per_line; ++i) {
      const int k = l % 2 == 0 ? i : per_line - 1 - i;
      p.row(l * per_line + i) << 50.0 + 500.0 * k / (per_line - 1),
          50.0 + 300.0 * l / std::max(1, lines - 1), 10.0;
    }
  }
  return p;
}

// The letters "GANTRY" as strokes 80 mm high, via points every `step` mm along a stroke at
// z = 5 mm, with a lift to z = 25 mm and back between strokes (the pen travels at the lift).
inline Eigen::MatrixXd letters(double step = 5.0) {
  using Stroke = std::vector<std::pair<double, double>>;
  const double H = 80.0, W = 60.0;
  std::vector<std::pair<double, Stroke>> glyphs;  // x offset, stroke in a W x H box
  // G (an open box with an inner bar), A, N, T, R, Y.
  glyphs.push_back({0, {{W, H}, {0, H}, {0, 0}, {W, 0}, {W, H / 2}, {W / 2, H / 2}}});
  glyphs.push_back({90, {{0, 0}, {W / 2, H}, {W, 0}}});
  glyphs.push_back({90, {{W / 4, H / 2}, {3 * W / 4, H / 2}}});
  glyphs.push_back({180, {{0, 0}, {0, H}, {W, 0}, {W, H}}});
  glyphs.push_back({270, {{0, H}, {W, H}}});
  glyphs.push_back({270, {{W / 2, H}, {W / 2, 0}}});
  glyphs.push_back({360, {{0, 0}, {0, H}, {W, H}, {W, H / 2}, {0, H / 2}, {W, 0}}});
  glyphs.push_back({450, {{0, H}, {W / 2, H / 2}, {W, H}}});
  glyphs.push_back({450, {{W / 2, H / 2}, {W / 2, 0}}});
  std::vector<Eigen::Vector3d> pts;
  const double x0 = 30.0, y0 = 150.0, down = 5.0, up = 25.0;
  for (const auto& [dx, stroke] : glyphs) {
    const Eigen::Vector3d first(x0 + dx + stroke[0].first, y0 + stroke[0].second, down);
    if (!pts.empty()) {
      pts.push_back({pts.back().x(), pts.back().y(), up});
      pts.push_back({first.x(), first.y(), up});
    }
    pts.push_back(first);
    for (std::size_t i = 1; i < stroke.size(); ++i) {
      const Eigen::Vector3d a(x0 + dx + stroke[i - 1].first, y0 + stroke[i - 1].second, down);
      const Eigen::Vector3d b(x0 + dx + stroke[i].first, y0 + stroke[i].second, down);
      const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
      for (int k = 1; k <= n; ++k) pts.push_back(a + (b - a) * (static_cast<double>(k) / n));
    }
  }
  Eigen::MatrixXd p(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i) p.row(static_cast<Eigen::Index>(i)) = pts[i];
  return p;
}

// `points` via points scattered uniformly over the workspace (reproducible from `seed`).
inline Eigen::MatrixXd random_points(int points, unsigned seed = 11) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0, 600), uy(0, 400), uz(0, 200);
  Eigen::MatrixXd p(points, 3);
  for (int i = 0; i < points; ++i) p.row(i) << ux(rng), uy(rng), uz(rng);
  return p;
}

// A closed ellipse around (300, 200), semi-axes 250 x 150 mm at z = 60 mm, `points` via points
// evenly spaced in angle (the first repeated at the end): the curvature varies sixfold.
inline Eigen::MatrixXd ellipse(int points) {
  Eigen::MatrixXd p(points, 3);
  for (int i = 0; i < points; ++i) {
    const double phi = 2.0 * M_PI * (i == points - 1 ? 0 : i) / (points - 1);
    p.row(i) << 300.0 + 250.0 * std::cos(phi), 200.0 + 150.0 * std::sin(phi), 60.0;
  }
  return p;
}

// Via points every `step` mm along a closed polyline (its corners always included).
inline Eigen::MatrixXd along_polyline(const std::vector<Eigen::Vector3d>& corners, double step) {
  std::vector<Eigen::Vector3d> pts = {corners.front()};
  for (std::size_t c = 1; c < corners.size(); ++c) {
    const Eigen::Vector3d a = corners[c - 1], b = corners[c];
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
    for (int k = 1; k <= n; ++k) pts.push_back(a + (b - a) * (static_cast<double>(k) / n));
  }
  Eigen::MatrixXd p(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i) p.row(static_cast<Eigen::Index>(i)) = pts[i];
  return p;
}

// A five-pointed star around (300, 200), outer radius 180 mm, inner 70 mm, at z = 40 mm, via
// points every `step` mm along its edges: ten sharp corners between straight runs.
inline Eigen::MatrixXd star(double step = 8.0) {
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i <= 10; ++i) {
    const double phi = 0.5 * M_PI + M_PI * (i % 10) / 5.0;
    const double r = i % 2 == 0 ? 180.0 : 70.0;
    corners.push_back({300.0 + r * std::cos(phi), 200.0 + r * std::sin(phi), 40.0});
  }
  return along_polyline(corners, step);
}

// A zigzag fill of 500 x 290 mm at z = 15 mm: lines 10 mm apart run alternately left and
// right, every third one split at a point along it, and every line ends with a 2 mm jog before
// the 10 mm step to the next: long, short and medium segments mixed, 90 degree corners.
inline Eigen::MatrixXd zigzag(int lines = 30) {
  std::vector<Eigen::Vector3d> pts;
  for (int l = 0; l < lines; ++l) {
    const double y = 50.0 + 10.0 * l;
    const bool right = l % 2 == 0;
    const double from = right ? 50.0 : 550.0, to = right ? 550.0 : 50.0;
    pts.push_back({from, y, 15.0});
    if (l % 3 == 0) pts.push_back({from + (to - from) * (0.2 + 0.02 * l), y, 15.0});
    pts.push_back({to, y, 15.0});
    pts.push_back({to + (right ? 2.0 : -2.0), y, 15.0});
  }
  Eigen::MatrixXd p(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i) p.row(static_cast<Eigen::Index>(i)) = pts[i];
  return p;
}

// A helix around (300, 200) of radius 120 mm, five turns rising from z = 20 to 180 mm:
// `points` via points, every axis moving all the time.
inline Eigen::MatrixXd helix(int points) {
  Eigen::MatrixXd p(points, 3);
  for (int i = 0; i < points; ++i) {
    const double s = static_cast<double>(i) / (points - 1);
    const double phi = 5.0 * 2.0 * M_PI * s;
    p.row(i) << 300.0 + 120.0 * std::cos(phi), 200.0 + 120.0 * std::sin(phi), 20.0 + 160.0 * s;
  }
  return p;
}

// An engraving tool path as a CAM program writes it: arcs of 3 to 60 mm radius broken into
// chords of at most 0.02 mm deviation (0.7 to 3 mm long), joined by straight feeds and one
// rapid across the workspace, at z = 2 mm: dense short segments next to long ones.
inline Eigen::MatrixXd engraving() {
  std::vector<Eigen::Vector3d> pts = {{60.0, 60.0, 2.0}};
  auto line_to = [&](double x, double y) { pts.push_back({x, y, 2.0}); };
  // An arc from the current point around (cx, cy) through `sweep` radians (positive:
  // counter-clockwise).
  auto arc = [&](double cx, double cy, double sweep) {
    const Eigen::Vector3d a = pts.back();
    const double r = std::hypot(a.x() - cx, a.y() - cy);
    const double phi0 = std::atan2(a.y() - cy, a.x() - cx);
    const double chord_angle = 2.0 * std::acos(1.0 - 0.02 / r);
    const int n = std::max(2, static_cast<int>(std::ceil(std::fabs(sweep) / chord_angle)));
    for (int k = 1; k <= n; ++k) {
      const double phi = phi0 + sweep * k / n;
      pts.push_back({cx + r * std::cos(phi), cy + r * std::sin(phi), 2.0});
    }
  };
  arc(60.0, 80.0, M_PI);     // a half circle of radius 20
  line_to(160.0, 100.0);     // feed
  arc(160.0, 130.0, -M_PI);  // radius 30, clockwise
  line_to(100.0, 160.0);
  arc(100.0, 163.0, 2.0 * M_PI);  // a small full circle, radius 3
  line_to(220.0, 200.0);
  arc(220.0, 260.0, 0.5 * M_PI);  // a quarter of radius 60
  line_to(540.0, 340.0);          // the rapid
  arc(540.0, 330.0, -1.5 * M_PI);
  line_to(480.0, 300.0);
  arc(470.0, 300.0, M_PI);
  Eigen::MatrixXd p(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i) p.row(static_cast<Eigen::Index>(i)) = pts[i];
  return p;
}

struct ContourJob {
  std::string name;
  Eigen::MatrixXd via_points;
};

// The contour set of docs/planning.md ("Windowed planning"): the first six were there when the
// windowed mode was built, the others were added later, untuned for, to check that the
// planner's choices hold on jobs they were not made on.
inline std::vector<ContourJob> contour_jobs() {
  return {{"spiral 200", spiral(200)},    {"rounded rectangle 161", rounded_rectangle(161)},
          {"raster 360", raster(12, 30)}, {"letters", letters()},
          {"spiral 1000", spiral(1000)},  {"random 1000", random_points(1000)},
          {"ellipse 240", ellipse(240)},  {"star", star()},
          {"zigzag", zigzag()},           {"helix 400", helix(400)},
          {"engraving", engraving()}};
}

}  // namespace gantry::bench
