#include <gtest/gtest.h>

#include "test_support.hpp"

TEST(TestSupport, BundledPairsLoadAndMatch) {
  for (const char* folder : depthavoid::test::kPairs) {
    const depthavoid::DepthImage d = depthavoid::test::sgbm_of_pair(folder, {320, 240});
    EXPECT_EQ(d.width(), 320);
    int valid = 0;
    for (int y = 0; y < d.height(); ++y)
      for (int x = 0; x < d.width(); ++x) valid += d.at(x, y) >= 0;
    EXPECT_GT(valid, d.width() * d.height() / 2) << folder;
  }
}
