#pragma once
// depthavoid::viz: pictures of the chain (what the avoider saw and decided). Links core.

#include "depthavoid/viz/evaluation_view.hpp"
#include "depthavoid/viz/visualize.hpp"
