#pragma once
// Shared helpers of the test suite: seeds and case counts (overridable), bundled data, SGBM.
//
// DEPTHAVOID_TEST_SEED=N     changes the base seed of every randomised test (default 20261214)
// DEPTHAVOID_TEST_SCALE=K    multiplies every randomised test's case count by K (default 1)

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <random>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

// DEPTHAVOID_TEST_ASAN is defined (as 1) when this build runs under AddressSanitizer (GCC's
// __SANITIZE_ADDRESS__, Clang's __has_feature(address_sanitizer)) and not defined otherwise.
#if defined(__SANITIZE_ADDRESS__)
#define DEPTHAVOID_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DEPTHAVOID_TEST_ASAN 1
#endif
#endif

namespace depthavoid::test {

/// Runs `f`, expects it to throw depthavoid::Error, and returns the message.
inline std::string error_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const depthavoid::Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw a non-depthavoid exception: " << e.what();
    return "";
  }
  ADD_FAILURE() << "did not throw";
  return "";
}

/// Expects an Error whose message starts with "depthavoid:" and contains every fragment.
inline void expect_error(const std::function<void()>& f, std::initializer_list<std::string> fragments) {
  const std::string message = error_message(f);
  EXPECT_EQ(message.rfind("depthavoid:", 0), 0u) << message;
  for (const std::string& fragment : fragments) {
    EXPECT_NE(message.find(fragment), std::string::npos)
        << "message '" << message << "' does not contain '" << fragment << "'";
  }
}

inline std::uint64_t base_seed() {
  const char* s = std::getenv("DEPTHAVOID_TEST_SEED");
  return s != nullptr ? std::strtoull(s, nullptr, 10) : 20261214ULL;
}

/// `default_count` times DEPTHAVOID_TEST_SCALE.
inline int case_count(int default_count) {
  const char* s = std::getenv("DEPTHAVOID_TEST_SCALE");
  const long scale = s != nullptr ? std::strtol(s, nullptr, 10) : 1;
  return default_count * static_cast<int>(scale > 0 ? scale : 1);
}

/// Expects `message` to come from depthavoid::Error ("depthavoid: " prefix) and to mention `what`.
inline void expect_error_naming(const std::string& message, const std::string& what) {
  EXPECT_EQ(message.rfind("depthavoid: ", 0), 0u) << message;
  EXPECT_NE(message.find(what), std::string::npos) << "'" << message << "' should mention '" << what << "'";
}

/// A fresh temporary directory named after the running test, removed (with its contents) on
/// destruction.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const std::string test = info != nullptr ? std::string(info->test_suite_name()) + "_" + info->name() : "none";
    path_ = std::filesystem::temp_directory_path() /
            ("depthavoid_test_" + test + "_" + std::to_string(std::random_device{}()) + "_" +
             std::to_string(counter.fetch_add(1)));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

/// A generator seeded from the base seed and a per-test salt, so tests do not share streams.
inline std::mt19937_64 rng(std::uint64_t salt) { return std::mt19937_64(base_seed() ^ (salt * 0x9E3779B97F4A7C15ULL)); }

/// Absolute path of a bundled data file, e.g. data_path("middlebury2014-motorcycle/left.png").
inline std::string data_path(const std::string& relative) { return std::string(DEPTHAVOID_DATA_DIR) + "/" + relative; }

/// Reads a bundled image; fails the calling test loudly when it is missing.
inline cv::Mat read_image(const std::string& relative, int flags = cv::IMREAD_GRAYSCALE) {
  cv::Mat m = cv::imread(data_path(relative), flags);
  if (m.empty()) throw std::runtime_error("test data missing: " + data_path(relative));
  return m;
}

/// The bundled Middlebury pairs (folder names under examples/data).
inline const char* const kPairs[] = {"middlebury2014-motorcycle", "middlebury2003-cones", "middlebury2006-aloe"};

/// cv::StereoSGBM output (raw d = 16·δ, invalid −16) of a bundled pair, optionally resized.
inline DepthImage sgbm_of_pair(const std::string& folder, cv::Size size = {}, int num_disparities = 64) {
  cv::Mat left = read_image(folder + "/left.png");
  cv::Mat right = read_image(folder + "/right.png");
  if (size.area() > 0) {
    cv::resize(left, left, size, 0, 0, cv::INTER_AREA);
    cv::resize(right, right, size, 0, 0, cv::INTER_AREA);
  }
  auto sgbm =
      cv::StereoSGBM::create(0, num_disparities, 5, 8 * 25, 32 * 25, 1, 0, 10, 100, 2, cv::StereoSGBM::MODE_SGBM);
  cv::Mat disparity;
  sgbm->compute(left, right, disparity);
  return DepthImage::from_matcher(disparity);
}

/// The depth code d = round(16·b·f / z) of depth `z` (m) for a camera with doffs = 0.
inline std::int16_t code_of_depth(const StereoGeometry& g, double z) {
  return static_cast<std::int16_t>(std::lround(16.0 * g.bf() / z));
}

/// Uniform 8-bit noise: a left image that is textured everywhere (the sky rule never fires).
inline cv::Mat noise_image(int width, int height, std::uint64_t seed) {
  cv::Mat m(height, width, CV_8UC1);
  cv::RNG r(seed);
  r.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

/// Uniform noise smoothed by a 3×3 Gaussian (σ 0.8): a textured left image on which the sky
/// rule never fires and the tracker tracks well.
inline cv::Mat textured_image(int width, int height, std::uint64_t seed) {
  cv::Mat m = noise_image(width, height, seed);
  cv::GaussianBlur(m, m, cv::Size(3, 3), 0.8);
  return m;
}

/// The paper's rig (§5): 64° horizontal field of view, baseline 0.30 m, at this size.
inline StereoGeometry paper_rig(int width, int height) {
  return StereoGeometry::from_fov(width, height, 64.0 * 3.14159265358979323846 / 180.0, 0.30);
}

}  // namespace depthavoid::test
