// Pictures (visualize.hpp).

#include "depthavoid/viz/visualize.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/selectors/quadtree.hpp"

namespace depthavoid {
namespace {

const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGreen(60, 200, 60), kRed(40, 40, 230), kYellow(0, 220, 255);

cv::Mat to_bgr(const cv::Mat& image) {
  cv::Mat out;
  if (image.channels() == 1) {
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, out, cv::COLOR_BGRA2BGR);
  } else {
    out = image.clone();
  }
  return out;
}

void label(cv::Mat& panel, const std::string& text) {
  const double scale = std::max(0.5, panel.cols / 900.0);
  const int thick = std::max(1, static_cast<int>(std::lround(scale * 1.5)));
  int base = 0;
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base);
  cv::rectangle(panel, {0, 0}, {size.width + 12, size.height + base + 10}, kBlack, cv::FILLED);
  cv::putText(panel, text, {6, size.height + 5}, cv::FONT_HERSHEY_SIMPLEX, scale, kWhite, thick, cv::LINE_AA);
}

std::string fmt(const char* f, double a) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, f, a);
  return buffer;
}

// A scale every drawing can use: near finite and > 0, far finite and > near (the defaults of
// DepthColorScale otherwise), so that no loop or conversion below meets inf or NaN.
DepthColorScale sane(DepthColorScale s) {
  constexpr double kLargest = 1e9;  // m
  if (!(s.near_m > 0 && s.near_m <= kLargest)) s = DepthColorScale{};
  if (!(s.far_m > s.near_m && s.far_m <= 2 * kLargest)) s.far_m = 2 * s.near_m;
  return s;
}

// t in [0, 1] of disparity d between far (0) and near (1); NaN is 0.
double scale_position(double d, double d_near, double d_far) {
  const double t = (d - d_far) / std::max(1e-9, d_near - d_far);
  return t >= 0 ? std::min(t, 1.0) : 0.0;
}

// The smallest colour bar: shorter pictures (images of few rows) are padded to it.
constexpr int kMinBarHeight = 120;

