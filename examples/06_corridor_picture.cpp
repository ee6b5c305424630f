// 06_corridor_picture — the figures of docs/algorithm.md, drawn by the library itself (paper §4.2,
// eq. 9–11, Fig. 8–9, and §4.3.3, Fig. 11).
//
//   06_corridor_picture [OUT_DIR]        (default OUT_DIR: ./out)
//
// A synthetic depth image at the paper's rig (640×480, 64° horizontal field of view, b = 0.30 m,
// camera 4 m above flat ground): a wall at 12 m with a 5 m gap, poles at 8–25 m, a tree line at
// 60 m, sky above. It writes
//   corridor_ellipses.png  the depth image (colorize_depth) with three rays and, for each, the
//                          corridor's cross-section ellipse at 8, 15 and 30 m (corridor_ellipse_px);
//   corridor_cells.png     the cells the pyramid search (test_corridor) visited for a free and a
//                          blocked ray, coloured by CellOutcome, with the cell counts against the
//                          brute force's pixel count;
//   ring_pattern.png       the ring search pattern of Fig. 11 (RingPattern, d1 = 2, d2 = 4,
//                          r1 = 5, r2 = 19), enlarged on a pixel grid;
//   frames.png             the camera frame and the FRD / FLU body frames of CameraMount
//                          (docs/usage.md).
// and prints what each corridor test found. Every corridor drawn in corridor_cells.png is also run
// through the brute force (test_corridor_brute_force); the program fails if the two disagree.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <depthavoid/depthavoid.hpp>
#include <depthavoid/viz/visualize.hpp>

namespace fs = std::filesystem;
using depthavoid::CellOutcome;
using depthavoid::CorridorQuery;
using depthavoid::CorridorResult;
using depthavoid::DepthImage;
using depthavoid::StereoGeometry;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadius = 1.5;  // m: corridor radius r (AvoiderConfig's default)
constexpr double kTau = 30.0;    // m: decision distance τ (the paper's)
constexpr int kTopLevel = 5;     // pyramid levels 0..5 (AvoiderConfig's default)

// ---- the scene ---------------------------------------------------------------------------------

constexpr double kCameraHeight = 4.0;  // m above the ground (the ground is the plane Y = +4)

struct Pole {
  double x, z, radius, height;  // m: centre X, Z; radius; height above the ground
};

// Depth of the nearest surface along the ray of pixel (x, y); +inf for sky.
double scene_depth(const StereoGeometry& g, int x, int y) {
  const double u = (x - g.cx_px) / g.focal_px, v = (y - g.cy_px) / g.focal_px;  // ray: (u, v, 1)·Z
  double best = std::numeric_limits<double>::infinity();
  auto consider = [&](double z, bool hit) {
    if (hit && z > 0 && z < best) best = z;
  };
  // Ground: Y = v·Z = H.
  if (v > 0) consider(kCameraHeight / v, true);
  // Wall at 12 m, 7 m tall, with a gap −2.5 m < X < 2.5 m.
  {
    const double z = 12.0, X = u * z, Y = v * z;
    consider(z, Y >= kCameraHeight - 7.0 && Y <= kCameraHeight && (X <= -2.5 || X >= 2.5));
  }
  // Tree line at 60 m, 12 m tall, across the whole view.
  {
    const double z = 60.0, Y = v * z;
    consider(z, Y >= kCameraHeight - 12.0 && Y <= kCameraHeight);
  }
  // Vertical poles: the ray (u·Z, Z) meets the circle around (x, z) in the ground plane.
  static const std::array<Pole, 4> poles{{
      {-4.0, 8.0, 0.25, 11.0},  // left, in front of the wall
      {4.6, 10.0, 0.25, 5.0},   // right, in front of the wall
      {-1.9, 20.0, 0.2, 9.0},   // behind the gap, just outside the central corridor
      {2.3, 25.0, 0.2, 14.0},   // behind the gap
  }};
  for (const Pole& p : poles) {
    const double a = u * u + 1.0, b = -2.0 * (u * p.x + p.z), c = p.x * p.x + p.z * p.z - p.radius * p.radius;
    const double disc = b * b - 4.0 * a * c;
    if (disc < 0) continue;
    const double z = (-b - std::sqrt(disc)) / (2.0 * a);
    const double Y = v * z;
    consider(z, Y >= kCameraHeight - p.height && Y <= kCameraHeight);
  }
  return best;
}

DepthImage make_scene(const StereoGeometry& g) {
  DepthImage depth(g.width, g.height, DepthImage::kInvalid);
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      const double z = scene_depth(g, x, y);
      // d = 16·δ, δ = b·f/Z (doffs = 0); sky is d = 0, infinitely far.
      depth.at(x, y) = std::isfinite(z)
                           ? static_cast<std::int16_t>(std::lround(DepthImage::kSubpixel * g.disparity_from_depth(z)))
                           : DepthImage::kInfinity;
    }
  }
  return depth;
}

