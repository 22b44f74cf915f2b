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
    const double seg[8] = {straight_x / 2, arc, straight_y, arc, straight_x, arc, straight_y, arc};
    const double cx[4] = {x0 + w - rad, x0 + w - rad, x0 + rad, x0 + rad};
    const double cy[4] = {y0 + rad, y0 + h - rad, y0 + h - rad, y0 + rad};
    double x = x0 + w / 2, y = y0;
    int part = 0;
    for (; part < 8 && s > seg[part]; ++part) s -= seg[part];
    if (part >= 8) part = 7, s = seg[7];
    switch (part) {
      case 0:
        return {x + s, y, 20.0};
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
  // The last half straight of the bottom side closes the loop.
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

struct ContourJob {
  std::string name;
  Eigen::MatrixXd via_points;
};

// The contour set of docs/planning.md ("Windowed planning").
inline std::vector<ContourJob> contour_jobs() {
  return {{"spiral 200", spiral(200)},    {"rounded rectangle 161", rounded_rectangle(161)},
          {"raster 360", raster(12, 30)}, {"letters", letters()},
          {"spiral 1000", spiral(1000)},  {"random 1000", random_points(1000)}};
}

}  // namespace gantry::bench
