// Ray-casting renderer (sim/renderer.hpp).

#include "depthavoid/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace depthavoid::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::uint32_t hash2(std::int64_t x, std::int64_t y, std::uint32_t seed) {
  std::uint64_t h = static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ULL ^
                    (static_cast<std::uint64_t>(y) + 0x632BE59BD9B4E019ULL) * 0xC2B2AE3D27D4EB4FULL ^ seed;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 29;
  return static_cast<std::uint32_t>(h >> 32);
}

double smooth(double t) { return t * t * (3.0 - 2.0 * t); }

// Three octaves of value noise: features at 1, 1/3 and 1/9 of the scale.
double texture(double u, double v, std::uint32_t seed) {
  return 0.55 * value_noise(u, v, seed) + 0.3 * value_noise(3.0 * u, 3.0 * v, seed + 1) +
         0.15 * value_noise(9.0 * u, 9.0 * v, seed + 2);
}

}  // namespace

double value_noise(double u, double v, std::uint32_t seed) {
  const double fu = std::floor(u), fv = std::floor(v);
  const auto iu = static_cast<std::int64_t>(fu), iv = static_cast<std::int64_t>(fv);
  const double tu = smooth(u - fu), tv = smooth(v - fv);
  auto at = [&](std::int64_t a, std::int64_t b) { return hash2(a, b, seed) / 4294967295.0; };
  const double top = at(iu, iv) * (1 - tu) + at(iu + 1, iv) * tu;
  const double bottom = at(iu, iv + 1) * (1 - tu) + at(iu + 1, iv + 1) * tu;
  return top * (1 - tv) + bottom * tv;
}

CameraPose level_camera(const Eigen::Vector3d& position, double yaw_rad) {
  const Eigen::Vector3d forward(std::cos(yaw_rad), std::sin(yaw_rad), 0.0);
  const Eigen::Vector3d right(std::sin(yaw_rad), -std::cos(yaw_rad), 0.0);
  const Eigen::Vector3d down(0.0, 0.0, -1.0);
  CameraPose pose;
  pose.R_world_cam.col(0) = right;
  pose.R_world_cam.col(1) = down;
  pose.R_world_cam.col(2) = forward;
  pose.t_world_cam = position;
  return pose;
}

Renderer::Renderer(const Scene& scene, const StereoGeometry& geometry, const RenderConfig& config)
    : scene_(scene), geometry_(geometry), config_(config) {
  scene_.validate();
  geometry_.validate();
  detail::require_in_range("RenderConfig.max_range_m", config_.max_range_m, 1.0, 1e6, " m");
  detail::require_in_range("RenderConfig.supersampling", config_.supersampling, 1, 8);
  column_cylinders_.resize(static_cast<size_t>(geometry_.width));
}

void Renderer::cull(const CameraPose& pose) {
  // Columns each cylinder can cover: the projection of its bounding box (conservative for any
  // orientation; the whole width when the box reaches behind the camera).
  for (auto& c : column_cylinders_) c.clear();
  const Eigen::Matrix3d R_cam_world = pose.R_world_cam.transpose();
  for (size_t k = 0; k < scene_.cylinders.size(); ++k) {
    const Cylinder& c = scene_.cylinders[k];
    double u_min = kInf, u_max = -kInf;
    bool behind = false, all_behind = true;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d p(c.centre_xy.x() + ((corner & 1) ? c.radius_m : -c.radius_m),
                              c.centre_xy.y() + ((corner & 2) ? c.radius_m : -c.radius_m),
                              (corner & 4) ? c.height_m : 0.0);
      const Eigen::Vector3d q = R_cam_world * (p - pose.t_world_cam);
      if (q.z() <= 1e-6) {
        behind = true;
        continue;
      }
      all_behind = false;
      const double u = geometry_.focal_px * q.x() / q.z() + geometry_.cx_px;
      u_min = std::min(u_min, u);
      u_max = std::max(u_max, u);
    }
    if (all_behind) continue;
    if (behind) {
      u_min = -kInf;
      u_max = kInf;
    }
    const double margin = 1.0 + std::abs(geometry_.doffs_px);  // the right camera's shifted centre
    const int a = std::max(0, static_cast<int>(std::max(-1e9, std::floor(u_min - margin))));
    const int b = std::min(geometry_.width - 1, static_cast<int>(std::min(1e9, std::ceil(u_max + margin))));
    for (int col = a; col <= b; ++col) column_cylinders_[static_cast<size_t>(col)].push_back(static_cast<int>(k));
  }
}