// ---- drawing helpers ---------------------------------------------------------------------------

const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0);

// A picture of the image at `scale` canvas px per image px, with margins (image px) around it.
struct Canvas {
  cv::Mat mat;
  int scale = 2;
  int margin_x = 0, margin_y = 0;
  // Canvas position of image point (x, y) (pixel centres at integers).
  cv::Point2d at(double x, double y) const { return {scale * (x + margin_x + 0.5), scale * (y + margin_y + 0.5)}; }
};

constexpr int kShift = 4;  // sub-pixel bits for cv drawing
cv::Point fixed(const cv::Point2d& p) {
  return {static_cast<int>(std::lround(p.x * (1 << kShift))), static_cast<int>(std::lround(p.y * (1 << kShift)))};
}

void ellipse(Canvas& c, double x, double y, double ax, double ay, const cv::Scalar& colour, int thick) {
  const cv::Size axes(static_cast<int>(std::lround(c.scale * ax * (1 << kShift))),
                      static_cast<int>(std::lround(c.scale * ay * (1 << kShift))));
  cv::ellipse(c.mat, fixed(c.at(x, y)), axes, 0, 0, 360, colour, thick, cv::LINE_AA, kShift);
}

void line(Canvas& c, const cv::Point2d& a, const cv::Point2d& b, const cv::Scalar& colour, int thick) {
  cv::line(c.mat, fixed(a), fixed(b), colour, thick, cv::LINE_AA, kShift);
}

// Text with a dark outline, legible on any background.
void text(cv::Mat& m, const std::string& s, cv::Point at, double size, const cv::Scalar& colour, bool outline = true) {
  const int thick = std::max(1, static_cast<int>(std::lround(2 * size)));
  if (outline) cv::putText(m, s, at, cv::FONT_HERSHEY_SIMPLEX, size, kBlack, thick + 3, cv::LINE_AA);
  cv::putText(m, s, at, cv::FONT_HERSHEY_SIMPLEX, size, colour, thick, cv::LINE_AA);
}

// A white strip of text lines, as wide as `width`.
cv::Mat caption(const std::vector<std::string>& lines, int width, double size = 0.8) {
  const int line_h = static_cast<int>(std::lround(42 * size));
  cv::Mat strip(line_h * static_cast<int>(lines.size()) + line_h / 2, width, CV_8UC3, kWhite);
  for (size_t i = 0; i < lines.size(); ++i) {
    text(strip, lines[i], {16, line_h * static_cast<int>(i + 1)}, size, kBlack, false);
  }
  return strip;
}

std::string fmt(const char* f, double a) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, f, a);
  return buffer;
}

std::string fmt(const char* f, double a, double b) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, f, a, b);
  return buffer;
}

std::string describe(const CorridorResult& r) {
  if (r.free) {
    return std::isfinite(r.obstacle_distance_m) ? fmt("free, nearest obstacle %.1f m", r.obstacle_distance_m)
                                                : std::string("free, no obstacle in the corridor");
  }
  if (!r.evidence) return "not free: no evidence";
  return fmt("blocked by an obstacle at %.1f m", r.obstacle_distance_m);
}

// A horizontal colour bar from the library's own colour map, with ticks in metres.
cv::Mat color_bar(const StereoGeometry& g, const depthavoid::DepthColorScale& s, int width) {
  const int bar_w = width - 200, bar_h = 26, left = 40;
  DepthImage ramp(bar_w, 1);
  const double d_near = g.disparity_from_depth(s.near_m), d_far = g.disparity_from_depth(s.far_m);
  for (int k = 0; k < bar_w; ++k) {
    const double delta = d_far + (d_near - d_far) * k / (bar_w - 1.0);  // far (left) → near (right)
    ramp.at(k, 0) = static_cast<std::int16_t>(std::lround(DepthImage::kSubpixel * delta));
  }
  cv::Mat row = depthavoid::colorize_depth(ramp, g, s), bar;
  cv::resize(row, bar, {bar_w, bar_h}, 0, 0, cv::INTER_NEAREST);
  cv::Mat out(bar_h + 44, width, CV_8UC3, kWhite);
  bar.copyTo(out(cv::Rect(left, 4, bar_w, bar_h)));
  for (const double z : {6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 30.0, 60.0}) {
    const double t = (g.disparity_from_depth(z) - d_far) / (d_near - d_far);
    const int x = left + static_cast<int>(std::lround(t * (bar_w - 1)));
    cv::line(out, {x, 4 + bar_h}, {x, 10 + bar_h}, kBlack, 2);
    text(out, fmt("%.0f m", z), {x - 18, bar_h + 34}, 0.6, kBlack, false);
  }
  cv::rectangle(out, {left + bar_w + 24, 4}, {left + bar_w + 50, 4 + bar_h}, kBlack, cv::FILLED);
  text(out, "sky", {left + bar_w + 58, 4 + bar_h - 4}, 0.6, kBlack, false);
  return out;
}

