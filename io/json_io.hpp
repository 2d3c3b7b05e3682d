// JSON writers (nlohmann-json). Matrices are arrays of rows; vectors are arrays.
#pragma once

#include <string>

#include "core/inspect.hpp"

namespace uvs {

/// The JSON `uvs model` prints: H, G, C qdot, tool pose, points (base position, depth,
/// pixel) and the desired pixels, with units in the key names' documentation (README).
std::string ModelSnapshotToJson(const ModelSnapshot& m);

}  // namespace uvs
