// Top view of simulated flights (sim/plot.hpp).

#include "depthavoid/sim/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "depthavoid/core/error.hpp"

namespace depthavoid::sim {

namespace {

constexpr int kShift = 4;  // sub-pixel bits for cv drawing
constexpr double kOne = 1 << kShift;
const cv::Scalar kBlack(0, 0, 0), kWhite(255, 255, 255), kGrid(232, 232, 232), kAxis(150, 150, 150);
const cv::Scalar kTree(60, 130, 40), kTreeEdge(30, 80, 20), kBox(130, 130, 130), kBoxEdge(70, 70, 70);
const cv::Scalar kRed(30, 30, 220);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.45;

// The smallest of 1, 2, 5 × 10^k that is at least `x`.
double nice_step(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(std::max(x, 1e-9))));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= x - 1e-12) return m * p;
  }
  return 10.0 * p;
}

std::string format_metres(double v) {
  if (std::abs(v) < 1e-9) v = 0.0;  // no "-0"
  char buf[32];
  if (std::abs(v - std::round(v)) < 1e-9) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
  } else {
    std::snprintf(buf, sizeof buf, "%.1f", v);
  }
  return buf;
}

struct Mapper {
  double x_min, y_max, ppm;
  int left, top;
  cv::Point2d operator()(double x, double y) const { return {left + (x - x_min) * ppm, top + (y_max - y) * ppm}; }
  static cv::Point fixed(const cv::Point2d& p) {
    return {static_cast<int>(std::lround(p.x * kOne)), static_cast<int>(std::lround(p.y * kOne))};
  }
};

void text(cv::Mat& img, const std::string& s, cv::Point org, const cv::Scalar& colour = kBlack,
          double scale = kFontScale) {
  cv::putText(img, s, org, kFont, scale, colour, 1, cv::LINE_AA);
}

cv::Size text_size(const std::string& s, double scale = kFontScale) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, scale, 1, &baseline);
}

void draw_x(cv::Mat& img, const cv::Point2d& c, double half, const cv::Scalar& colour, int thickness) {
  cv::line(img, Mapper::fixed(c + cv::Point2d(-half, -half)), Mapper::fixed(c + cv::Point2d(half, half)), colour,
           thickness, cv::LINE_AA, kShift);
  cv::line(img, Mapper::fixed(c + cv::Point2d(-half, half)), Mapper::fixed(c + cv::Point2d(half, -half)), colour,
           thickness, cv::LINE_AA, kShift);
}

// A polyline, solid or as dots every `spacing` px along its length.
void draw_polyline(cv::Mat& img, const std::vector<cv::Point2d>& pts, const cv::Scalar& colour, int thickness,
                   bool dotted) {
  if (pts.size() < 2) return;
  if (!dotted) {
    std::vector<cv::Point> fixed;
    fixed.reserve(pts.size());
    for (const cv::Point2d& p : pts) {
      const cv::Point q = Mapper::fixed(p);
      if (fixed.empty() || q != fixed.back()) fixed.push_back(q);
    }
    const std::vector<std::vector<cv::Point>> polys{fixed};
    cv::polylines(img, polys, false, colour, thickness, cv::LINE_AA, kShift);
    return;
  }
  const double spacing = 3.0 * thickness + 3.0;
  const int radius = static_cast<int>(std::lround(0.6 * thickness * kOne));
  double carry = 0.0;  // distance from the last dot
  cv::circle(img, Mapper::fixed(pts.front()), radius, colour, cv::FILLED, cv::LINE_AA, kShift);
  for (size_t i = 1; i < pts.size(); ++i) {
    const cv::Point2d a = pts[i - 1], b = pts[i];
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    double s = spacing - carry;
    while (s <= len) {
      const cv::Point2d p = a + (b - a) * (s / len);
      cv::circle(img, Mapper::fixed(p), radius, colour, cv::FILLED, cv::LINE_AA, kShift);
      s += spacing;
    }
    carry = len - (s - spacing);
  }
}