// ---- (a) corridor_ellipses.png -----------------------------------------------------------------

struct Ray {
  const char* name;
  double x, y;
  cv::Scalar colour;
};

/// The pictures illustrate the paper's corridor test (§4.2, eq. 10), the library's paper model.
const depthavoid::CorridorConfig kPaperRule = [] {
  depthavoid::CorridorConfig rule;
  rule.model = depthavoid::CorridorModel::kPaper;
  return rule;
}();

CorridorQuery paper_query(const Ray& ray) { return {ray.x, ray.y, kRadius, kTau}; }

cv::Mat draw_ellipses(const DepthImage& depth, const StereoGeometry& g, const depthavoid::DepthColorScale& scale,
                      const depthavoid::DisparityPyramid& pyramid, const std::vector<Ray>& rays) {
  Canvas c;
  c.scale = 2;
  c.margin_x = 64;  // room for the parts of the ellipses beyond the image border
  c.margin_y = 20;
  const cv::Mat colour = depthavoid::colorize_depth(depth, g, scale);
  c.mat = cv::Mat((g.height + 2 * c.margin_y) * c.scale, (g.width + 2 * c.margin_x) * c.scale, CV_8UC3,
                  cv::Scalar(70, 70, 70));
  cv::Mat big;
  cv::resize(colour, big, {}, c.scale, c.scale, cv::INTER_NEAREST);
  const cv::Rect image_rect(c.margin_x * c.scale, c.margin_y * c.scale, big.cols, big.rows);
  big.copyTo(c.mat(image_rect));
  cv::rectangle(c.mat, image_rect.tl() - cv::Point(1, 1), image_rect.br(), kWhite, 1);

  std::vector<std::string> lines;
  const std::array<double, 3> depths{8.0, 15.0, 30.0};
  for (const Ray& ray : rays) {
    for (const double z : depths) {
      const Eigen::Vector2d axes = depthavoid::corridor_ellipse_px(g, ray.x, ray.y, kRadius, z);
      ellipse(c, ray.x, ray.y, axes.x(), axes.y(), kBlack, 7);
      ellipse(c, ray.x, ray.y, axes.x(), axes.y(), ray.colour, 3);
      // Label on the ellipse, 40° below the horizontal on the right (or left near the border).
      const double side = ray.x > 0.75 * g.width ? -1.0 : 1.0;
      const double angle = (side > 0 ? 40.0 : 140.0) * kPi / 180.0;
      const cv::Point2d p = c.at(ray.x + axes.x() * std::cos(angle), ray.y + axes.y() * std::sin(angle));
      const std::string label = fmt("%.0f m", z);
      const int dx = side > 0 ? 6 : -58;
      text(c.mat, label, {static_cast<int>(p.x) + dx, static_cast<int>(p.y) + 22}, 0.75, ray.colour);
    }
    // The ray pixel.
    const cv::Point2d p = c.at(ray.x, ray.y);
    cv::circle(c.mat, fixed(p), 7 << kShift, kBlack, cv::FILLED, cv::LINE_AA, kShift);
    cv::circle(c.mat, fixed(p), 5 << kShift, ray.colour, cv::FILLED, cv::LINE_AA, kShift);
    text(c.mat, ray.name, {static_cast<int>(p.x) + 10, static_cast<int>(p.y) - 10}, 0.9, ray.colour);

    const Eigen::Vector2d a8 = depthavoid::corridor_ellipse_px(g, ray.x, ray.y, kRadius, 8.0);
    const CorridorResult r = depthavoid::test_corridor(pyramid, g, kPaperRule, paper_query(ray));
    lines.push_back(std::string(ray.name) + fmt(" (%.1f, %.1f): ", ray.x, ray.y) +
                    fmt("semi-axes at 8 m a_x = %.1f px, a_y = %.1f px; ", a8.x(), a8.y()) + describe(r));
    std::printf("  ray %s (%.1f, %.1f): at 8 m a_x %.2f px, a_y %.2f px; %s (%d cells)\n", ray.name, ray.x, ray.y,
                a8.x(), a8.y(), describe(r).c_str(), r.cells_visited);
  }
  // The semi-axes of ray B at 8 m, drawn, since there they differ most.
  {
    const Ray& b = rays[1];
    const Eigen::Vector2d a = depthavoid::corridor_ellipse_px(g, b.x, b.y, kRadius, 8.0);
    line(c, c.at(b.x, b.y), c.at(b.x - a.x(), b.y), kWhite, 2);
    line(c, c.at(b.x, b.y), c.at(b.x, b.y - a.y()), kWhite, 2);
    const cv::Point2d px = c.at(b.x - 0.9 * a.x(), b.y), py = c.at(b.x, b.y - 0.88 * a.y());
    text(c.mat, "a_x", {static_cast<int>(px.x), static_cast<int>(px.y) - 10}, 0.75, kWhite);
    text(c.mat, "a_y", {static_cast<int>(py.x) + 8, static_cast<int>(py.y) + 8}, 0.75, kWhite);
  }

  std::vector<std::string> head{
      "Corridor cross-sections (eq. 10-11): r = 1.5 m, tau = 30 m; 640x480, 64 deg, b = 0.30 m, f = " +
          fmt("%.1f px", g.focal_px),
      "A pixel of depth Z is an obstacle of the corridor when it lies inside the ellipse of Z; the ellipse shrinks as "
      "1/Z."};
  head.insert(head.end(), lines.begin(), lines.end());
  cv::Mat out;
  cv::vconcat(std::vector<cv::Mat>{c.mat, color_bar(g, scale, c.mat.cols), caption(head, c.mat.cols, 0.75)}, out);
  return out;
}

