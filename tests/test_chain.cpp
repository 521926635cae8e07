// The motion rescan's Viterbi pass (src/core/chain.hpp) against brute force.
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>

#include "core/chain.hpp"

namespace hoifit {
namespace {

double chain_cost(const std::vector<std::vector<ChainState>>& states,
                  const std::vector<double>& step_weight, const std::vector<std::size_t>& pick) {
  double cost = 0;
  for (std::size_t t = 0; t < states.size(); ++t) {
    cost += states[t][pick[t]].cost;
    if (t + 1 < states.size()) {
      const double d = states[t][pick[t]].value - states[t + 1][pick[t + 1]].value;
      cost += step_weight[t] * d * d;
    }
  }
  return cost;
}

// Every chain of small random problems (1-6 frames, 1-4 states, some steps unweighted, as
// the steps inside the interaction window are): the pass finds the least cost.
TEST(MotionChain, CheapestChainIsTheBruteForceMinimum) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    const std::size_t T = 1 + rng() % 6;
    std::vector<std::vector<ChainState>> states(T);
    for (auto& frame : states) {
      frame.resize(1 + rng() % 4);
      for (auto& s : frame) s = {2.0 * u(rng) - 1.0, u(rng)};
    }
    std::vector<double> step_weight(T - 1);
    for (double& w : step_weight) w = u(rng) < 0.3 ? 0.0 : 3.0 * u(rng);
    const std::vector<std::size_t> picked = cheapest_chain(states, step_weight);
    ASSERT_EQ(picked.size(), T);
    for (std::size_t t = 0; t < T; ++t) ASSERT_LT(picked[t], states[t].size());
    // Brute force over every chain (a mixed-radix counter).
    double best = std::numeric_limits<double>::infinity();
    std::vector<std::size_t> pick(T, 0);
    while (true) {
      best = std::min(best, chain_cost(states, step_weight, pick));
      std::size_t t = 0;
      while (t < T && ++pick[t] == states[t].size()) pick[t++] = 0;
      if (t == T) break;
    }
    EXPECT_NEAR(chain_cost(states, step_weight, picked), best, 1e-12) << "trial " << trial;
  }
}

// The smoothness decides between equally good frames: a frame whose own costs tie follows
// its neighbours; a held frame (one state) pulls its free neighbours toward it when the
// step is weighted, not when it is not; and all-zero costs keep state 0 everywhere.
TEST(MotionChain, StepsTieFramesToTheirNeighbours) {
  const std::vector<ChainState> free_frame{{0.0, 0.5}, {0.0, 0.5}, {1.0, 0.5}};
  // Frame 0 held at 1.0; frame 1 free with equal costs: it takes 1.0 (state 2).
  std::vector<std::vector<ChainState>> states{{{1.0, 0.0}}, free_frame};
  EXPECT_EQ(cheapest_chain(states, {1.0}), (std::vector<std::size_t>{0, 2}));
  // Unweighted step: nothing prefers 1.0, the tie keeps state 0.
  EXPECT_EQ(cheapest_chain(states, {0.0}), (std::vector<std::size_t>{0, 0}));
  // A frame whose mask term clearly prefers 0.0 overrides a weak pull.
  states[1] = {{1.0, 0.9}, {0.0, 0.1}};
  EXPECT_EQ(cheapest_chain(states, {0.5}), (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(cheapest_chain(states, {2.0}), (std::vector<std::size_t>{0, 0}));
  std::vector<std::vector<ChainState>> flat(5, {{0.3, 0.0}, {0.3, 0.0}});
  EXPECT_EQ(cheapest_chain(flat, std::vector<double>(4, 1.0)), std::vector<std::size_t>(5, 0));
}

TEST(MotionChain, BadShapesAreRefused) {
  EXPECT_TRUE(cheapest_chain({}, {}).empty());
  EXPECT_THROW(cheapest_chain({{{0.0, 0.0}}, {}}, {1.0}), std::invalid_argument);
  EXPECT_THROW(cheapest_chain({{{0.0, 0.0}}, {{0.0, 0.0}}}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace hoifit