// A vertical colour bar labelled in metres, `height` >= kMinBarHeight rows.
cv::Mat color_bar(const DepthColorScale& scale, const StereoGeometry& g, int height) {
  const DepthColorScale s = sane(scale);
  height = std::max(height, kMinBarHeight);
  const int width = 150, bar_w = 30, margin = 20;
  cv::Mat bar(height, width, CV_8UC3, kWhite);
  const double d_near = g.disparity_from_depth(s.near_m), d_far = g.disparity_from_depth(s.far_m);
  cv::Mat ramp(height - 2 * margin, 1, CV_8UC1);
  for (int r = 0; r < ramp.rows; ++r)
    ramp.at<std::uint8_t>(r) = static_cast<std::uint8_t>(255 - r * 255 / std::max(1, ramp.rows - 1));
  cv::Mat coloured;
  cv::applyColorMap(ramp, coloured, cv::COLORMAP_TURBO);
  cv::resize(coloured, coloured, {bar_w, ramp.rows}, 0, 0, cv::INTER_NEAREST);
  coloured.copyTo(bar(cv::Rect(10, margin, bar_w, ramp.rows)));
  // Ticks at round depths between near and far: at most 8 steps of 0.1 m ... 500 m, or of a
  // power of ten for a larger range; at most 16 ticks whatever the values.
  const double range = s.far_m - s.near_m;
  const double steps[] = {0.1, 0.2, 0.25, 0.5, 1, 2, 5, 10, 20, 25, 50, 100, 200, 500};
  double step = 0;
  for (double st : steps) {
    if (range / st <= 8) {
      step = st;
      break;
    }
  }
  if (step == 0) step = std::pow(10.0, std::ceil(std::log10(range / 8)));
  const double z0 = std::ceil(s.near_m / step) * step;
  for (int k = 0; k < 16; ++k) {
    const double z = z0 + k * step;
    if (!(z <= s.far_m + 1e-9)) break;
    const double d = g.disparity_from_depth(z);
    const double t = scale_position(d, d_near, d_far);  // 1 near (top), 0 far
    const int y = margin + static_cast<int>(std::lround((1.0 - t) * (ramp.rows - 1)));
    cv::line(bar, {10 + bar_w, y}, {16 + bar_w, y}, kBlack, 1);
    cv::putText(bar,
                fmt(step < 1  ? "%.2f m"
                    : z < 1e5 ? "%.0f m"
                              : "%.3g m",
                    z),
                {20 + bar_w, y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kBlack, 1, cv::LINE_AA);
  }
  cv::putText(bar, "depth", {6, margin - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kBlack, 1, cv::LINE_AA);
  cv::putText(bar, "white: invalid", {4, height - 24}, cv::FONT_HERSHEY_SIMPLEX, 0.38, kBlack, 1, cv::LINE_AA);
  cv::putText(bar, "black: infinitely far", {4, height - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.38, kBlack, 1, cv::LINE_AA);
  return bar;
}

// The corridor's cross-section at depth z; not drawn when its axes are not finite or reach far
// beyond the picture (cv::ellipse takes fixed-point int coordinates).
void draw_corridor(cv::Mat& panel, const StereoGeometry& g, double x, double y, double r, double z,
                   const cv::Scalar& colour, int thick) {
  const Eigen::Vector2d axes = corridor_ellipse_px(g, x, y, r, z);
  // cv::ellipse draws in 16.16 fixed point: coordinates stay well below 2^15.
  const double limit = std::min(16000.0, 64.0 * std::max(panel.cols, panel.rows));
  if (!(axes.x() >= 0 && axes.x() <= limit && axes.y() >= 0 && axes.y() <= limit)) return;
  if (!(std::abs(x) <= limit && std::abs(y) <= limit)) return;
  cv::ellipse(panel, cv::Point2d(x, y), cv::Size2d(axes.x(), axes.y()), 0, 0, 360, colour, thick, cv::LINE_AA);
}

}  // namespace

DepthColorScale color_scale_for(const DepthImage& depth, const StereoGeometry& g) {
  std::vector<std::int16_t> values;
  values.reserve(static_cast<size_t>(depth.width()) * static_cast<size_t>(depth.height()));
  for (int y = 0; y < depth.height(); ++y) {
    const std::int16_t* r = depth.row(y);
    for (int x = 0; x < depth.width(); ++x) {
      if (r[x] > 0) values.push_back(r[x]);
    }
  }
  DepthColorScale s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  const auto at = [&](double q) { return values[static_cast<size_t>(q * static_cast<double>(values.size() - 1))]; };
  s.near_m = g.depth_from_disparity(DepthImage::disparity_px(at(0.98)));
  s.far_m = g.depth_from_disparity(DepthImage::disparity_px(at(0.02)));
  // Every disparity beyond infinity (δ + doffs <= 0 with a negative doffs): the default scale.
  if (!std::isfinite(s.near_m) || !(s.near_m > 0)) return DepthColorScale{};
  if (!std::isfinite(s.far_m) || s.far_m <= s.near_m * 1.05) s.far_m = s.near_m * 2;
  return sane(s);
}

cv::Mat colorize_depth(const DepthImage& depth, const StereoGeometry& g, const DepthColorScale& scale) {
  const DepthColorScale s = sane(scale);
  const double d_near = g.disparity_from_depth(s.near_m), d_far = g.disparity_from_depth(s.far_m);
  cv::Mat index(depth.height(), depth.width(), CV_8UC1);
  for (int y = 0; y < depth.height(); ++y) {
    const std::int16_t* r = depth.row(y);
    std::uint8_t* o = index.ptr<std::uint8_t>(y);
    for (int x = 0; x < depth.width(); ++x) {
      const double t = scale_position(DepthImage::disparity_px(r[x]), d_near, d_far);
      o[x] = static_cast<std::uint8_t>(std::lround(255.0 * t));
    }
  }
  cv::Mat out;
  cv::applyColorMap(index, out, cv::COLORMAP_TURBO);
  for (int y = 0; y < depth.height(); ++y) {
    const std::int16_t* r = depth.row(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < depth.width(); ++x) {
      if (r[x] < 0) o[x] = cv::Vec3b(255, 255, 255);
      if (r[x] == 0) o[x] = cv::Vec3b(0, 0, 0);
    }
  }
  return out;
}

cv::Mat render_chain(const cv::Mat& left, const DepthImage& raw, const ObstacleAvoider& avoider,
                     const Decision& decision) {
  const StereoGeometry& g = avoider.geometry();
  const AvoiderConfig& cfg = avoider.config();
  const DepthImage& filtered = avoider.filtered_depth();
  const DepthColorScale scale = color_scale_for(filtered, g);
  const int thick = std::max(1, g.width / 320);

  cv::Mat a = to_bgr(left);
  cv::Mat b = colorize_depth(raw, g, scale);
  cv::Mat c = colorize_depth(filtered, g, scale);

  // (d) dark regions: the quadtree cells, whether or not the decision needed them.
  std::vector<Candidate> dark = avoider.dark_cells();
  if (dark.empty())
    quadtree_candidates(avoider.pyramid(), g, cfg.corridor.decision_distance_m, cfg.selection.quadtree, dark);
  cv::Mat d = c.clone();
  d *= 0.45;
  for (const Candidate& cell : dark) {
    const double half = 0.5 * (1 << cell.level);
    cv::rectangle(d, cv::Point2d(cell.x_px - half + 0.5, cell.y_px - half + 0.5),
                  cv::Point2d(cell.x_px + half - 0.5, cell.y_px + half - 0.5), kYellow, 1);
  }

  // (e) corridors: every dark region's, plus those the decision steps tested.
  cv::Mat e = c.clone();
  e *= 0.45;
  int kept = 0, rejected = 0, unseen = 0;
  auto mark = [&](double x, double y, bool free, bool seen) {
    const cv::Point2d p(x, y);
    const int s = 3 * thick;
    if (free) {
      cv::circle(e, p, s, kGreen, thick, cv::LINE_AA);
      ++kept;
    } else if (!seen) {  // not observed enough: a gray square
      cv::rectangle(e, p + cv::Point2d(-s, -s), p + cv::Point2d(s, s), cv::Scalar(170, 170, 170), thick, cv::LINE_AA);
      ++unseen;
    } else {
      cv::line(e, p + cv::Point2d(-s, -s), p + cv::Point2d(s, s), kRed, thick, cv::LINE_AA);
      cv::line(e, p + cv::Point2d(-s, s), p + cv::Point2d(s, -s), kRed, thick, cv::LINE_AA);
      ++rejected;
    }
  };
  for (const Candidate& cell : dark) {
    const CorridorResult r = test_corridor(avoider.pyramid(), g, avoider.query_for(cell.x_px, cell.y_px));
    mark(cell.x_px, cell.y_px, r.free, r.seen);
  }
  for (const TestedCorridor& t : avoider.tested_corridors()) {
    if (t.step != DecisionSource::kQuadtree) mark(t.x_px, t.y_px, t.free, t.seen);
  }

  // (f) the decision.
  cv::Mat f = a.clone();
  std::string headline;
  if (decision.hover()) {
    f *= 0.6;
    headline = std::string("HOVER, yaw ") + to_string(decision.yaw_hint);
    const double fs = std::max(1.5, g.width / 200.0);
    int base = 0;
    const cv::Size ts = cv::getTextSize("HOVER", cv::FONT_HERSHEY_DUPLEX, fs, 3 * thick, &base);
    cv::putText(f, "HOVER", {(g.width - ts.width) / 2, (g.height + ts.height) / 2}, cv::FONT_HERSHEY_DUPLEX, fs, kRed,
                3 * thick, cv::LINE_AA);
    if (decision.yaw_hint != YawHint::kNone) {
      const int y = g.height / 2 + ts.height + 20 * thick;
      const int dir = decision.yaw_hint == YawHint::kLeft ? -1 : 1;
      cv::arrowedLine(f, {g.width / 2, y}, {g.width / 2 + dir * g.width / 4, y}, kYellow, 2 * thick, cv::LINE_AA, 0,
                      0.2);
    }
  } else {
    const double x = decision.pixel.x(), y = decision.pixel.y();
    const CorridorQuery q = avoider.query_for(x, y);
    draw_corridor(f, g, x, y, q.radius_m, q.decision_distance_m, kGreen, 2 * thick);
    const int s = 8 * thick;
    cv::line(f, cv::Point2d(x - s, y), cv::Point2d(x + s, y), kGreen, 2 * thick, cv::LINE_AA);
    cv::line(f, cv::Point2d(x, y - s), cv::Point2d(x, y + s), kGreen, 2 * thick, cv::LINE_AA);
    headline = std::string("target by ") + to_string(decision.source);
  }

  label(a, "(a) left image");
  label(b, "(b) raw depth");
  label(c, "(c) filtered: " + std::to_string(decision.counts.specks_removed) + " speck px, " +
               std::to_string(decision.counts.sky_pixels) + " sky px");
  label(d, "(d) dark regions: " + std::to_string(dark.size()));
  label(e,
        "(e) corridors: " + std::to_string(kept) + " free, " + std::to_string(rejected) + " blocked" +
            (cfg.corridor.model == CorridorModel::kSafe ? ", " + std::to_string(unseen) + " unseen" : std::string()));
  label(f, "(f) " + headline);

  cv::Mat top, bottom, grid;
  cv::hconcat(std::vector<cv::Mat>{a, b, c}, top);
  cv::hconcat(std::vector<cv::Mat>{d, e, f}, bottom);
  cv::vconcat(top, bottom, grid);
  cv::Mat bar = color_bar(scale, g, grid.rows);
  if (bar.rows > grid.rows) {  // an image of few rows: the panels padded to the bar's height
    cv::copyMakeBorder(grid, grid, 0, bar.rows - grid.rows, 0, 0, cv::BORDER_CONSTANT, kWhite);
  }
  cv::Mat picture;
  cv::hconcat(grid, bar, picture);

  // The decision as text under the panels.
  std::vector<std::string> lines;
  std::string l1 = "decision: " + std::string(to_string(decision.source));
  if (!decision.hover()) {
    l1 += "  pixel (" + fmt("%.1f", decision.pixel.x()) + ", " + fmt("%.1f", decision.pixel.y()) + ")";
    l1 += "  target_camera (" + fmt("%.2f", decision.target_cam.x()) + ", " + fmt("%.2f", decision.target_cam.y()) +
          ", " + fmt("%.2f", decision.target_cam.z()) + ") m";
    l1 += "  free distance " + (std::isfinite(decision.free_distance_m) ? fmt("%.2f m", decision.free_distance_m)
                                                                        : std::string("unlimited"));
  } else {
    l1 += "  yaw hint " + std::string(to_string(decision.yaw_hint));
  }
  lines.push_back(l1);
  lines.push_back("decision distance " + fmt("%.2f m", cfg.corridor.decision_distance_m) + ", corridor radius " +
                  fmt("%.2f m", cfg.corridor.radius_m) + "; corridors tested " +
                  std::to_string(decision.counts.corridors_tested) + ", cells visited " +
                  std::to_string(decision.counts.cells_visited) + "; time " +
                  fmt("%.0f us", decision.timings.total_us));
  const int line_h = 34;
  cv::Mat text(line_h * static_cast<int>(lines.size()) + 12, picture.cols, CV_8UC3, kWhite);
  for (size_t i = 0; i < lines.size(); ++i) {
    cv::putText(text, lines[i], {12, 26 + line_h * static_cast<int>(i)}, cv::FONT_HERSHEY_SIMPLEX, 0.75, kBlack, 2,
                cv::LINE_AA);
  }
  cv::Mat out;
  cv::vconcat(picture, text, out);
  return out;
}

}  // namespace depthavoid
