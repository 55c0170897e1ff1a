#pragma once
// A generic sliding window over keyframe states (graph core, item 5; paper section III-C, eq. 4).
// It owns the values and factors of the window. A state is a keyframe id with its blocks (e.g.
// X(i), V(i), B(i), C(i)); landmarks are keys that belong to no state. When the window holds more
// than `max_keyframes` states the caller marginalizes one: the oldest keyframe, or the
// second-newest frame when it is not a keyframe, together with the landmarks only it holds (every
// factor on them touches that state). Marginalized information becomes a MarginalizationPrior,
// which is an ordinary factor of the window from then on (so a later marginalization folds it in).
#include <cstdint>
#include <deque>
#include <vector>

#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/marginalization.h"
#include "raillomer/graph/solver_options.h"
#include "raillomer/graph/values.h"

namespace raillomer {

struct SlidingWindowOptions {
  int max_keyframes = 10;  // N_K of eq. 4
  MarginalizationOptions marginalization;
  SolverOptions solver;
};

class SlidingWindow {
 public:
  using StateId = std::uint64_t;

  explicit SlidingWindow(SlidingWindowOptions options);

  // Variables first, then the state that groups them (states are kept in insertion order).
  void addVariable(Key key, const Eigen::VectorXd& ambient, ManifoldPtr manifold);
  void addState(StateId id, std::vector<Key> keys);
  // Every key the factor names must already be a variable of the window.
  void addFactor(FactorPtr factor);

  SolveSummary optimize();

  bool needsMarginalization() const { return static_cast<int>(states_.size()) > options_.max_keyframes; }
  // Marginalizes the oldest state and the landmarks only it holds.
  MarginalizationReport marginalizeOldest();
  // Marginalizes the given state (e.g. the second-newest, non-keyframe one) and its landmarks.
  MarginalizationReport marginalizeState(StateId id);
  // Generic: marginalizes exactly these keys (states containing them are dropped if emptied).
  MarginalizationReport marginalizeKeys(const std::vector<Key>& keys);

  // Landmarks (keys of no state) every factor of which touches a key of this state.
  std::vector<Key> landmarksOnlyHeldBy(StateId id) const;

  const Values& values() const { return values_; }
  Values& values() { return values_; }
  const std::vector<FactorPtr>& factors() const { return graph_.factors(); }
  std::vector<StateId> stateIds() const;
  const std::vector<Key>& stateKeys(StateId id) const;
  size_t numStates() const { return states_.size(); }
  const std::shared_ptr<MarginalizationPrior>& lastPrior() const { return last_prior_; }
  const SlidingWindowOptions& options() const { return options_; }

  // Marginal covariance of `keys` given everything in the window (including the prior).
  Eigen::MatrixXd marginalCovariance(const std::vector<Key>& keys) const;

 private:
  struct State {
    StateId id;
    std::vector<Key> keys;
  };
  bool isStateKey(Key k) const;
  const State& state(StateId id) const;

  SlidingWindowOptions options_;
  Values values_;
  FactorGraph graph_;
  std::deque<State> states_;
  std::shared_ptr<MarginalizationPrior> last_prior_;
};

}  // namespace raillomer
