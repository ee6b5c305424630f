#pragma once
// Umbrella header: core, stereo, io and viz (the simulator: depthavoid/sim.hpp). The CMake
// target depthavoid::depthavoid links all of them; each part has its own umbrella
// (depthavoid/core.hpp, stereo.hpp, io.hpp, viz.hpp, sim.hpp) and target (depthavoid::core, ...).

#include "depthavoid/core.hpp"
#include "depthavoid/io.hpp"
#include "depthavoid/stereo.hpp"
#include "depthavoid/viz.hpp"
