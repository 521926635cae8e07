// Where a hand grabs a movable part: the importer's choice of contact vertices.
// Internal to src/io/partnet_*.cpp.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "hoifit/model.hpp"
#include "hoifit/partnet.hpp"

namespace hoifit::partnet {

// Picks up to 5 vertices (at least 3 when the part has 3) of one part, given in the
// canonical frame (front +z), as indices into `vertices`, most central first:
//   - prismatic joint (drawer): the front face, the vertices that lead when the part opens
//     (largest extent along the opening direction), around its centre;
//   - revolute door: on the front face (+z), the band farthest from the hinge axis, spread
//     around the middle of that edge;
//   - revolute lid (or any other revolute part): the same band without the front-face
//     condition, i.e. the edge opposite the hinge.
// Deterministic: ties go to the lower index.
std::vector<uint32_t> pick_contacts(const std::vector<std::array<float, 3>>& vertices,
                                    const Joint& joint, PartnetPartKind kind);

}  // namespace hoifit::partnet
