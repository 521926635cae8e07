// hoifit: the Vulkan renderer on a Vulkan context that already exists (backend.cpp's
// automatic choice looks at the chosen device before deciding, without a second instance).
#pragma once
#include <memory>

#include "hoifit/raster.hpp"
#include "vulkan/context.hpp"

namespace hoifit {

// Throws hoifit::Error(NoDevice) when the context's device cannot run the renderer.
std::unique_ptr<Rasterizer> make_vulkan_rasterizer(std::shared_ptr<vk::Context> context);

}  // namespace hoifit
