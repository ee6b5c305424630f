// decision_to_json (io/decision_json.hpp): the decision JSON of the command and of Python's
// Decision.to_dict(), read back with nlohmann::json — every field of the Decision with its value
// exactly (doubles round-trip), non-finite numbers as null, reals written as reals, the keys in
// alphabetical order, one line.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "depthavoid/io/decision_json.hpp"
#include "test_support.hpp"

namespace {

using depthavoid::Decision;
using depthavoid::DecisionSource;
using depthavoid::YawHint;
using nlohmann::json;

// A JSON number as the double it reads to; null as NaN (the writer turns every non-finite value
// into null, so the check below compares "finite and equal" or "non-finite and null").
void expect_number(const json& j, double expected, const std::string& what) {
  SCOPED_TRACE(what);
  if (!std::isfinite(expected)) {
    EXPECT_TRUE(j.is_null()) << j.dump();
    return;
  }
  ASSERT_TRUE(j.is_number_float()) << j.dump();  // a real stays a real ("30.0", not "30")
  EXPECT_EQ(j.get<double>(), expected);
}

void expect_decision(const Decision& d, double matching_us) {
  const std::string text = depthavoid::decision_to_json(d, matching_us);
  EXPECT_EQ(text.find('\n'), std::string::npos) << text;
  const json j = json::parse(text);
  // Keys in alphabetical order: dumping the parsed object (nlohmann sorts) gives the same text
  // wherever the numbers are written alike.
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"budget_exhausted", "counts", "decision_distance_m", "free_distance_far_m",
                                            "free_distance_m", "goal_behind", "goal_clamped", "pixel", "source",
                                            "target_camera", "target_vehicle", "timings_us", "yaw_hint"}));
  size_t last = 0;
  for (const std::string& k : keys) {
    const size_t at = text.find("\"" + k + "\":");
    ASSERT_NE(at, std::string::npos) << k;
    EXPECT_GT(at, last) << k << " out of order in " << text;
    last = at;
  }
  EXPECT_EQ(j["source"], depthavoid::to_string(d.source));
  EXPECT_EQ(j["yaw_hint"], depthavoid::to_string(d.yaw_hint));
  EXPECT_EQ(j["budget_exhausted"], d.budget_exhausted);
  EXPECT_EQ(j["goal_behind"], d.goal_behind);
  EXPECT_EQ(j["goal_clamped"], d.goal_clamped);
  if (d.hover()) {
    EXPECT_TRUE(j["pixel"].is_null());
  } else {
    ASSERT_EQ(j["pixel"].size(), 2u);
    expect_number(j["pixel"][0], d.pixel.x(), "pixel x");
    expect_number(j["pixel"][1], d.pixel.y(), "pixel y");
  }
  for (int k = 0; k < 3; ++k) {
    expect_number(j["target_camera"][static_cast<size_t>(k)], d.target_cam(k), "target_camera");
    expect_number(j["target_vehicle"][static_cast<size_t>(k)], d.target_vehicle(k), "target_vehicle");
  }
  expect_number(j["free_distance_m"], d.free_distance_m, "free_distance_m");
  expect_number(j["free_distance_far_m"], d.free_distance_far_m, "free_distance_far_m");
  expect_number(j["decision_distance_m"], d.decision_distance_m, "decision_distance_m");
  const json& t = j["timings_us"];
  EXPECT_EQ(t.size(), 8u);
  expect_number(t["matching"], matching_us, "matching");
  expect_number(t["prepare"], d.timings.prepare_us, "prepare");
  expect_number(t["speck"], d.timings.speck_us, "speck");
  expect_number(t["sky"], d.timings.sky_us, "sky");
  expect_number(t["pyramid"], d.timings.pyramid_us, "pyramid");
  expect_number(t["tracking"], d.timings.tracking_us, "tracking");
  expect_number(t["select"], d.timings.select_us, "select");
  expect_number(t["total"], d.timings.total_us, "total");
  const json& c = j["counts"];
  EXPECT_EQ(c.size(), 10u);
  EXPECT_EQ(c["specks_removed"], d.counts.specks_removed);
  EXPECT_EQ(c["sky_pixels"], d.counts.sky_pixels);
  EXPECT_EQ(c["occlusion_pixels"], d.counts.occlusion_pixels);
  EXPECT_EQ(c["too_near_pixels"], d.counts.too_near_pixels);
  EXPECT_EQ(c["unknown_pixels"], d.counts.unknown_pixels);
  EXPECT_EQ(c["dark_cells"], d.counts.dark_cells);
  EXPECT_EQ(c["candidates"], d.counts.candidates);
  EXPECT_EQ(c["corridors_tested"], d.counts.corridors_tested);
  EXPECT_EQ(c["corridors_unseen"], d.counts.corridors_unseen);
  EXPECT_EQ(c["cells_visited"], d.counts.cells_visited);
}

