// The chain: random small depth images, left images and configs through ObstacleAvoider::process
// (1–3 frames), with the brute-force corridor test as the oracle.
//
// The input is read front to back (missing bytes are 0; fuzz/make_seeds.cpp writes seeds in this
// layout): 24 bytes of geometry and config, 8 bytes per frame (velocity, goal, time step), a mode
// byte, then the depth image (raw little-endian int16 per pixel, or one byte per pixel indexing
// a palette of 8 int16 given first) and the left image (one byte per pixel; 128 when missing).
// Frames after the first see the images shifted by one pixel per frame to the left.
//
// What is asserted, and why it holds by design:
//  - only depthavoid::Error escapes the constructor and validate(); process() of these frames
//    (valid by construction) throws nothing;
//  - every corridor the avoider tested (tested_corridors(), at most 64 per frame checked; in the
//    safe model only the free ones, the only ones that can contradict it) against
//    test_corridor_brute_force on the same filtered depth image (filtered_depth(): after speck
//    removal, sky detection and the blind columns — the image the pyramid was built from; the
//    raw frame would not be an oracle, since those steps change it on purpose), the same
//    geometry and the same query (query_for(): this frame's widened radius, τ, z_near,
//    observation bounds). Paper model: the pyramid search equals the brute force on
//    free/blocked, and when free on the distance (corridor.hpp). Safe model: free only when the
//    brute force is free, then at the same distance (its unseen share is an upper bound of the
//    brute force's, so it may refuse a corridor the brute force calls seen: that direction is
//    not asserted), and the near-field memory only ever blocks more;
//  - a decision that is not a hover: its pixel is one of the tested free corridors, the brute
//    force agrees it is free, its free distance is beyond the frame's τ and equals the brute
//    force's, its target is finite, in front of the camera (z > 0), no deeper than
//    target_distance_m nor than the free distance (safe model: the free distance − r);
//  - a hover: NaN pixel, zero free distance, the vehicle origin as its vehicle-frame target.
// Safe-model corridors whose brute force would enumerate a cross-section reaching more than 200 px
// from the ray (its cost grows with the square) are not checked (only with allow_outside_image
// can such a corridor be seen at all).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>
#include <string>

#include "depthavoid/core/corridor.hpp"
#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "fuzz_common.hpp"

using namespace depthavoid;
using depthavoid_fuzz::die;

namespace {

class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  std::uint8_t u8() { return at_ < n_ ? p_[at_++] : 0; }
  bool has(std::size_t k) const { return n_ - std::min(at_, n_) >= k; }
  std::int16_t i16() {
    const auto lo = static_cast<std::uint16_t>(u8());
    const auto hi = static_cast<std::uint16_t>(u8());
    const auto u = static_cast<std::uint16_t>(lo | (hi << 8));
    std::int16_t v;
    std::memcpy(&v, &u, 2);
    return v;
  }
  double unit() { return u8() / 255.0; }                   // [0, 1]
  double signed_unit() { return (u8() - 127.5) / 127.5; }  // [-1, 1]

 private:
  const std::uint8_t* p_;
  std::size_t n_, at_ = 0;
};

std::string describe(const CorridorQuery& q) {
  std::ostringstream s;
  s.precision(17);
  s << "ray (" << q.x_px << ", " << q.y_px << ") r " << q.radius_m << " tau " << q.decision_distance_m << " model "
    << to_string(q.model) << " z_near " << q.near_distance_m << " max_unseen " << q.max_unseen_fraction << " outside "
    << q.allow_outside_image;
  return s.str();
}

bool close(double a, double b) {
  if (a == b) return true;  // also both +inf
  return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b));
}