// ---- (b) corridor_cells.png --------------------------------------------------------------------

struct VisitedCell {
  int level, i, j;
  CellOutcome outcome;
};

cv::Scalar outcome_colour(CellOutcome o) {
  switch (o) {
    case CellOutcome::kSplit: return {0, 215, 255};       // yellow
    case CellOutcome::kOutside: return {235, 235, 235};   // light grey
    case CellOutcome::kNotNearer: return {255, 170, 40};  // blue
    case CellOutcome::kInside: return {255, 40, 255};     // magenta
  }
  return kWhite;
}

const char* outcome_name(CellOutcome o) {
  switch (o) {
    case CellOutcome::kSplit: return "split";
    case CellOutcome::kOutside: return "outside";
    case CellOutcome::kNotNearer: return "not nearer";
    case CellOutcome::kInside: return "inside";
  }
  return "?";
}

// A part `roi` of the image, `scale` canvas px per image px.
struct View {
  cv::Rect roi;
  int scale = 1;
  // Canvas position of image point (x, y) (pixel centres at integers).
  cv::Point2d at(double x, double y) const { return {scale * (x - roi.x + 0.5), scale * (y - roi.y + 0.5)}; }
  // Canvas corner of the pixel grid line left of column x, above row y.
  cv::Point corner(int x, int y) const { return {scale * (x - roi.x), scale * (y - roi.y)}; }
};

// The dimmed depth image under `view` with the visited cells, coarse first: decided cells
// filled (translucent), every cell outlined; then the ellipses at the given depths.
cv::Mat render_cells(const cv::Mat& colour, const View& view, const std::vector<VisitedCell>& cells,
                     const StereoGeometry& g, const Ray& ray, const std::vector<std::pair<double, cv::Scalar>>& rings,
                     int line_thick) {
  cv::Mat dim = colour(view.roi) * 0.5, m;
  cv::resize(dim, m, {}, view.scale, view.scale, cv::INTER_NEAREST);
  std::vector<VisitedCell> order = cells;
  std::stable_sort(order.begin(), order.end(),
                   [](const VisitedCell& a, const VisitedCell& b) { return a.level > b.level; });
  auto rect = [&](const VisitedCell& v) {
    const int side = 1 << v.level;
    return cv::Rect(view.corner(v.i * side, v.j * side), view.corner((v.i + 1) * side, (v.j + 1) * side));
  };
  cv::Mat fill = m.clone();
  for (const VisitedCell& v : order) {
    if (v.outcome != CellOutcome::kSplit) cv::rectangle(fill, rect(v), outcome_colour(v.outcome), cv::FILLED);
  }
  cv::addWeighted(m, 0.45, fill, 0.55, 0.0, m);
  for (const VisitedCell& v : order) {
    const cv::Rect r = rect(v);
    const int t = v.outcome == CellOutcome::kSplit ? 2 * line_thick : line_thick;
    cv::rectangle(m, r.tl(), r.br() - cv::Point(1, 1), outcome_colour(v.outcome), t);
  }
  for (const auto& [z, col] : rings) {
    const Eigen::Vector2d a = depthavoid::corridor_ellipse_px(g, ray.x, ray.y, kRadius, z);
    const cv::Size axes(static_cast<int>(std::lround(view.scale * a.x() * (1 << kShift))),
                        static_cast<int>(std::lround(view.scale * a.y() * (1 << kShift))));
    cv::ellipse(m, fixed(view.at(ray.x, ray.y)), axes, 0, 0, 360, kBlack, 3 * line_thick + 2, cv::LINE_AA, kShift);
    cv::ellipse(m, fixed(view.at(ray.x, ray.y)), axes, 0, 0, 360, col, 3 * line_thick, cv::LINE_AA, kShift);
  }
  return m;
}

