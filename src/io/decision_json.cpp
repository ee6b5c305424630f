// A Decision as the command's decision JSON (decision_json.hpp).

#include "depthavoid/io/decision_json.hpp"

#include <charconv>
#include <cmath>
#include <string>

namespace depthavoid {
namespace {

// Writes an object's members in the order they are added: the caller adds them sorted by key.
class Object {
 public:
  explicit Object(std::string& out) : out_(out) { out_ += '{'; }
  ~Object() { out_ += '}'; }
  Object(const Object&) = delete;
  Object& operator=(const Object&) = delete;

  std::string& key(const char* name) {
    if (!first_) out_ += ',';
    first_ = false;
    out_ += '"';
    out_ += name;  // the keys are the fixed ASCII names below: nothing to escape
    out_ += "\":";
    return out_;
  }

 private:
  std::string& out_;
  bool first_ = true;
};

void real(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buffer[64];
  const std::to_chars_result r = std::to_chars(buffer, buffer + sizeof buffer, v);  // shortest round trip
  std::string text(buffer, r.ptr);
  if (text.find_first_of(".e") == std::string::npos) text += ".0";
  out += text;
}

void reals(std::string& out, std::initializer_list<double> values) {
  out += '[';
  bool first = true;
  for (const double v : values) {
    if (!first) out += ',';
    first = false;
    real(out, v);
  }
  out += ']';
}

void text(std::string& out, const char* s) {
  out += '"';
  out += s;  // the names of DecisionSource and YawHint: plain ASCII words
  out += '"';
}

void flag(std::string& out, bool b) { out += b ? "true" : "false"; }

}  // namespace

std::string decision_to_json(const Decision& d, double matching_us) {
  std::string out;
  out.reserve(640);
  {
    Object o(out);
    flag(o.key("budget_exhausted"), d.budget_exhausted);
    {
      Object c(o.key("counts"));
      c.key("candidates") += std::to_string(d.counts.candidates);
      c.key("cells_visited") += std::to_string(d.counts.cells_visited);
      c.key("corridors_tested") += std::to_string(d.counts.corridors_tested);
      c.key("corridors_unseen") += std::to_string(d.counts.corridors_unseen);
      c.key("dark_cells") += std::to_string(d.counts.dark_cells);
      c.key("occlusion_pixels") += std::to_string(d.counts.occlusion_pixels);
      c.key("sky_pixels") += std::to_string(d.counts.sky_pixels);
      c.key("specks_removed") += std::to_string(d.counts.specks_removed);
      c.key("too_near_pixels") += std::to_string(d.counts.too_near_pixels);
      c.key("unknown_pixels") += std::to_string(d.counts.unknown_pixels);
    }
    real(o.key("decision_distance_m"), d.decision_distance_m);
    real(o.key("free_distance_far_m"), d.free_distance_far_m);  // the far end of its depth interval
    real(o.key("free_distance_m"), d.free_distance_m);          // null: no obstacle in the corridor
    flag(o.key("goal_behind"), d.goal_behind);
    flag(o.key("goal_clamped"), d.goal_clamped);
    if (d.hover()) {
      o.key("pixel") += "null";
    } else {
      reals(o.key("pixel"), {d.pixel.x(), d.pixel.y()});
    }
    text(o.key("source"), to_string(d.source));
    reals(o.key("target_camera"), {d.target_cam.x(), d.target_cam.y(), d.target_cam.z()});
    reals(o.key("target_vehicle"), {d.target_vehicle.x(), d.target_vehicle.y(), d.target_vehicle.z()});
    {
      Object t(o.key("timings_us"));
      real(t.key("matching"), matching_us);
      real(t.key("prepare"), d.timings.prepare_us);
      real(t.key("pyramid"), d.timings.pyramid_us);
      real(t.key("select"), d.timings.select_us);
      real(t.key("sky"), d.timings.sky_us);
      real(t.key("speck"), d.timings.speck_us);
      real(t.key("total"), d.timings.total_us);
      real(t.key("tracking"), d.timings.tracking_us);
    }
    text(o.key("yaw_hint"), to_string(d.yaw_hint));
  }
  return out;
}

}  // namespace depthavoid
