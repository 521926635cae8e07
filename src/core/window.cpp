// The interaction window inferred from the masks and palms (window.hpp).
#include "hoifit/window.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "hoifit/error.hpp"

namespace hoifit {
namespace {

// The inferred window's cost per frame inside it, in units of the video's noise level
// (infer_interaction_frames). Chosen by the window's overlap with the truth's (frames in
// both / in either, `hoifit inspect`), mean over the d3d-preset benchmark videos (seed 1, 3
// per category: 0.811; held out, seed 11: 0.703, the rule it replaced 0.578): 1 gave
// 0.786, 1.5 0.775; clean videos 0.80 at every value from 0.75 to 1.5.
constexpr double kWindowFrameCost = 1.25;

// Distance (mask pixels) from (x, y) to the nearest pixel centre of the mask; +inf if empty.
double distance_to_mask(const std::vector<float>& mask, int size, double x, double y) {
  double best = std::numeric_limits<double>::infinity();
  for (int row = 0; row < size; ++row) {
    const double dy = row + 0.5 - y;
    if (dy * dy >= best) continue;
    for (int col = 0; col < size; ++col) {
      if (mask[std::size_t(row) * size + col] <= 0) continue;
      const double dx = col + 0.5 - x;
      best = std::min(best, dx * dx + dy * dy);
    }
  }
  return std::sqrt(best);
}

}  // namespace

std::vector<std::vector<float>> reduce_masks(const std::vector<std::vector<float>>& masks,
                                             uint32_t mask_size, uint32_t size) {
  if (size == 0 || mask_size % size != 0) {
    throw bad_input("--mask-size " + std::to_string(size) +
                    " does not divide the video's mask size " + std::to_string(mask_size));
  }
  const uint32_t f = mask_size / size;
  std::vector<std::vector<float>> out;
  for (const std::vector<float>& mask : masks) {
    std::vector<float> reduced(std::size_t(size) * size, 0.0f);
    for (uint32_t y = 0; y < size; ++y) {
      for (uint32_t x = 0; x < size; ++x) {
        uint32_t count = 0;
        for (uint32_t dy = 0; dy < f; ++dy) {
          for (uint32_t dx = 0; dx < f; ++dx) {
            count += mask[std::size_t(y * f + dy) * mask_size + x * f + dx] > 0 ? 1 : 0;
          }
        }
        reduced[std::size_t(y) * size + x] = 2 * count >= f * f ? 1.0f : 0.0f;
      }
    }
    out.push_back(std::move(reduced));
  }
  return out;
}

InferredWindow infer_interaction_frames(const Video& video) {
  const std::size_t T = video.frame_count();
  const int size = video.mask_size;
  const int side = std::max(video.width, video.height);
  const double factor = double(side) / size;
  const double pad_x = 0.5 * (side - video.width), pad_y = 0.5 * (side - video.height);
  InferredWindow out;
  if (T < 2) {
    out.how = "fewer than two frames: no interaction window";
    return out;
  }
  // The masks reduced by majority, by up to 4x and not below 32 pixels: removes most
  // single-pixel boundary noise of estimated masks while a moving part still changes many
  // reduced pixels.
  uint32_t reduced_size = uint32_t(size);
  while (reduced_size % 2 == 0 && reduced_size > 32 && uint32_t(size) / reduced_size < 4) {
    reduced_size /= 2;
  }
  const std::vector<std::vector<float>> masks =
      reduce_masks(video.masks, uint32_t(size), reduced_size);
  const std::size_t n = masks[0].size();
  std::vector<std::vector<uint8_t>> bits(T, std::vector<uint8_t>(n, 0));
  for (std::size_t t = 0; t < T; ++t)
    for (std::size_t i = 0; i < n; ++i) bits[t][i] = masks[t][i] > 0 ? 1 : 0;
  // |A xor B| / |A or B| of frame t's mask and a mask m (0 when both are empty).
  auto distance = [&](std::size_t t, const std::vector<uint8_t>& m) {
    double x = 0, u = 0;
    for (std::size_t i = 0; i < n; ++i) {
      x += bits[t][i] != m[i];
      u += bits[t][i] | m[i];
    }
    return u > 0 ? x / u : 0.0;
  };
  // The noise level: the lower quartile of the changes between consecutive frames (at least
  // a quarter of a video is still), and a floor of 0.3 % (clean masks do not change at all).
  std::vector<double> change(T - 1, 0.0);
  for (std::size_t t = 0; t + 1 < T; ++t) change[t] = distance(t, bits[t + 1]);
  std::vector<double> sorted = change;
  std::sort(sorted.begin(), sorted.end());
  const double noise = sorted[sorted.size() / 4];
  const double cost = kWindowFrameCost * std::max(noise, 0.003);
  // The window [a, b] splits the video into the object's state before the interaction, the
  // interaction, and the state after it: it minimises the frames' distances before a to their
  // majority mask, after b to theirs, plus `cost` per frame inside. A frame joins the window
  // when its mask differs from both states by more than about the noise of a still frame.
  // A state's majority mask: a pixel is 1 when at least half its frames have it; the counts
  // grow by one frame per candidate end.
  std::vector<double> before(T + 1, 0.0), after(T, 0.0);  // frames < a; frames > b
  std::vector<uint32_t> count(n, 0);
  std::vector<uint8_t> state(n, 0);
  auto set_state = [&](std::size_t frames) {
    for (std::size_t i = 0; i < n; ++i) state[i] = 2 * count[i] >= frames ? 1 : 0;
  };
  for (std::size_t a = 1; a <= T; ++a) {
    for (std::size_t i = 0; i < n; ++i) count[i] += bits[a - 1][i];
    set_state(a);
    for (std::size_t t = 0; t < a; ++t) before[a] += distance(t, state);
  }
  std::fill(count.begin(), count.end(), 0u);
  for (std::size_t b = T - 1; b-- > 0;) {
    for (std::size_t i = 0; i < n; ++i) count[i] += bits[b + 1][i];
    set_state(T - 1 - b);
    for (std::size_t t = b + 1; t < T; ++t) after[b] += distance(t, state);
  }
  double best = std::numeric_limits<double>::infinity();
  std::size_t first = 0, last = 0;
  for (std::size_t a = 0; a < T; ++a) {
    for (std::size_t b = a; b < T; ++b) {
      const double total = before[a] + after[b] + cost * double(b - a + 1);
      if (total < best) best = total, first = a, last = b;  // the first of equals
    }
  }
  // The reference's interaction frames are both frames of every change (t and t + 1), so the
  // last frame of the state before and the first of the state after belong to the window.
  if (first > 0) --first;
  if (last + 1 < T) ++last;
  // The hand is at the object during an interaction: ends without a palm within 5 % of the
  // mask size of a mask pixel are trimmed.
  const double radius = 0.05 * size;
  std::vector<bool> near(T, false);
  for (std::size_t t = 0; t < T; ++t) {
    if (!video.humans[t]) continue;
    for (uint32_t palm : {video.body.left_palm, video.body.right_palm}) {
      const auto& p = video.humans[t]->vertices_2d.at(palm);
      const double x = (p[0] + pad_x) / factor, y = (p[1] + pad_y) / factor;
      if (distance_to_mask(video.masks[t], size, x, y) <= radius) near[t] = true;
    }
  }
  const std::size_t found_first = first, found_last = last;
  while (first < last && !near[first]) ++first;
  while (last > first && !near[last]) --last;
  for (std::size_t t = first; t <= last; ++t) out.frames.push_back(uint32_t(t));

  char text[400];
  std::snprintf(text, sizeof text,
                "the frames whose mask (at %u px) differs from both the state before and the "
                "state after them, at %.4f per frame inside (%.2fx the lower-quartile change "
                "between frames %.4f, at least 0.003), widened by one frame at each end",
                reduced_size, cost, kWindowFrameCost, noise);
  out.how = text;
  if (first != found_first || last != found_last) {
    std::snprintf(text, sizeof text, "; %zu-%zu trimmed to %zu-%zu (no palm within %.1f mask "
                  "pixels of the mask at the ends)", found_first, found_last, first, last, radius);
    out.how += text;
  }
  return out;
}

}  // namespace hoifit