TEST(DecisionJson, AHoverHasANullPixelAndTheVehicleOrigin) {
  Decision d;  // a hover by default
  d.yaw_hint = YawHint::kLeft;
  d.decision_distance_m = 30.0;
  d.target_cam = {0.0, -0.05, -0.1};
  expect_decision(d, 0.0);
  EXPECT_NE(depthavoid::decision_to_json(d).find("\"decision_distance_m\":30.0,"), std::string::npos);
}

TEST(DecisionJson, EveryFieldRoundTripsExactlyAndNonFiniteIsNull) {
  std::mt19937_64 rng = depthavoid::test::rng(22);
  std::uniform_real_distribution<double> any(-1e6, 1e6), tiny(-1e-300, 1e-300);
  std::uniform_int_distribution<int> count(0, 1 << 30), pick(0, 9);
  const double specials[] = {std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity(),
                             std::numeric_limits<double>::quiet_NaN(),
                             0.0,
                             -0.0,
                             1.0,
                             1e-5,
                             30.0,
                             std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::max()};
  auto value = [&] {
    const int p = pick(rng);
    return p < 4 ? specials[static_cast<size_t>(pick(rng))] : p < 6 ? tiny(rng) : any(rng);
  };
  const DecisionSource sources[] = {DecisionSource::kGoal, DecisionSource::kVelocity, DecisionSource::kTracked,
                                    DecisionSource::kRing, DecisionSource::kQuadtree, DecisionSource::kHover};
  for (int n = 0; n < 500; ++n) {
    Decision d;
    d.source = sources[n % 6];
    d.pixel = {value(), value()};
    d.target_cam = {value(), value(), value()};
    d.target_vehicle = {value(), value(), value()};
    d.free_distance_m = value();
    d.decision_distance_m = value();
    d.yaw_hint = n % 3 == 0 ? YawHint::kNone : n % 3 == 1 ? YawHint::kLeft : YawHint::kRight;
    d.goal_clamped = n % 2 == 0;
    d.goal_behind = n % 5 == 0;
    d.budget_exhausted = n % 7 == 0;
    d.timings.prepare_us = value();
    d.timings.speck_us = value();
    d.timings.sky_us = value();
    d.timings.pyramid_us = value();
    d.timings.tracking_us = value();
    d.timings.select_us = value();
    d.timings.total_us = value();
    d.counts.specks_removed = count(rng);
    d.counts.sky_pixels = count(rng);
    d.counts.occlusion_pixels = count(rng);
    d.counts.too_near_pixels = count(rng);
    d.counts.unknown_pixels = count(rng);
    d.counts.dark_cells = count(rng);
    d.counts.candidates = count(rng);
    d.counts.corridors_tested = count(rng);
    d.counts.corridors_unseen = count(rng);
    d.counts.cells_visited = count(rng);
    SCOPED_TRACE(depthavoid::decision_to_json(d, 12.5));
    expect_decision(d, n % 2 == 0 ? 12.5 : value());
  }
}

}  // namespace
