// Scenes of the closed-loop simulator (sim/scene.hpp).

#include "depthavoid/sim/scene.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "depthavoid/core/error.hpp"
#include "depthavoid/io/yaml.hpp"

namespace depthavoid::sim {

namespace {

double box_distance(const Box& b, const Eigen::Vector3d& p) {
  // Signed distance to an axis-aligned box.
  const Eigen::Vector3d centre = 0.5 * (b.min_corner + b.max_corner);
  const Eigen::Vector3d half = 0.5 * (b.max_corner - b.min_corner);
  const Eigen::Vector3d q = (p - centre).cwiseAbs() - half;
  const double outside = q.cwiseMax(0.0).norm();
  const double inside = std::min(q.maxCoeff(), 0.0);
  return outside + inside;
}

double cylinder_distance(const Cylinder& c, const Eigen::Vector3d& p) {
  // Signed distance to a capped vertical cylinder standing on z = 0.
  const double radial = (p.head<2>() - c.centre_xy).norm() - c.radius_m;
  const double vertical = std::max(-p.z(), p.z() - c.height_m);
  const Eigen::Vector2d q(radial, vertical);
  return std::min(std::max(q.x(), q.y()), 0.0) + q.cwiseMax(0.0).norm();
}

}  // namespace

double Scene::obstacle_clearance(const Eigen::Vector3d& p) const {
  double d = std::numeric_limits<double>::infinity();
  for (const Cylinder& c : cylinders) d = std::min(d, cylinder_distance(c, p));
  for (const Box& b : boxes) d = std::min(d, box_distance(b, p));
  return d;
}

double Scene::clearance(const Eigen::Vector3d& p) const { return std::min(p.z(), obstacle_clearance(p)); }

void Scene::validate() const {
  for (size_t i = 0; i < cylinders.size(); ++i) {
    const Cylinder& c = cylinders[i];
    if (!(c.radius_m > 0) || !(c.height_m > 0) || !c.centre_xy.allFinite() || !std::isfinite(c.radius_m) ||
        !std::isfinite(c.height_m)) {
      detail::fail("scene cylinder ", i, ": radius ", c.radius_m, " m and height ", c.height_m,
                   " m must be finite and > 0");
    }
  }
  for (size_t i = 0; i < boxes.size(); ++i) {
    const Box& b = boxes[i];
    if (!b.min_corner.allFinite() || !b.max_corner.allFinite() || (b.max_corner - b.min_corner).minCoeff() <= 0) {
      detail::fail("scene box ", i, ": max corner must exceed the min corner in x, y and z");
    }
  }
  detail::require_in_range("scene sky_gray", sky_gray, 0.0, 255.0);
}

Scene paper_tree_scene() {
  Scene s;
  Cylinder tree;
  tree.centre_xy = {60.0, 0.0};
  tree.radius_m = 5.0;  // §5: a tree with a diameter of 10 m
  tree.height_m = 25.0;
  tree.texture_seed = 11;
  s.cylinders.push_back(tree);
  return s;
}

Scene random_forest(const ForestSpec& spec) {
  if (!(spec.x1 > spec.x0) || !(spec.y1 > spec.y0)) detail::fail("ForestSpec: the rectangle is empty");
  detail::require_in_range("ForestSpec.density_per_100m2", spec.density_per_100m2, 0.0, 50.0);
  if (!(spec.radius_min_m > 0) || !(spec.radius_max_m >= spec.radius_min_m)) {
    detail::fail("ForestSpec: trunk radii [", spec.radius_min_m, ", ", spec.radius_max_m,
                 "] m must be > 0 and ordered");
  }
  std::mt19937_64 rng(spec.seed);
  std::uniform_real_distribution<double> ux(spec.x0, spec.x1), uy(spec.y0, spec.y1),
      ur(spec.radius_min_m, spec.radius_max_m);
  const double area = (spec.x1 - spec.x0) * (spec.y1 - spec.y0);
  const int count = static_cast<int>(std::lround(spec.density_per_100m2 * area / 100.0));
  Scene s;
  s.ground_seed = static_cast<std::uint32_t>(spec.seed * 7 + 3);
  int attempts = 0;
  while (static_cast<int>(s.cylinders.size()) < count && attempts < 100 * count + 100) {
    ++attempts;
    Cylinder c;
    c.centre_xy = {ux(rng), uy(rng)};
    c.radius_m = ur(rng);
    c.height_m = spec.height_m;
    c.texture_seed = static_cast<std::uint32_t>(rng());
    if (c.centre_xy.norm() < spec.keep_clear_m + c.radius_m) continue;
    bool overlaps = false;
    for (const Cylinder& o : s.cylinders) {
      if ((o.centre_xy - c.centre_xy).norm() < o.radius_m + c.radius_m + 0.5) overlaps = true;
    }
    if (!overlaps) s.cylinders.push_back(c);
  }
  return s;
}

Scene goal_forest(std::uint64_t seed, double goal_distance_m) {
  const double d = goal_distance_m;
  if (!(d >= 25.0)) detail::fail("the forest's goal distance ", d, " m is too short (at least 25 m)");
  ForestSpec spec;
  spec.x0 = 15.0;
  spec.x1 = d - 5.0;
  spec.seed = seed;
  Scene scene = random_forest(spec);
  const Eigen::Vector2d goal(d, 0.0);
  auto& trees = scene.cylinders;
  trees.erase(std::remove_if(trees.begin(), trees.end(),
                             [&](const Cylinder& c) { return (c.centre_xy - goal).norm() < 5.0 + c.radius_m; }),
              trees.end());
  return scene;
}

Scene pole_field(std::uint64_t seed) {
  ForestSpec spec;
  spec.x0 = 35;
  spec.x1 = 75;
  spec.y0 = -25;
  spec.y1 = 25;
  spec.density_per_100m2 = 1.0;
  spec.radius_min_m = 0.1;
  spec.radius_max_m = 0.2;
  spec.height_m = 15.0;
  spec.seed = seed;
  return random_forest(spec);
}

Scene wall_with_gap(double gap_m, double gap_offset_m) {
  if (!(gap_m > 0)) detail::fail("wall_with_gap: gap_m = ", gap_m, " must be > 0");
  Scene s;
  const double x0 = 60, x1 = 61, half = 0.5 * gap_m;
  Box left;
  left.min_corner = {x0, gap_offset_m + half, 0};
  left.max_corner = {x1, 60, 40};
  left.texture_seed = 21;
  Box right;
  right.min_corner = {x0, -60, 0};
  right.max_corner = {x1, gap_offset_m - half, 40};
  right.texture_seed = 22;
  s.boxes = {left, right};
  return s;
}

Scene dead_end() {
  Scene s;
  Box left, right, front;
  left.min_corner = {20, 9, 0};
  left.max_corner = {75, 10, 60};
  left.texture_seed = 31;
  right.min_corner = {20, -10, 0};
  right.max_corner = {75, -9, 60};
  right.texture_seed = 32;
  front.min_corner = {74, -10, 0};
  front.max_corner = {75, 10, 60};
  front.texture_seed = 33;
  s.boxes = {left, right, front};
  return s;
}

Scene load_scene(const std::string& path) {
  // The io part's YAML reader (bounded, libyaml): the same one as the config and calibrations.
  const std::string text = read_text_file(path, "scene");
  yaml::Node root;
  try {
    root = yaml::parse(text);
  } catch (const Error& e) {
    detail::fail("scene '", path, "' is not valid YAML: ", std::string(e.what()).substr(12));  // drop the prefix
  }
  if (!root.is_null() && !root.is_map()) {
    detail::fail("scene '", path, "' is not a map of key: value pairs (line ", root.line, ": ", root.describe(), ")");
  }
  auto fail = [&](const yaml::Node& n, const std::string& key, const char* expected) {
    detail::fail("scene '", path, "': line ", n.line, ": '", key, "' must be ", expected, " (found ", n.describe(),
                 ")");
  };
  auto number = [&](const yaml::Node& map, const std::string& where, const char* key) {
    const yaml::Node* v = map.find(key);
    if (v == nullptr)
      detail::fail("scene '", path, "': line ", map.line, ": '", where + key, "' is missing (a number)");
    double out = 0;
    if (!v->to_double(out)) fail(*v, where + key, "a number");
    return out;
  };
  auto vector3 = [&](const yaml::Node& map, const std::string& where, const char* key) {
    const yaml::Node* v = map.find(key);
    if (v == nullptr)
      detail::fail("scene '", path, "': line ", map.line, ": '", where + key, "' is missing (a list of 3 numbers)");
    Eigen::Vector3d out;
    bool ok = v->is_sequence() && v->items.size() == 3;
    for (int i = 0; ok && i < 3; ++i) ok = v->items[static_cast<size_t>(i)].to_double(out[i]);
    if (!ok) fail(*v, where + key, "a list of 3 numbers");
    return out;
  };
  // Each element of the list `key`: a map.
  auto each = [&](const char* key, auto&& read) {
    const yaml::Node* list = root.find(key);
    if (list == nullptr || list->is_null()) return;
    if (!list->is_sequence()) fail(*list, key, "a list");
    for (size_t i = 0; i < list->items.size(); ++i) {
      const yaml::Node& n = list->items[i];
      const std::string where = std::string(key) + "[" + std::to_string(i) + "].";
      if (!n.is_map()) fail(n, where.substr(0, where.size() - 1), "a map");
      read(n, where);
    }
  };
  Scene s;
  std::uint32_t seed = 100;
  each("cylinders", [&](const yaml::Node& n, const std::string& where) {
    Cylinder c;
    c.centre_xy = {number(n, where, "x"), number(n, where, "y")};
    c.radius_m = number(n, where, "radius");
    c.height_m = number(n, where, "height");
    c.texture_seed = seed++;
    s.cylinders.push_back(c);
  });
  each("boxes", [&](const yaml::Node& n, const std::string& where) {
    Box b;
    b.min_corner = vector3(n, where, "min");
    b.max_corner = vector3(n, where, "max");
    b.texture_seed = seed++;
    s.boxes.push_back(b);
  });
  auto present = [&](const char* key) {
    const yaml::Node* v = root.find(key);
    return v != nullptr && !v->is_null();
  };
  if (present("sky_gray")) s.sky_gray = number(root, "", "sky_gray");
  if (present("start")) s.start = vector3(root, "", "start");
  if (present("goal")) s.goal = vector3(root, "", "goal");
  try {
    s.validate();
  } catch (const Error& e) {
    detail::fail("scene '", path, "': ", std::string(e.what()).substr(12));  // drop the prefix
  }
  return s;
}

}  // namespace depthavoid::sim