// The brute force is affordable for this query (slice_coverage_brute_force enumerates a square
// of 2·reach px around the ray at z_near).
bool affordable(const StereoGeometry& g, const CorridorQuery& q) {
  if (q.model == CorridorModel::kPaper) return true;
  const Eigen::Vector3d u = g.point_from_pixel(q.x_px, q.y_px, 1.0).normalized();
  const double z = std::min(q.near_distance_m, q.decision_distance_m);
  const double reach = g.focal_px * q.radius_m / (u.z() * z) + 1.0;
  return reach < 200.0;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) { return depthavoid_fuzz::init_opencv(); }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Bytes in(data, size);
  // ---- geometry (24 bytes with the config) ----
  const int w = 1 + in.u8() % 48, h = 1 + in.u8() % 48;
  const double hfov = 0.3 + 2.5 * in.unit();
  StereoGeometry g;
  g.width = w;
  g.height = h;
  g.focal_px = 0.5 * w / std::tan(0.5 * hfov);
  g.cx_px = 0.5 * (w - 1) + 4.0 * in.signed_unit();
  g.cy_px = 0.5 * (h - 1) + 4.0 * in.signed_unit();
  g.baseline_m = 0.05 + 0.95 * in.unit();
  const std::uint8_t doffs = in.u8();
  g.doffs_px = doffs % 4 == 0 ? 0.0 : doffs / 8.0;
  // ---- config ----
  const std::uint8_t flags = in.u8();
  AvoiderConfig c;
  c.corridor.model = (flags & 1) != 0 ? CorridorModel::kPaper : CorridorModel::kSafe;
  c.corridor.allow_outside_image = (flags & 2) != 0;
  c.stages.speck.enabled = (flags & 4) != 0;
  c.stages.sky.enabled = (flags & 8) != 0;
  c.stages.tracker.enabled = (flags & 16) != 0;
  c.selection.test_all_candidates = (flags & 32) != 0;
  const bool with_pose = (flags & 64) != 0, with_goal = (flags & 128) != 0;
  c.stages.near_field.enabled = with_pose;
  c.stages.near_field.capacity = 256;  // the default 8192 points (1.2 MB) would dominate the cost of a run
  c.corridor.radius_m = 0.1 + 3.0 * in.unit();
  c.corridor.decision_distance_m = 1.0 + 60.0 * in.unit();
  c.selection.target_distance_m = c.corridor.decision_distance_m * (0.05 + 0.95 * in.unit());
  c.corridor.near_distance_m = 0.5 + 20.0 * in.unit();
  c.corridor.max_unseen_fraction = 0.5 * in.unit();
  const std::uint8_t levels = in.u8();
  c.selection.pyramid_top_level = levels % 7;
  c.selection.quadtree.max_level = std::min(c.selection.pyramid_top_level, (levels >> 3) % 7);
  c.selection.quadtree.min_level = std::min(c.selection.quadtree.max_level, (levels >> 5) % 4);
  const std::uint8_t columns = in.u8();
  c.unseen_columns.left = std::min(w, columns % 4);
  c.unseen_columns.right = std::min(w - c.unseen_columns.left, (columns >> 2) % 4);
  c.stages.speck.min_segment_size = in.u8() % 32;
  c.stages.sky.brightness_threshold = in.u8();
  c.vehicle.latency_s = 0.3 * in.unit();
  c.vehicle.max_acceleration_mps2 = 0.5 + 5.0 * in.unit();
  const int frames = 1 + in.u8() % 3;
  for (int k = 20; k < 24; ++k) (void)in.u8();  // reserved: the header is 24 bytes
  // ---- per frame (8 bytes each, 3 always read) ----
  struct FrameInput {
    Eigen::Vector3d v, goal;
    double goal_distance, dt;
  } fi[3];
  for (auto& f : fi) {
    f.v = Eigen::Vector3d(in.signed_unit(), in.signed_unit(), 2.0 * in.signed_unit()) * 4.0;
    f.goal = Eigen::Vector3d(in.signed_unit(), in.signed_unit(), in.signed_unit());
    f.goal_distance = 0.5 + 80.0 * in.unit();
    f.dt = 0.02 + 1.5 * in.unit();
  }
  // ---- images ----
  const bool palette_mode = (in.u8() & 1) != 0;
  DepthImage depth(w, h);
  cv::Mat left(h, w, CV_8UC1);
  if (palette_mode) {
    std::int16_t palette[8];
    for (auto& v : palette) v = in.i16();
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) depth.row(y)[x] = palette[in.u8() % 8];
    }
  } else {
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) depth.row(y)[x] = in.has(2) ? in.i16() : DepthImage::kInvalid;
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) left.at<std::uint8_t>(y, x) = in.has(1) ? in.u8() : 128;
  }

  bool valid_config = true;
  depthavoid_fuzz::only_error_escapes("AvoiderConfig::validate", "", [&] {
    try {
      c.validate();
    } catch (const Error&) {
      valid_config = false;
      throw;
    }
  });
  if (!valid_config) return 0;
  std::optional<ObstacleAvoider> avoider;
  if (!depthavoid_fuzz::only_error_escapes("ObstacleAvoider", "", [&] { avoider.emplace(g, c); })) return 0;

  double t = 0;
  for (int k = 0; k < frames; ++k) {
    Frame frame;
    if (k == 0) {
      frame.depth = depth;
      frame.left = left;
    } else {
      // The scene moves left by k px (the last columns repeat).
      frame.depth = DepthImage(w, h);
      frame.left = cv::Mat(h, w, CV_8UC1);
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          const int sx = std::min(w - 1, x + k);
          frame.depth.row(y)[x] = depth.row(y)[sx];
          frame.left.at<std::uint8_t>(y, x) = left.at<std::uint8_t>(y, sx);
        }
      }
    }
    const FrameInput& f = fi[k];
    frame.v_cam = f.v;
    t += f.dt;
    frame.timestamp_s = t;
    if (with_goal) {
      frame.goal_direction_cam = f.goal;
      if (f.goal.norm() > 0) frame.goal_distance_m = f.goal_distance;
    }
    if (with_pose) {
      CameraPose pose;
      pose.t_world_cam = Eigen::Vector3d(0, 0, 0.5 * t);
      frame.pose = pose;
    }
    Decision d;
    try {
      d = avoider->process(frame);
    } catch (const Error& e) {
      die(std::string("process() threw on a valid frame: ") + e.what());
    }
    const DepthImage& filtered = avoider->filtered_depth();
    const auto& tested = avoider->tested_corridors();
    const bool paper = c.corridor.model == CorridorModel::kPaper;
    bool chosen_tested_free = false;
    int checked = 0;
    for (const TestedCorridor& tc : tested) {
      if (!d.hover() && tc.free && tc.x_px == d.pixel.x() && tc.y_px == d.pixel.y()) chosen_tested_free = true;
      // Safe model: only free corridors can contradict the brute force (blocked or unseen is
      // allowed to be conservative), so only those are checked; paper model: all of them (its
      // brute force enumerates no cross-sections: one pass over the image).
      if (checked >= 64 || (!paper && !tc.free)) continue;
      const CorridorQuery q = avoider->query_for(tc.x_px, tc.y_px);
      if (!affordable(g, q)) continue;
      ++checked;
      const CorridorResult b = test_corridor_brute_force(filtered, g, q);
      const std::string where = std::string(to_string(tc.step)) + " corridor " + describe(q);
      if (tc.free && !b.free) {
        die(where + ": the avoider found it free, the brute force does not (obstacle " +
            std::to_string(b.obstacle_distance_m) + " m, unseen " + std::to_string(b.unseen_fraction) +
            ", leaves image " + std::to_string(b.leaves_image) + ", evidence " + std::to_string(b.evidence) + ")");
      }
      if (tc.free && !close(tc.obstacle_distance_m, b.obstacle_distance_m)) {
        die(where + ": free at " + std::to_string(tc.obstacle_distance_m) + " m, the brute force at " +
            std::to_string(b.obstacle_distance_m) + " m");
      }
      if (paper && !tc.free && b.free) {
        die(where + ": paper model: blocked for the avoider, free for the brute force (obstacle " +
            std::to_string(b.obstacle_distance_m) + " m)");
      }
    }
    if (d.hover()) {
      DEPTHAVOID_FUZZ_CHECK(std::isnan(d.pixel.x()) && std::isnan(d.pixel.y()), "a hover with a pixel");
      DEPTHAVOID_FUZZ_CHECK(d.free_distance_m == 0.0, "a hover with a free distance");
      DEPTHAVOID_FUZZ_CHECK(d.target_vehicle == Eigen::Vector3d::Zero(), "a hover's target is not the vehicle");
      continue;
    }
    DEPTHAVOID_FUZZ_CHECK(d.pixel.allFinite(), "a decision without a finite pixel");
    DEPTHAVOID_FUZZ_CHECK(d.target_cam.allFinite() && d.target_vehicle.allFinite(), "the target is not finite");
    DEPTHAVOID_FUZZ_CHECK(chosen_tested_free || tested.size() == tested.capacity(),
                          "the chosen corridor is not among the tested free ones");
    DEPTHAVOID_FUZZ_CHECK(d.free_distance_m > d.decision_distance_m, "free distance not beyond tau");
    const CorridorQuery q = avoider->query_for(d.pixel.x(), d.pixel.y());
    if (affordable(g, q)) {
      const CorridorResult b = test_corridor_brute_force(filtered, g, q);
      if (!b.free)
        die(std::string("decision ") + to_string(d.source) + ": " + describe(q) + " is not free by the brute force");
      DEPTHAVOID_FUZZ_CHECK(close(d.free_distance_m, b.obstacle_distance_m), "decision: another free distance");
    }
    const double z = d.target_cam.z();
    DEPTHAVOID_FUZZ_CHECK(z > 0, "the target is not in front of the camera: z = " + std::to_string(z));
    DEPTHAVOID_FUZZ_CHECK(z <= c.selection.target_distance_m * (1 + 1e-12), "the target is beyond target_distance_m");
    const double cap = paper ? d.free_distance_m : d.free_distance_m - c.corridor.radius_m;
    DEPTHAVOID_FUZZ_CHECK(z <= cap * (1 + 1e-12), "the target is beyond the free distance");
  }
  return 0;
}