// One panel: the part of the depth image around the ray, enlarged, with the visited cells and
// an inset that zooms into the first cell found inside.
cv::Mat cells_panel(const DepthImage& depth, const StereoGeometry& g, const depthavoid::DepthColorScale& scale,
                    const depthavoid::DisparityPyramid& pyramid, const Ray& ray, const View& view,
                    std::vector<std::string>& lines) {
  std::vector<VisitedCell> cells;
  const CorridorQuery q = paper_query(ray);
  const CorridorResult r =
      depthavoid::test_corridor(pyramid, g, kPaperRule, q, [&](int level, int i, int j, CellOutcome o) {
        cells.push_back({level, i, j, o});
      });
  const CorridorResult brute = depthavoid::test_corridor_brute_force(depth, g, kPaperRule, q);
  if (brute.free != r.free || (r.free && brute.obstacle_distance_m != r.obstacle_distance_m)) {
    throw std::runtime_error("pyramid search and brute force disagree on ray " + std::string(ray.name));
  }

  const cv::Scalar tau_colour(60, 230, 60);
  std::vector<std::pair<double, cv::Scalar>> rings{{kTau, tau_colour}};
  const bool show_obstacle = r.evidence && std::isfinite(r.obstacle_distance_m);
  if (show_obstacle) rings.emplace_back(r.obstacle_distance_m, kWhite);
  const cv::Mat colour = depthavoid::colorize_depth(depth, g, scale);
  cv::Mat m = render_cells(colour, view, cells, g, ray, rings, 1);

  // Labels of the ellipses: τ up right, the obstacle down right.
  auto label = [&](double z, double angle_deg, const cv::Scalar& col, const std::string& s) {
    const Eigen::Vector2d a = depthavoid::corridor_ellipse_px(g, ray.x, ray.y, kRadius, z);
    const double t = angle_deg * kPi / 180.0;
    const cv::Point2d p = view.at(ray.x + a.x() * std::cos(t), ray.y - a.y() * std::sin(t));
    text(m, s, {static_cast<int>(p.x) + 8, static_cast<int>(p.y) + (angle_deg > 0 ? -6 : 24)}, 0.75, col);
  };
  label(kTau, 45, tau_colour, "tau = 30 m");
  if (show_obstacle) label(r.obstacle_distance_m, 110, kWhite, fmt("%.1f m", r.obstacle_distance_m));
  const cv::Point2d p = view.at(ray.x, ray.y);
  cv::drawMarker(m, p, kBlack, cv::MARKER_CROSS, 30, 6);
  cv::drawMarker(m, p, ray.colour, cv::MARKER_CROSS, 30, 3);

  // Inset: the 16×16 px around the first cell found inside (on the 4 px grid), ×16.
  auto first_inside =
      std::find_if(cells.begin(), cells.end(), [](const VisitedCell& v) { return v.outcome == CellOutcome::kInside; });
  if (first_inside != cells.end()) {
    const int block = 16, zoom = 16;
    const int half_cell = (1 << first_inside->level) / 2;
    const int bx =
        std::clamp(((first_inside->i << first_inside->level) + half_cell - block / 2) / 4 * 4, 0, g.width - block);
    const int by =
        std::clamp(((first_inside->j << first_inside->level) + half_cell - block / 2) / 4 * 4, 0, g.height - block);
    const View inset_view{cv::Rect(bx, by, block, block), zoom};
    cv::Mat inset = render_cells(colour, inset_view, cells, g, ray, rings, 2);
    cv::rectangle(inset, {0, 0}, {inset.cols - 1, inset.rows - 1}, kWhite, 3);
    // Where it goes: the corner of the panel away from the ray.
    const int ix = p.x < m.cols / 2.0 ? m.cols - inset.cols - 12 : 12;
    const int iy = m.rows - inset.rows - 12;
    const cv::Rect src(view.corner(bx, by), view.corner(bx + block, by + block));
    cv::rectangle(m, src, kWhite, 2);
    const cv::Point src_near(ix > src.x ? src.x + src.width : src.x, src.y + src.height);
    const cv::Point dst_near(ix > src.x ? ix : ix + inset.cols, iy);
    cv::line(m, src_near, dst_near, kWhite, 1, cv::LINE_AA);
    inset.copyTo(m(cv::Rect(ix, iy, inset.cols, inset.rows)));
    const std::string zoomed =
        fmt("pixels %.0f..%.0f", bx, bx + block - 1.0) + fmt(" x %.0f..%.0f, x16", by, by + block - 1.0);
    const int tw = cv::getTextSize(zoomed, cv::FONT_HERSHEY_SIMPLEX, 0.6, 1, nullptr).width;
    text(m, zoomed, {std::min(ix, m.cols - tw - 12), iy - 10}, 0.6, kWhite);
  }

  std::array<int, 4> count{0, 0, 0, 0};
  for (const VisitedCell& v : cells) ++count[static_cast<size_t>(v.outcome)];
  const std::string title = std::string("ray ") + ray.name + fmt(" (%.1f, %.1f): ", ray.x, ray.y) + describe(r);
  cv::rectangle(m, {0, 0}, {m.cols, 40}, kBlack, cv::FILLED);
  text(m, title, {10, 29}, 0.8, kWhite);

  const int pixels = depth.width() * depth.height();
  lines.push_back(std::string("ray ") + ray.name + ": " + std::to_string(r.cells_visited) + " cells visited (" +
                  std::to_string(count[static_cast<size_t>(CellOutcome::kSplit)]) + " split, " +
                  std::to_string(count[static_cast<size_t>(CellOutcome::kOutside)]) + " outside, " +
                  std::to_string(count[static_cast<size_t>(CellOutcome::kNotNearer)]) + " not nearer, " +
                  std::to_string(count[static_cast<size_t>(CellOutcome::kInside)]) + " inside) against " +
                  std::to_string(pixels) + " pixels tested by the brute force; the same answer");
  std::printf("  ray %s: %s; %d cells (split %d, outside %d, not nearer %d, inside %d) vs %d px brute force\n",
              ray.name, describe(r).c_str(), r.cells_visited, count[static_cast<size_t>(CellOutcome::kSplit)],
              count[static_cast<size_t>(CellOutcome::kOutside)], count[static_cast<size_t>(CellOutcome::kNotNearer)],
              count[static_cast<size_t>(CellOutcome::kInside)], pixels);
  return m;
}

