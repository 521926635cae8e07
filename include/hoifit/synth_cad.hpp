// hoifit: procedural articulated CAD models for the synthetic benchmark (issue 4, part 1).
//
// Every evaluation category has several distinct models (different hinges, numbers of
// doors or drawers, proportions), so that choosing the model is a real decision. Each
// model is in the canonical CAD frame (REFERENCE.md §1): its box is centred on the origin
// and its largest extent is 1 (so it fills the unit cube [-0.5, 0.5]^3 along that axis),
// up +y, front +z. Every part is made of closed components (boxes, cylinders); bodies are
// hollow where the real object opens (cabinets, fridges, ovens), solid where it is closed
// (washing machines, trashcans, laptops). A model has about kSynthTriangleTarget
// triangles in total (the faces are subdivided to reach it; within 10 %).
//
// Joints open for positive motion, from 0 (closed, the rest pose) to a realistic upper
// limit: side-hinged doors 0..100-120 degrees (radians in the model), bottom-hinged doors
// 0..85-90, lids 0..90-150; drawers slide along +z by 0..85 % of their bin's depth (model
// units).
// Each movable part has 3 to 6 contact vertices of its own, where a hand grabs it: on its
// handle, or on the edge opposite its hinge.
//
// Models are built deterministically (no randomness): the same call gives the same bytes.
// Ids are stable: "synth_<category>_<nn>", nn = 01, 02, ...; parts are named
// "<k>_rescaled_sapien" like those read_cad_model returns.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hoifit/model.hpp"

namespace hoifit {

inline constexpr uint32_t kSynthTriangleTarget = 2500;

// The 9 evaluation categories, in REFERENCE.md §1's order.
std::vector<std::string> synth_categories();

// The models of one category, in id order; each passes validate_model. Throws Error
// (BadInput) "unknown synthetic CAD category \"<name>\"" for any other name.
std::vector<ArticulatedModel> make_category_models(std::string_view category);

// The size (x, y, z extents in cm) of the real object a model of make_category_models was
// designed as, given its id ("synth_<category>_<nn>"); nullopt for any other id. The model
// itself is normalised (largest extent 1); the synthetic scenes draw their objects around
// this size, as an annotated CAD model has the proportions of the object it was chosen for.
std::optional<std::array<double, 3>> synth_model_size_cm(const std::string& id);

}  // namespace hoifit
