#pragma once
// depthavoid::sim: the closed-loop simulator (scene, renderer, flight, top-view plot; see
// docs/simulation.md). Links stereo (its matcher sees the rendered pairs) and through it io (its
// YAML reader reads the scene files). Not part of depthavoid/depthavoid.hpp.

#include "depthavoid/sim/flight.hpp"
#include "depthavoid/sim/plot.hpp"
#include "depthavoid/sim/renderer.hpp"
#include "depthavoid/sim/scene.hpp"