cv::Mat draw_cells(const DepthImage& depth, const StereoGeometry& g, const depthavoid::DepthColorScale& scale,
                   const depthavoid::DisparityPyramid& pyramid, const Ray& free_ray, const Ray& blocked_ray) {
  std::vector<std::string> lines;
  // Views of 320×240 px around each ray, aligned to the top-level cells, 3× enlarged.
  auto view_of = [&](const Ray& r) {
    const int w = 320, h = 240, unit = 1 << kTopLevel;
    int x0 = static_cast<int>(std::lround(r.x - w / 2.0)) / unit * unit;
    int y0 = static_cast<int>(std::lround(r.y - h / 2.0)) / unit * unit;
    x0 = std::clamp(x0, 0, g.width - w);
    y0 = std::clamp(y0, 0, g.height - h);
    return View{cv::Rect(x0, y0, w, h), 3};
  };
  const cv::Mat a = cells_panel(depth, g, scale, pyramid, free_ray, view_of(free_ray), lines);
  const cv::Mat b = cells_panel(depth, g, scale, pyramid, blocked_ray, view_of(blocked_ray), lines);
  cv::Mat gap(a.rows, 16, CV_8UC3, kWhite), panels;
  cv::hconcat(std::vector<cv::Mat>{a, gap, b}, panels);

  // Legend of the outcomes.
  cv::Mat legend(60, panels.cols, CV_8UC3, kWhite);
  int x = 16;
  for (const CellOutcome o :
       {CellOutcome::kSplit, CellOutcome::kOutside, CellOutcome::kNotNearer, CellOutcome::kInside}) {
    cv::rectangle(legend, {x, 16}, {x + 34, 44}, outcome_colour(o), cv::FILLED);
    cv::rectangle(legend, {x, 16}, {x + 34, 44}, kBlack, 1);
    text(legend, outcome_name(o), {x + 44, 40}, 0.8, kBlack, false);
    x += 260;
  }
  text(legend, "ellipses: corridor at tau and at the nearest obstacle found", {x, 40}, 0.8, kBlack, false);

  std::vector<std::string> head{
      "Pyramid search of test_corridor (sec. 4.2, Fig. 9): every visited cell of levels 5 (32 px) ... 0, coloured by "
      "its CellOutcome;",
      "the depth image is dimmed. Views of 320x240 px around each ray, 3x enlarged. r = 1.5 m, tau = 30 m."};
  head.insert(head.end(), lines.begin(), lines.end());
  cv::Mat out;
  cv::vconcat(std::vector<cv::Mat>{panels, legend, caption(head, panels.cols, 0.8)}, out);
  return out;
}

// ---- (c) ring_pattern.png ----------------------------------------------------------------------

