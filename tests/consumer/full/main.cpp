// A downstream project: builds against the installed package and runs one corridor test. It
// includes every umbrella header, so that each compiles from the installed prefix.
#include <cstdio>

#include <depthavoid/core.hpp>
#include <depthavoid/depthavoid.hpp>
#include <depthavoid/io.hpp>
#include <depthavoid/sim.hpp>
#include <depthavoid/stereo.hpp>
#include <depthavoid/viz.hpp>

int main() {
  using namespace depthavoid;
  const StereoGeometry camera = StereoGeometry::from_fov(64, 48, 64.0 * 3.14159265358979 / 180.0, 0.30);
  DepthImage depth(64, 48, DepthImage::kInfinity);  // all sky: free
  remove_specks(depth, SpeckFilterConfig{}, camera);
  DisparityPyramid pyramid(depth, 3);
  const CorridorResult r = test_corridor(pyramid, camera, CorridorConfig{}, {31.5, 23.5, 1.5, 30.0});
  std::printf("depthavoid %s: corridor %s\n", kVersion, r.free ? "free" : "blocked");
  return r.free ? 0 : 1;
}
