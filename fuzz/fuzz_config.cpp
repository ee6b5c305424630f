// The config YAML: read_config over the defaults (FileConfig, the command's; and AvoiderConfig, the
// io part's own), then the avoider built from it and one frame through it (a config must not make
// the avoider allocate without bound or fail later). Asserts: only a one-line Error escapes
// (read_config and validate()); what loads round-trips: config_to_yaml of it, read back over the
// defaults, prints the same text; where the FileConfig reader takes a file, the AvoiderConfig
// reader reads the same avoider or refuses the file's matcher section; the avoider takes it.

#include <cstdint>
#include <fstream>
#include <string>

#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/io/config_io.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "fuzz_common.hpp"

using namespace depthavoid;
using depthavoid_fuzz::only_error_escapes;

extern "C" int LLVMFuzzerInitialize(int*, char***) { return depthavoid_fuzz::init_opencv(); }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const depthavoid_fuzz::InputFile input("config.yaml"), copy("copy.yaml");
  const std::string& path = input.write(data, size);
  AvoiderConfig avoider_only;
  std::string refusal;
  const bool avoider_loaded = only_error_escapes("read_config (AvoiderConfig)", path, [&] {
    try {
      read_config(path, avoider_only);
    } catch (const Error& e) {
      refusal = e.what();
      throw;
    }
  });
  FileConfig config;
  if (!only_error_escapes("read_config", path, [&] { read_config(path, config); })) return 0;
  DEPTHAVOID_FUZZ_CHECK(avoider_loaded ? config_to_yaml(avoider_only) == config_to_yaml(config.avoider)
                                       : refusal.find("'matcher' is the stereo matcher's section") != std::string::npos,
                        "the AvoiderConfig reader: another avoider, or refused with: " + refusal);
  const std::string text = config_to_yaml(config);
  {
    std::ofstream out(copy.path(), std::ios::binary | std::ios::trunc);
    out << text;
  }
  FileConfig back;
  only_error_escapes("read_config (round trip)", copy.path(), [&] { read_config(copy.path(), back); });
  DEPTHAVOID_FUZZ_CHECK(config_to_yaml(back) == text, "round trip: another config");
  try {
    config.avoider.validate();
    const StereoGeometry g = StereoGeometry::from_fov(64, 48, 1.1, 0.3);
    ObstacleAvoider avoider(g, config.avoider);
    Frame frame;
    frame.left = cv::Mat(48, 64, CV_8UC1, cv::Scalar(90));
    frame.depth = DepthImage(64, 48, 16 * 4);
    (void)avoider.process(frame);
  } catch (const Error& e) {
    // unseen_left/right_columns are bounded by the width of the camera, which a config cannot
    // know: those are the avoider's Errors a valid config may still give.
    const std::string m = e.what();
    DEPTHAVOID_FUZZ_CHECK(m.find("unseen_") != std::string::npos, "a config that loads is refused: " + m);
  }
  return 0;
}
