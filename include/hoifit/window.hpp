#pragma once
// hoifit: the interaction window inferred from a video's masks and palms (`--window auto`,
// the default; search.hpp), and the masks' majority reduction it and the search share.
//
// The window is the run of frames whose mask differs from both the object's state before
// it and its state after it: a two-change-point split of the frames into before / inside /
// after, each state's mask the majority of its frames' masks (the masks reduced by up to
// 4x first, not below 32 px: D3D-HOI's 256 px masks at 64; this removes most single-pixel
// boundary noise of estimated masks), minimising the frames' distances to their state's
// mask (|A xor B| / |A or B|) plus a cost per frame inside of about the noise of a still
// frame. It is widened by one frame at each end, as
// the reference's rule on jointstate.txt counts both frames of every change, and its ends
// are trimmed to frames with a palm within 5 % of the mask size of a mask pixel (down to
// one frame: a video where no palm comes near keeps one frame of its window). From the
// video's own masks, whatever --mask-size.
#include <cstdint>
#include <string>
#include <vector>

#include "hoifit/video.hpp"

namespace hoifit {

// The inferred interaction window, and a description of how it was found (hoifit inspect
// and result.json's settings.window_how print it).
struct InferredWindow {
  std::vector<uint32_t> frames;
  std::string how;
};
InferredWindow infer_interaction_frames(const Video& video);

// The masks reduced to `size` (a divisor of the mask size) by majority over blocks (a block
// pixel is 1 when at least half its pixels are). Error (BadInput) if size does not divide.
std::vector<std::vector<float>> reduce_masks(const std::vector<std::vector<float>>& masks,
                                             uint32_t mask_size, uint32_t size);

}  // namespace hoifit
