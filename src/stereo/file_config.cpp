// The command's config file (file_config.hpp): the avoider's keys are the io part's
// (src/io/config_io.cpp), the matcher's section is read and written here, beside the matcher,
// with the same visitors (src/io/config_visitor.hpp).

#include "depthavoid/stereo/file_config.hpp"

#include <string>

#include "../io/config_visitor.hpp"
#include "depthavoid/io/yaml.hpp"

namespace depthavoid {
namespace {

constexpr detail::Spelling<MatcherAlgorithm> kAlgorithms[] = {{"sgbm", MatcherAlgorithm::kSGBM},
                                                              {"bm", MatcherAlgorithm::kBM}};

// A visitor of config_visitor.hpp that also takes the matcher table's enumerated field.
template <typename Visitor>
struct MatcherVisitor : Visitor {
  using Visitor::Visitor;
  void algorithm(const char* name, MatcherAlgorithm& value, const char* comment) {
    this->choice(name, value, kAlgorithms, comment);
  }
};

// The matcher's table: the section `matcher:`.
template <typename Visitor>
void visit_matcher_fields(StereoMatcherConfig& m, Visitor&& v) {
  v.begin("matcher");
  v.algorithm("algorithm", m.algorithm, "sgbm or bm");
  v.number("nearest_distance_m", m.nearest_distance_m, "m; 0: numDisparities = width/8");
  v.integer("num_disparities", m.num_disparities, "px, multiple of 16; 0: derived");
  v.integer("min_disparity", m.min_disparity, "px");
  v.integer("block_size", m.block_size, "px, odd; 0: derived from the width");
  v.integer("p1", m.p1, "SGBM; 0: 8*block^2");
  v.integer("p2", m.p2, "SGBM; 0: 32*block^2");
  v.integer("disp12_max_diff", m.disp12_max_diff, "px; -1: off");
  v.integer("pre_filter_cap", m.pre_filter_cap, "");
  v.integer("uniqueness_ratio", m.uniqueness_ratio, "%");
  v.integer("speckle_window_size", m.speckle_window_size, "px; 0: OpenCV's own filter off");
  v.integer("speckle_range", m.speckle_range, "");
  v.flag("sgbm_full_dp", m.sgbm_full_dp, "0/1; SGBM MODE_HH");
  v.integer("bm_texture_threshold", m.bm_texture_threshold, "BM only");
  v.number("min_texture", m.min_texture, "gray levels; 0: off; weaker block texture becomes invalid");
  v.number("lr_max_difference_px", m.lr_max_difference_px, "px; left-right check after matching (<= 0: off)");
  v.number("disparity_sigma_px", m.disparity_sigma_px,
           "px; the matcher's disparity uncertainty (the avoider's at least)");
  v.end();
}

// The avoider's table at the top level, then the matcher's.
template <typename Visitor>
void visit_file_fields(FileConfig& c, Visitor& v) {
  detail::visit_avoider_fields(c.avoider, v);
  visit_matcher_fields(c.matcher, v);
}

}  // namespace

void FileConfig::validate() const {
  avoider.validate();
  matcher.validate();
}

void read_config(const std::string& path, FileConfig& config) {
  detail::read_config_fields<MatcherVisitor<detail::ConfigReader>, MatcherVisitor<detail::ConfigKeys>>(
      detail::read_config_tree(path), path, config, [](FileConfig& c, auto& v) { visit_file_fields(c, v); });
}

std::string config_to_yaml(const FileConfig& config) {
  StereoMatcherConfig matcher = config.matcher;
  MatcherVisitor<detail::ConfigWriter> writer;
  visit_matcher_fields(matcher, writer);
  return config_to_yaml(config.avoider) + writer.out.str();
}

}  // namespace depthavoid
