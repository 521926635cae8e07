// hoifit: choosing a renderer backend.
#pragma once
#include <memory>
#include <string>

#include "hoifit/raster.hpp"

namespace hoifit {

// backend: "auto" (Vulkan when a device exists and is not a CPU implementation such as
// lavapipe, unless a device was asked for by index or HOIFIT_DEVICE; else the CPU path,
// with a one-line notice on stderr), "vulkan" (error when there is none) or "cpu".
// device: see make_vulkan_rasterizer. cpu_threads: the CPU backend's threads (0: all
// hardware threads), as make_cpu_rasterizer.
std::unique_ptr<Rasterizer> make_rasterizer(const std::string& backend, int device = -1,
                                            unsigned cpu_threads = 0);

}  // namespace hoifit