Renderer::Hit Renderer::cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double, double,
                             const std::vector<int>& candidates) const {
  Hit hit;
  hit.t = kInf;
  if (d.z() < 0 && o.z() > 0) {
    const double t = -o.z() / d.z();
    if (t < hit.t) {
      hit.t = t;
      hit.kind = 1;
    }
  }
  const double a = d.x() * d.x() + d.y() * d.y();
  for (int k : candidates) {
    const Cylinder& c = scene_.cylinders[static_cast<size_t>(k)];
    const double ox = o.x() - c.centre_xy.x(), oy = o.y() - c.centre_xy.y();
    const double cc = ox * ox + oy * oy - c.radius_m * c.radius_m;
    if (a > 1e-12 && cc > 0) {
      const double b = 2.0 * (d.x() * ox + d.y() * oy);
      const double disc = b * b - 4.0 * a * cc;
      if (disc >= 0) {
        const double t = (-b - std::sqrt(disc)) / (2.0 * a);
        const double z = o.z() + t * d.z();
        if (t > 0 && t < hit.t && z >= 0 && z <= c.height_m) {
          hit.t = t;
          hit.kind = 2;
          hit.index = k;
        }
      }
    }
    // The top cap, seen from above.
    if (d.z() < 0 && o.z() > c.height_m) {
      const double t = (c.height_m - o.z()) / d.z();
      const double px = ox + t * d.x(), py = oy + t * d.y();
      if (t > 0 && t < hit.t && px * px + py * py <= c.radius_m * c.radius_m) {
        hit.t = t;
        hit.kind = 2;
        hit.index = k;
      }
    }
  }
  for (size_t k = 0; k < scene_.boxes.size(); ++k) {
    const Box& b = scene_.boxes[k];
    double t0 = 0, t1 = kInf;
    bool miss = false;
    for (int axis = 0; axis < 3 && !miss; ++axis) {
      if (std::abs(d[axis]) < 1e-15) {
        if (o[axis] < b.min_corner[axis] || o[axis] > b.max_corner[axis]) miss = true;
        continue;
      }
      double ta = (b.min_corner[axis] - o[axis]) / d[axis], tb = (b.max_corner[axis] - o[axis]) / d[axis];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      if (t0 > t1) miss = true;
    }
    if (!miss && t0 > 0 && t0 < hit.t) {
      hit.t = t0;
      hit.kind = 3;
      hit.index = static_cast<int>(k);
    }
  }
  if (hit.kind != 0) hit.point = o + hit.t * d;
  return hit;
}

double Renderer::shade(const Hit& hit) const {
  const Eigen::Vector3d& p = hit.point;
  switch (hit.kind) {
    case 1: {  // ground: grass-like texture, 0.6 m features
      return 50.0 + 120.0 * texture(p.x() / 0.6, p.y() / 0.6, scene_.ground_seed);
    }
    case 2: {  // bark: around the trunk and up
      const Cylinder& c = scene_.cylinders[static_cast<size_t>(hit.index)];
      const double angle = std::atan2(p.y() - c.centre_xy.y(), p.x() - c.centre_xy.x());
      const double s = std::max(0.15, std::min(0.5, c.radius_m / 4));
      if (p.z() >= c.height_m - 1e-9) return 40.0 + 100.0 * texture(p.x() / s, p.y() / s, c.texture_seed);
      return 30.0 + 130.0 * texture(angle * c.radius_m / s, p.z() / s, c.texture_seed);
    }
    case 3: {  // walls: texture on the face that was hit
      const Box& b = scene_.boxes[static_cast<size_t>(hit.index)];
      const double eps = 1e-6;
      double u, v;
      if (std::abs(p.x() - b.min_corner.x()) < eps || std::abs(p.x() - b.max_corner.x()) < eps) {
        u = p.y();
        v = p.z();
      } else if (std::abs(p.y() - b.min_corner.y()) < eps || std::abs(p.y() - b.max_corner.y()) < eps) {
        u = p.x();
        v = p.z();
      } else {
        u = p.x();
        v = p.y();
      }
      return 40.0 + 140.0 * texture(u / 0.5, v / 0.5, b.texture_seed);
    }
    default: return scene_.sky_gray;
  }
}