cv::Mat draw_ring(const depthavoid::RingPattern& ring) {
  const depthavoid::RingConfig& cfg = ring.config();
  const int reach = static_cast<int>(std::ceil(cfg.step2_radius_px)) + 1;  // offsets −reach..reach
  const int n = 2 * reach + 1, cell = 18, margin = 70;
  const int size = n * cell + 2 * margin;
  cv::Mat m(size, size, CV_8UC3, kWhite);
  auto cell_rect = [&](int dx, int dy) {
    return cv::Rect(margin + (dx + reach) * cell, margin + (dy + reach) * cell, cell, cell);
  };
  const cv::Scalar step1(0, 120, 255), step2(30, 30, 30), grid(210, 210, 210);
  for (const depthavoid::Candidate& o : ring.offsets(2)) {
    cv::rectangle(m, cell_rect(static_cast<int>(o.x_px), static_cast<int>(o.y_px)), step2, cv::FILLED);
  }
  for (const depthavoid::Candidate& o : ring.offsets(1)) {
    cv::rectangle(m, cell_rect(static_cast<int>(o.x_px), static_cast<int>(o.y_px)), step1, cv::FILLED);
  }
  for (int k = 0; k <= n; ++k) {
    const int p = margin + k * cell;
    cv::line(m, {p, margin}, {p, margin + n * cell}, grid, 1);
    cv::line(m, {margin, p}, {margin + n * cell, p}, grid, 1);
  }
  // The centre (x_{t−1}, y_{t−1}) and the circles r1, r2 around it.
  const cv::Point2d centre(margin + (reach + 0.5) * cell, margin + (reach + 0.5) * cell);
  const cv::Rect c0 = cell_rect(0, 0);
  cv::rectangle(m, c0, kBlack, 3);
  cv::line(m, c0.tl(), c0.br(), kWhite, 2);
  cv::line(m, {c0.x + c0.width, c0.y}, {c0.x, c0.y + c0.height}, kWhite, 2);
  const cv::Scalar r_colour(200, 60, 0);
  for (const double r : {cfg.step1_radius_px, cfg.step2_radius_px}) {
    const int axes = static_cast<int>(std::lround(r * cell * (1 << kShift)));
    cv::circle(m, fixed(centre), axes, r_colour, 2, cv::LINE_AA, kShift);
  }
  // r1's label in row −3 right of the circle (no candidate there), r2's outside its circle.
  auto label_at = [&](double dx, double dy, const std::string& s) {
    const cv::Point p(static_cast<int>(centre.x + dx * cell), static_cast<int>(centre.y + dy * cell));
    const cv::Size ts = cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, 0.7, 2, nullptr);
    cv::rectangle(m, p + cv::Point(-3, 4), p + cv::Point(ts.width + 3, -ts.height - 3), kWhite, cv::FILLED);
    text(m, s, p, 0.7, r_colour, false);
  };
  label_at(5.2, -2.55, fmt("r1 = %.0f", cfg.step1_radius_px));
  label_at(0.72 * cfg.step2_radius_px, -0.72 * cfg.step2_radius_px - 0.4, fmt("r2 = %.0f", cfg.step2_radius_px));
  // Axis ticks every 4 px of offset.
  for (int k = -reach; k <= reach; ++k) {
    if (k % 4 != 0) continue;
    const std::string s = std::to_string(k);
    const int x = margin + (k + reach) * cell + cell / 2;
    text(m, s, {x - 6 * static_cast<int>(s.size()), margin - 12}, 0.5, kBlack, false);
    text(m, s, {margin - 14 - 10 * static_cast<int>(s.size()), x + 6}, 0.5, kBlack, false);
  }
  text(m, "x - x(t-1)", {size / 2 - 50, margin - 36}, 0.6, kBlack, false);
  {
    cv::Mat label(28, 140, CV_8UC3, kWhite), turned;
    text(label, "y - y(t-1)", {4, 20}, 0.6, kBlack, false);
    cv::rotate(label, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
    turned.copyTo(m(cv::Rect(2, size / 2 - turned.rows / 2, turned.cols, turned.rows)));
  }

  const std::vector<std::string> lines{
      "Ring search around the previous target (sec. 4.3.3, Fig. 11), RingPattern:",
      fmt("orange: step 1, eq. 16 (d1 = %.0f, within r1): ", cfg.step1_spacing_px) +
          std::to_string(ring.offsets(1).size()) + " pixels",
      fmt("black: step 2, eq. 17 (d2 = %.0f, r1 < distance <= r2): ", cfg.step2_spacing_px) +
          std::to_string(ring.offsets(2).size()) + " pixels",
      "crossed: the previous target (x(t-1), y(t-1)), itself a step-1", "candidate; grid: image pixels"};
  std::printf("  ring: step 1 %zu pixels, step 2 %zu pixels\n", ring.offsets(1).size(), ring.offsets(2).size());
  cv::Mat out;
  cv::vconcat(m, caption(lines, m.cols, 0.7), out);
  return out;
}

