#pragma once

#define DEPTHAVOID_VERSION_MAJOR 0
#define DEPTHAVOID_VERSION_MINOR 1
#define DEPTHAVOID_VERSION_PATCH 0

namespace depthavoid {
inline constexpr const char* kVersion = "0.1.0";
}  // namespace depthavoid
