#pragma once
// A candidate ray pixel proposed by a selector; the facade tests its corridor and scores it.

namespace depthavoid {

struct Candidate {
  double x_px = 0.0;  ///< ray pixel x (px), sub-pixel for cell centres
  double y_px = 0.0;  ///< ray pixel y (px)
  int level = 0;      ///< quadtree: pyramid level of the dark cell; ring: 1 or 2 (step)
};

}  // namespace depthavoid