// The frames of usage.md: the camera frame (x right, y down, z forward, the depth image's and
// eq. 9's) and the two body frames of CameraMount, FRD (PX4) and FLU (ROS REP 103), drawn from
// behind and above a vehicle flying into the picture, in an oblique projection of a world with
// X forward, Y left, Z up.
cv::Mat draw_frames() {
  const int w = 1260, h = 600, panel = w / 3;
  cv::Mat m(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const auto project = [](const Eigen::Vector3d& p, const cv::Point2d& origin) {
    // forward goes up-right into the picture, left goes left, up goes up
    return cv::Point2d(origin.x + 95 * p.x() * 0.55 - 95 * p.y(), origin.y - 95 * p.z() - 95 * p.x() * 0.45);
  };
  struct Axis {
    Eigen::Vector3d direction;  // in the world (X forward, Y left, Z up)
    std::string label;
    cv::Scalar colour;
  };
  const cv::Scalar red(40, 40, 220), green(40, 160, 40), blue(200, 90, 30), grey(150, 150, 150);
  const std::vector<std::pair<std::string, std::vector<Axis>>> frames{
      {"camera: x right, y down, z forward",
       {{{0, -1, 0}, "x", red}, {{0, 0, -1}, "y", green}, {{1, 0, 0}, "z (optical axis)", blue}}},
      {"FRD body (PX4): forward_looking_frd",
       {{{1, 0, 0}, "x forward", red}, {{0, -1, 0}, "y right", green}, {{0, 0, -1}, "z down", blue}}},
      {"FLU body (ROS): forward_looking_flu",
       {{{1, 0, 0}, "x forward", red}, {{0, 1, 0}, "y left", green}, {{0, 0, 1}, "z up", blue}}},
  };
  for (size_t k = 0; k < frames.size(); ++k) {
    const cv::Point2d origin(panel * static_cast<double>(k) + panel * 0.5, h * 0.42);
    // A ground grid for depth perception, and the flight direction.
    for (int i = -2; i <= 2; ++i) {
      cv::line(m, project({-0.6, i * 0.5, -1.9}, origin), project({1.6, i * 0.5, -1.9}, origin),
               cv::Scalar(225, 225, 225), 1, cv::LINE_AA);
    }
    for (const Axis& a : frames[k].second) {
      const cv::Point2d tip = project(a.direction * 1.15, origin);
      cv::arrowedLine(m, origin, tip, a.colour, 3, cv::LINE_AA, 0, 0.12);
      const int width = cv::getTextSize(a.label, cv::FONT_HERSHEY_SIMPLEX, 0.6, 1, nullptr).width;
      const int x = tip.x < origin.x - 1 ? static_cast<int>(tip.x) - width - 10 : static_cast<int>(tip.x) + 8;
      const int y = tip.y > origin.y + 1 ? static_cast<int>(tip.y) + 22 : static_cast<int>(tip.y) - 6;
      text(m, a.label, cv::Point(x, y), 0.6, a.colour, false);
    }
    cv::circle(m, origin, 5, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
    text(m, frames[k].first, cv::Point(static_cast<int>(panel * k) + 12, 36), 0.55, cv::Scalar(0, 0, 0), false);
    cv::arrowedLine(m, project({-0.6, 0, -1.9}, origin), project({1.6, 0, -1.9}, origin), grey, 2, cv::LINE_AA, 0,
                    0.06);
    text(m, "flight", project({1.65, -0.1, -1.9}, origin), 0.5, grey, false);
  }
  text(m, "target_vehicle is in the body frame the mount names: 30 m ahead of a level camera is (0, 0, 30) in camera",
       cv::Point(20, h - 50), 0.55, cv::Scalar(0, 0, 0), false);
  text(m, "axes (no mount), (30, 0, 0) in FRD and in FLU. Gravity is +z in FRD, -z in FLU, +y in the level camera.",
       cv::Point(20, h - 25), 0.55, cv::Scalar(0, 0, 0), false);
  return m;
}

void write_image(const fs::path& path, const cv::Mat& image) {
  if (!cv::imwrite(path.string(), image)) throw std::runtime_error("cannot write '" + path.string() + "'");
  std::printf("  wrote %s (%dx%d)\n", path.c_str(), image.cols, image.rows);
}

}  // namespace

int main(int argc, char** argv) try {
  const fs::path out_dir = argc > 1 ? argv[1] : "out";
  fs::create_directories(out_dir);

  const StereoGeometry g = StereoGeometry::from_fov(640, 480, 64.0 * kPi / 180.0, 0.30);
  const DepthImage depth = make_scene(g);
  const depthavoid::DisparityPyramid pyramid(depth, kTopLevel);
  const depthavoid::DepthColorScale scale{6.0, 70.0};
  std::printf("depthavoid %s: synthetic scene %dx%d, f = %.2f px, b = %.2f m\n", depthavoid::kVersion, g.width,
              g.height, g.focal_px, g.baseline_m);

  const std::vector<Ray> rays{
      {"A", g.cx_px, g.cy_px, cv::Scalar(255, 255, 255)},  // straight on, through the gap
      {"B", 590.0, g.cy_px, cv::Scalar(255, 90, 255)},     // far right: a_x > a_y
      {"C", 150.0, 330.0, cv::Scalar(255, 230, 80)},       // low left, on the wall
  };
  write_image(out_dir / "corridor_ellipses.png", draw_ellipses(depth, g, scale, pyramid, rays));
  write_image(out_dir / "corridor_cells.png", draw_cells(depth, g, scale, pyramid, rays[0], rays[2]));
  write_image(out_dir / "ring_pattern.png", draw_ring(depthavoid::RingPattern(depthavoid::RingConfig{})));
  write_image(out_dir / "frames.png", draw_frames());
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