ViewBounds auto_bounds(const std::vector<FlightResult>& flights, const TopViewOptions& o) {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  auto add = [&](const Eigen::Vector3d& p) {
    if (!p.allFinite()) return;
    x0 = std::min(x0, p.x());
    x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y());
    y1 = std::max(y1, p.y());
  };
  for (const FlightResult& f : flights) {
    for (const Eigen::Vector3d& p : f.path) add(p);
  }
  if (o.start) add(*o.start);
  if (o.goal) add(*o.goal);
  if (!(x1 >= x0)) return {-10, 10, -10, 10};
  ViewBounds b{x0 - o.margin_m, x1 + o.margin_m, y0 - o.margin_m, y1 + o.margin_m};
  const double h = b.y_max - b.y_min;
  if (h < o.min_height_m) {
    const double grow = 0.5 * (o.min_height_m - h);
    b.y_min -= grow;
    b.y_max += grow;
  }
  if (b.x_max - b.x_min < 1.0) {
    b.x_min -= 0.5;
    b.x_max += 0.5;
  }
  return b;
}

}  // namespace

cv::Scalar track_colour(int index) {
  // Okabe–Ito: blue, vermillion, bluish green, reddish purple, orange, sky blue, yellow (BGR).
  static const cv::Scalar palette[] = {cv::Scalar(178, 114, 0),   cv::Scalar(0, 94, 213),  cv::Scalar(115, 158, 0),
                                       cv::Scalar(167, 121, 204), cv::Scalar(0, 159, 230), cv::Scalar(233, 180, 86),
                                       cv::Scalar(66, 228, 240)};
  const int n = static_cast<int>(sizeof palette / sizeof palette[0]);
  return palette[((index % n) + n) % n];
}

