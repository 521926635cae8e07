#include "core/chain.hpp"

#include <limits>
#include <stdexcept>

namespace hoifit {

std::vector<std::size_t> cheapest_chain(const std::vector<std::vector<ChainState>>& states,
                                        const std::vector<double>& step_weight) {
  const std::size_t T = states.size();
  if (T == 0) return {};
  if (step_weight.size() != T - 1) {
    throw std::invalid_argument("cheapest_chain: step_weight needs one entry per step");
  }
  for (const auto& frame : states) {
    if (frame.empty()) throw std::invalid_argument("cheapest_chain: a frame without states");
  }
  // cost[t][s]: the least cost of frames 0..t with frame t in state s; back[t][s]: frame
  // t-1's state on that chain (the lowest index among equals: the comparison is strict).
  std::vector<std::vector<double>> cost(T);
  std::vector<std::vector<std::size_t>> back(T);
  cost[0].resize(states[0].size());
  for (std::size_t s = 0; s < states[0].size(); ++s) cost[0][s] = states[0][s].cost;
  for (std::size_t t = 1; t < T; ++t) {
    cost[t].assign(states[t].size(), std::numeric_limits<double>::infinity());
    back[t].assign(states[t].size(), 0);
    for (std::size_t s = 0; s < states[t].size(); ++s) {
      for (std::size_t q = 0; q < states[t - 1].size(); ++q) {
        const double d = states[t - 1][q].value - states[t][s].value;
        const double total = cost[t - 1][q] + step_weight[t - 1] * d * d;
        if (total < cost[t][s]) cost[t][s] = total, back[t][s] = q;
      }
      cost[t][s] += states[t][s].cost;
    }
  }
  std::vector<std::size_t> picked(T);
  std::size_t s = 0;
  for (std::size_t k = 1; k < cost[T - 1].size(); ++k) {
    if (cost[T - 1][k] < cost[T - 1][s]) s = k;
  }
  for (std::size_t t = T; t-- > 0;) {
    picked[t] = s;
    if (t > 0) s = back[t][s];
  }
  return picked;
}

}  // namespace hoifit
