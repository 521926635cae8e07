// The cheapest chain through per-frame states: the motion rescan's Viterbi pass
// (search.cpp, SearchOptions::rescan_at).
#pragma once

#include <cstddef>
#include <vector>

namespace hoifit {

struct ChainState {
  double value = 0;  // the part's motion in this state
  double cost = 0;   // the frame's own cost in it (its mask term)
};

// states[t]: frame t's states (at least one each). A chain picks one state per frame; its
// cost is the sum of the picked states' costs plus step_weight[t] (value_t - value_{t+1})^2
// for every step t -> t+1 (step_weight has one entry per step, frames - 1). Returns the
// picked state per frame of a cheapest chain; among equally cheap ones, the one whose
// states have the lowest indices from the last frame back (so state 0 everywhere wins a
// tie with any other). Exact (dynamic programming, O(frames x states^2)). Throws
// std::invalid_argument on a frame without states or a step_weight of the wrong length.
std::vector<std::size_t> cheapest_chain(const std::vector<std::vector<ChainState>>& states,
                                        const std::vector<double>& step_weight);

}  // namespace hoifit