cv::Mat plot_top_view(const Scene& scene, const std::vector<FlightResult>& flights,
                      const std::vector<TrackStyle>& styles_in, const TopViewOptions& o) {
  if (styles_in.size() > flights.size()) {
    detail::fail("plot_top_view: ", styles_in.size(), " styles for ", flights.size(), " flights");
  }
  std::vector<TrackStyle> styles = styles_in;
  for (size_t i = styles.size(); i < flights.size(); ++i) {
    TrackStyle s;
    s.colour_bgr = track_colour(static_cast<int>(i));
    styles.push_back(s);
  }
  const ViewBounds b = o.bounds ? *o.bounds : auto_bounds(flights, o);
  const double wm = b.x_max - b.x_min, hm = b.y_max - b.y_min;
  if (!(wm > 0) || !(hm > 0) || !std::isfinite(wm) || !std::isfinite(hm)) {
    detail::fail("plot_top_view: the view [", b.x_min, ", ", b.x_max, "] x [", b.y_min, ", ", b.y_max, "] m is empty");
  }
  const int left = 56, right = 16, top = o.title.empty() ? 12 : 42, below_plot = 54;
  double ppm = o.pixels_per_metre;
  if (!(ppm > 0)) {
    ppm = std::min((o.max_width_px - left - right) / wm, (o.max_height_px - top - below_plot - 60) / hm);
  }
  if (!(ppm > 0) || wm * ppm > 20000 || hm * ppm > 20000) {
    detail::fail("plot_top_view: ", ppm, " px/m over ", wm, " x ", hm, " m gives no sensible picture");
  }
  const int pw = std::max(1, static_cast<int>(std::lround(wm * ppm)));
  const int ph = std::max(1, static_cast<int>(std::lround(hm * ppm)));
  const Mapper map{b.x_min, b.y_max, ppm, left, top};
  const bool any_collision =
      std::any_of(flights.begin(), flights.end(), [](const FlightResult& f) { return f.collided; });

  // Legend entries: the tracks with a label, then the obstacle kinds and the collision mark.
  struct Entry {
    int kind;  // 0 track, 1 cylinder, 2 box, 3 collision, 4 start, 5 goal
    size_t track;
    std::string label;
  };
  std::vector<Entry> entries;
  for (size_t i = 0; i < flights.size(); ++i) {
    if (!styles[i].label.empty()) entries.push_back({0, i, styles[i].label});
  }
  if (!scene.cylinders.empty()) entries.push_back({1, 0, "tree / pole (to scale)"});
  if (!scene.boxes.empty()) entries.push_back({2, 0, "wall (to scale)"});
  if (o.start) entries.push_back({4, 0, "start"});
  if (o.goal) entries.push_back({5, 0, "goal"});
  if (any_collision) entries.push_back({3, 0, "collision"});
  const int width = left + pw + right;
  const int swatch = 30, entry_gap = 22, row_h = 22;
  int rows = 1, cursor = 0;
  std::vector<cv::Point> entry_at(entries.size());
  for (size_t i = 0; i < entries.size(); ++i) {
    const int w = swatch + 6 + text_size(entries[i].label).width + entry_gap;
    if (cursor > 0 && left + cursor + w > width - right) {
      ++rows;
      cursor = 0;
    }
    entry_at[i] = cv::Point(left + cursor, top + ph + below_plot + (rows - 1) * row_h);
    cursor += w;
  }
  const int height = top + ph + below_plot + rows * row_h + 8;
  cv::Mat img(height, width, CV_8UC3, kWhite);

  // Grid and axes.
  const double step = nice_step(wm / 12.0);
  const double ystep = std::min(step, nice_step(hm / 5.0));
  for (double x = std::ceil(b.x_min / step) * step; x <= b.x_max + 1e-9; x += step) {
    const int px = static_cast<int>(std::lround(map(x, 0).x));
    cv::line(img, {px, top}, {px, top + ph - 1}, kGrid, 1);
  }
  for (double y = std::ceil(b.y_min / ystep) * ystep; y <= b.y_max + 1e-9; y += ystep) {
    const int py = static_cast<int>(std::lround(map(0, y).y));
    cv::line(img, {left, py}, {left + pw - 1, py}, kGrid, 1);
  }

  // Obstacles, to scale.
  for (const Box& bx : scene.boxes) {
    const cv::Point2d a = map(bx.min_corner.x(), bx.max_corner.y()), c = map(bx.max_corner.x(), bx.min_corner.y());
    const std::vector<std::vector<cv::Point>> poly{
        {Mapper::fixed(a), Mapper::fixed({c.x, a.y}), Mapper::fixed(c), Mapper::fixed({a.x, c.y})}};
    cv::fillPoly(img, poly, kBox, cv::LINE_AA, kShift);
    cv::polylines(img, poly, true, kBoxEdge, 1, cv::LINE_AA, kShift);
  }
  for (const Cylinder& cy : scene.cylinders) {
    const cv::Point c = Mapper::fixed(map(cy.centre_xy.x(), cy.centre_xy.y()));
    // At least half a pixel, so that thin poles stay visible.
    const int r = static_cast<int>(std::lround(std::max(cy.radius_m * ppm, 0.5) * kOne));
    cv::circle(img, c, r, kTree, cv::FILLED, cv::LINE_AA, kShift);
    if (cy.radius_m * ppm > 3) cv::circle(img, c, r, kTreeEdge, 1, cv::LINE_AA, kShift);
  }

  // Paths: references (dotted) first, then the flown paths on top.
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t i = 0; i < flights.size(); ++i) {
      if (styles[i].dotted != (pass == 0)) continue;
      std::vector<cv::Point2d> pts;
      pts.reserve(flights[i].path.size());
      for (const Eigen::Vector3d& p : flights[i].path) pts.push_back(map(p.x(), p.y()));
      draw_polyline(img, pts, styles[i].colour_bgr, std::max(1, styles[i].thickness_px), styles[i].dotted);
    }
  }

  // Start and goal.
  auto draw_start = [&](cv::Mat& m, const cv::Point2d& c) {
    cv::circle(m, Mapper::fixed(c), static_cast<int>(6 * kOne), kWhite, cv::FILLED, cv::LINE_AA, kShift);
    cv::circle(m, Mapper::fixed(c), static_cast<int>(6 * kOne), kBlack, 2, cv::LINE_AA, kShift);
  };
  auto draw_goal = [&](cv::Mat& m, const cv::Point2d& c) {
    cv::circle(m, Mapper::fixed(c), static_cast<int>(7 * kOne), kBlack, 2, cv::LINE_AA, kShift);
    cv::circle(m, Mapper::fixed(c), static_cast<int>(2.5 * kOne), kBlack, cv::FILLED, cv::LINE_AA, kShift);
  };
  if (o.start) draw_start(img, map(o.start->x(), o.start->y()));
  if (o.goal) draw_goal(img, map(o.goal->x(), o.goal->y()));

  // Collisions.
  for (size_t i = 0; i < flights.size(); ++i) {
    const FlightResult& f = flights[i];
    if (!f.collided) continue;
    const cv::Point2d c = map(f.collision_position.x(), f.collision_position.y());
    if (o.vehicle_radius_m > 0) {
      cv::circle(img, Mapper::fixed(c), static_cast<int>(std::lround(o.vehicle_radius_m * ppm * kOne)), kRed, 1,
                 cv::LINE_AA, kShift);
    }
    draw_x(img, c, 7.0, kWhite, 5);
    draw_x(img, c, 7.0, kRed, 2);
  }

  // Whatever was drawn outside the plot area is cleaned, then the frame, the tick labels and the
  // axis labels are drawn.
  cv::rectangle(img, cv::Rect(0, 0, width, top), kWhite, cv::FILLED);
  cv::rectangle(img, cv::Rect(0, top + ph, width, height - top - ph), kWhite, cv::FILLED);
  cv::rectangle(img, cv::Rect(0, top, left, ph), kWhite, cv::FILLED);
  cv::rectangle(img, cv::Rect(left + pw, top, right, ph), kWhite, cv::FILLED);
  cv::rectangle(img, cv::Rect(left - 1, top - 1, pw + 2, ph + 2), kAxis, 1);
  for (double x = std::ceil(b.x_min / step) * step; x <= b.x_max + 1e-9; x += step) {
    const int px = static_cast<int>(std::lround(map(x, 0).x));
    const std::string s = format_metres(x);
    text(img, s, {px - text_size(s).width / 2, top + ph + 16}, kAxis);
  }
  for (double y = std::ceil(b.y_min / ystep) * ystep; y <= b.y_max + 1e-9; y += ystep) {
    const int py = static_cast<int>(std::lround(map(0, y).y));
    const std::string s = format_metres(y);
    text(img, s, {left - 6 - text_size(s).width, py + 5}, kAxis);
  }
  const std::string xlabel = "x east (m)", ylabel = "y north (m)";
  text(img, xlabel, {left + pw - text_size(xlabel).width, top + ph + 32}, kAxis);
  text(img, ylabel, {4, top > 16 ? top - 4 : top + ph + 32}, kAxis);
  if (!o.title.empty()) text(img, o.title, {left, 20}, kBlack, 0.55);

  // Scale bar, bottom left inside the plot, on a white box.
  {
    const double bar_m = nice_step(wm / 8.0);
    const int bar_px = static_cast<int>(std::lround(bar_m * ppm));
    const std::string s = format_metres(bar_m) + " m";
    const int bw = std::max(bar_px, text_size(s).width) + 16;
    const cv::Rect box(left + 8, top + ph - 38, bw, 30);
    if (box.y > top && box.x + box.width < left + pw) {
      cv::rectangle(img, box, kWhite, cv::FILLED);
      cv::rectangle(img, box, kAxis, 1);
      const int y = box.y + 22, x0 = box.x + 8;
      cv::line(img, {x0, y}, {x0 + bar_px, y}, kBlack, 2);
      cv::line(img, {x0, y - 5}, {x0, y + 1}, kBlack, 2);
      cv::line(img, {x0 + bar_px, y - 5}, {x0 + bar_px, y + 1}, kBlack, 2);
      text(img, s, {x0 + (bar_px - text_size(s).width) / 2, y - 8});
    }
  }

  // Legend.
  for (size_t i = 0; i < entries.size(); ++i) {
    const Entry& e = entries[i];
    const cv::Point at = entry_at[i];
    const int cy = at.y - 4;
    const cv::Point2d mid(at.x + swatch / 2.0, cy);
    switch (e.kind) {
      case 0: {
        const TrackStyle& s = styles[e.track];
        draw_polyline(img, {cv::Point2d(at.x, cy), cv::Point2d(at.x + swatch, cy)}, s.colour_bgr,
                      std::max(1, s.thickness_px), s.dotted);
        break;
      }
      case 1:
        cv::circle(img, Mapper::fixed(mid), static_cast<int>(7 * kOne), kTree, cv::FILLED, cv::LINE_AA, kShift);
        break;
      case 2: cv::rectangle(img, cv::Rect(at.x + 4, cy - 6, swatch - 8, 12), kBox, cv::FILLED); break;
      case 3: draw_x(img, mid, 6.0, kRed, 2); break;
      case 4: draw_start(img, mid); break;
      case 5: draw_goal(img, mid); break;
      default: break;
    }
    text(img, e.label, {at.x + swatch + 6, at.y});
  }
  return img;
}

}  // namespace depthavoid::sim
