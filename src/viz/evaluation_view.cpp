// The picture of a corridor evaluation (evaluation_view.hpp).

#include "depthavoid/viz/evaluation_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "depthavoid/core/error.hpp"

namespace depthavoid {
namespace {

// BGR.
const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGreen(60, 210, 60), kRed(40, 40, 235), kOrange(0, 150, 255),
    kGrey(150, 150, 150);

std::string format(const char* f, double a, double b = 0, double c = 0) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, f, a, b, c);
  return buffer;
}

// One marker per outcome; `s` is its radius (px).
void mark(cv::Mat& image, cv::Point p, RayOutcome outcome, int s) {
  switch (outcome) {
    case RayOutcome::kFree: cv::circle(image, p, s, kGreen, cv::FILLED, cv::LINE_AA); break;
    case RayOutcome::kFalseFree:
      cv::circle(image, p, s + 1, kWhite, cv::FILLED, cv::LINE_AA);
      cv::circle(image, p, s, kRed, cv::FILLED, cv::LINE_AA);
      break;
    case RayOutcome::kFreeUnjudged: cv::circle(image, p, s, kGreen, std::max(1, s / 3), cv::LINE_AA); break;
    case RayOutcome::kMissed: cv::circle(image, p, s, kOrange, cv::FILLED, cv::LINE_AA); break;
    case RayOutcome::kBlocked: cv::circle(image, p, std::max(1, s / 2), kGrey, cv::FILLED, cv::LINE_AA); break;
    case RayOutcome::kNotFreeUnjudged: break;
  }
}

}  // namespace

cv::Mat render_evaluation(const cv::Mat& left, const PairEvaluation& evaluation, std::size_t model_index) {
  if (left.empty() || left.depth() != CV_8U || (left.channels() != 1 && left.channels() != 3 && left.channels() != 4)) {
    detail::fail("render_evaluation: the left image must be non-empty 8-bit gray, BGR or BGRA");
  }
  if (left.cols != evaluation.width || left.rows != evaluation.height) {
    detail::fail("render_evaluation: the left image is ", left.cols, "x", left.rows, " but the evaluation is of ",
                 evaluation.width, "x", evaluation.height);
  }
  if (model_index >= evaluation.models.size()) {
    detail::fail("render_evaluation: model ", model_index, " of ", evaluation.models.size());
  }
  const ModelEvaluation& m = evaluation.models[model_index];
  if (m.rays.size() != evaluation.rays.size()) {
    detail::fail("render_evaluation: ", m.rays.size(), " library rays for ", evaluation.rays.size(), " rays");
  }

  cv::Mat image;
  if (left.channels() == 1) {
    cv::cvtColor(left, image, cv::COLOR_GRAY2BGR);
  } else if (left.channels() == 4) {
    cv::cvtColor(left, image, cv::COLOR_BGRA2BGR);
  } else {
    image = left.clone();
  }
  image *= 0.55;  // dimmed, so that the markers stand out
  const int s = std::clamp(evaluation.ray_step_px / 4, 2, 8);
  for (size_t i = 0; i < evaluation.rays.size(); ++i) {
    mark(image, {evaluation.rays[i].x_px, evaluation.rays[i].y_px}, m.rays[i].outcome, s);
  }

  // The legend: a title line, then one marker and count per outcome, wrapped to the width.
  const CorridorCounts& c = m.counts;
  const std::string recall = std::isfinite(c.recall()) ? format("%.2f", c.recall()) : std::string("n/a");
  const std::string title =
      std::string(to_string(m.model)) + " model, " +
      format("r %.2f m, tau %.1f m, z_near %.1f m: ", evaluation.rule.radius_m, evaluation.rule.decision_distance_m,
             evaluation.rule.near_distance_m) +
      "recall " + recall +
      format(" (%.0f of %.0f free and observable)", c.count(RayOutcome::kFree), c.truth_free_observable);
  const int thick = 1, margin = 8;
  int base = 0;
  // The text's scale: by the width, and small enough that the title fits on one line.
  double scale = std::clamp(image.cols / 1100.0, 0.35, 0.8);
  const int title_w = cv::getTextSize(title, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base).width;
  if (title_w > image.cols - 2 * margin) scale *= static_cast<double>(image.cols - 2 * margin) / title_w;
  const int line_h = cv::getTextSize("Ag", cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base).height + base + 8;
  struct Entry {
    RayOutcome outcome;
    std::string text;
  };
  const std::vector<Entry> entries = {
      {RayOutcome::kFree, format("free %.0f", c.count(RayOutcome::kFree))},
      {RayOutcome::kFalseFree, format("false free %.0f", c.count(RayOutcome::kFalseFree))},
      {RayOutcome::kMissed, format("missed %.0f", c.count(RayOutcome::kMissed))},
      {RayOutcome::kBlocked, format("blocked (both) %.0f", c.count(RayOutcome::kBlocked))},
      {RayOutcome::kFreeUnjudged, format("free, GT cannot tell %.0f", c.count(RayOutcome::kFreeUnjudged))},
  };
  const std::string unmarked = format("unmarked: not free, GT cannot tell %.0f", c.count(RayOutcome::kNotFreeUnjudged));
  // Lay the entries out first to know the legend's height.
  const int gap = 18, marker_w = 2 * s + 8;
  std::vector<cv::Point> at;
  int x = margin, row = 1;
  for (const Entry& e : entries) {
    const int w = marker_w + cv::getTextSize(e.text, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base).width;
    if (x > margin && x + w > image.cols - margin) x = margin, ++row;
    at.emplace_back(x, row);
    x += w + gap;
  }
  const int unmarked_w = cv::getTextSize(unmarked, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base).width;
  if (x > margin && x + unmarked_w > image.cols - margin) x = margin, ++row;
  const cv::Point unmarked_at(x, row);
  const int rows = row + 1;
  cv::Mat legend(rows * line_h + margin, image.cols, CV_8UC3, kBlack);
  auto baseline_y = [&](int r) { return r * line_h + line_h - base - 4; };
  cv::putText(legend, title, {margin, baseline_y(0)}, cv::FONT_HERSHEY_SIMPLEX, scale, kWhite, thick, cv::LINE_AA);
  for (size_t i = 0; i < entries.size(); ++i) {
    const int y = baseline_y(at[i].y);
    mark(legend, {at[i].x + s + 1, y - line_h / 3}, entries[i].outcome, s);
    cv::putText(legend, entries[i].text, {at[i].x + marker_w, y}, cv::FONT_HERSHEY_SIMPLEX, scale, kWhite, thick,
                cv::LINE_AA);
  }
  cv::putText(legend, unmarked, {unmarked_at.x, baseline_y(unmarked_at.y)}, cv::FONT_HERSHEY_SIMPLEX, scale, kWhite,
              thick, cv::LINE_AA);
  cv::Mat out;
  cv::vconcat(image, legend, out);
  return out;
}

}  // namespace depthavoid