void Renderer::render(const CameraPose& pose, cv::Mat* metric, DepthImage* depth, cv::Mat* image, bool right) {
  CameraPose p = pose;
  if (right) p.t_world_cam += pose.R_world_cam * Eigen::Vector3d(geometry_.baseline_m, 0, 0);
  cull(p);
  const int w = geometry_.width, h = geometry_.height, s = config_.supersampling;
  // The right camera of a rectified pair with doffs has its principal point doffs further right.
  const double cx = geometry_.cx_px + (right ? geometry_.doffs_px : 0.0);
  if (metric != nullptr) metric->create(h, w, CV_64FC1);
  if (depth != nullptr && (depth->empty() || depth->width() != w || depth->height() != h)) *depth = DepthImage(w, h);
  if (image != nullptr) image->create(h, w, CV_8UC1);
  const Eigen::Matrix3d R = p.R_world_cam;
  const double inv_f = 1.0 / geometry_.focal_px, cy = geometry_.cy_px;
  auto ray = [R, inv_f, cx, cy](double u, double v) {
    const double a = (u - cx) * inv_f, b = (v - cy) * inv_f;
    return Eigen::Vector3d(R(0, 0) * a + R(0, 1) * b + R(0, 2), R(1, 0) * a + R(1, 1) * b + R(1, 2),
                           R(2, 0) * a + R(2, 1) * b + R(2, 2));
  };
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      for (int x = 0; x < w; ++x) {
        const std::vector<int>& cands = column_cylinders_[static_cast<size_t>(x)];
        const Hit centre = cast(p.t_world_cam, ray(x, y), 0, 0, cands);
        // The ray has z_cam = 1, so the distance along it is the depth Z.
        const double z = centre.kind == 0 ? kInf : centre.t;
        if (metric != nullptr) metric->ptr<double>(y)[x] = z;
        if (depth != nullptr) {
          std::int16_t& o = depth->row(y)[x];
          if (std::isinf(z)) {
            o = DepthImage::kInfinity;
          } else {
            const double d = std::round(16.0 * std::max(0.0, geometry_.disparity_from_depth(z)));
            // Beyond the range: invalid, unless the encoding cannot tell it from infinitely far
            // (d rounds to 0), as a matcher sees it — the ground on the horizon's row of a
            // tilted camera lies beyond any range and must not become a band of holes.
            o = z > config_.max_range_m && d > 0 ? DepthImage::kInvalid
                                                 : static_cast<std::int16_t>(std::min(d, 32767.0));
          }
        }
        if (image != nullptr) {
          double sum = 0;
          if (s == 1) {
            sum = shade(centre);
          } else {
            for (int sy = 0; sy < s; ++sy) {
              for (int sx = 0; sx < s; ++sx) {
                sum += shade(cast(p.t_world_cam, ray(x + (sx + 0.5) / s - 0.5, y + (sy + 0.5) / s - 0.5), 0, 0, cands));
              }
            }
          }
          image->ptr<std::uint8_t>(y)[x] = static_cast<std::uint8_t>(std::clamp(std::lround(sum / (s * s)), 0L, 255L));
        }
      }
    }
  });
}

cv::Mat Renderer::metric_depth(const CameraPose& pose) {
  cv::Mat out;
  render(pose, &out, nullptr, nullptr, false);
  return out;
}

DepthImage Renderer::depth(const CameraPose& pose) {
  DepthImage out;
  render(pose, nullptr, &out, nullptr, false);
  return out;
}

cv::Mat Renderer::image(const CameraPose& left_pose, bool right) {
  cv::Mat out;
  render(left_pose, nullptr, nullptr, &out, right);
  return out;
}

void Renderer::render_left(const CameraPose& pose, DepthImage& depth, cv::Mat& left) {
  render(pose, nullptr, &depth, &left, false);
}

}  // namespace depthavoid::sim
