#include "raillomer/graph/sliding_window.h"

#include <algorithm>
#include <set>
#include <stdexcept>

#include "raillomer/graph/linearization.h"

namespace raillomer {

SlidingWindow::SlidingWindow(SlidingWindowOptions options) : options_(std::move(options)) {
  if (options_.max_keyframes < 1) throw std::invalid_argument("SlidingWindow: max_keyframes must be >= 1");
}

void SlidingWindow::addVariable(Key key, const Eigen::VectorXd& ambient, ManifoldPtr manifold) {
  values_.insert(key, ambient, std::move(manifold));
}

void SlidingWindow::addState(StateId id, std::vector<Key> keys) {
  for (const State& s : states_)
    if (s.id == id) throw std::invalid_argument("SlidingWindow::addState: state " + std::to_string(id) + " exists");
  for (Key k : keys) {
    if (!values_.exists(k))
      throw std::invalid_argument("SlidingWindow::addState: add variable " + keyString(k) + " first");
    if (isStateKey(k)) throw std::invalid_argument("SlidingWindow::addState: " + keyString(k) + " is in another state");
  }
  states_.push_back(State{id, std::move(keys)});
}

void SlidingWindow::addFactor(FactorPtr factor) {
  for (Key k : factor->keys())
    if (!values_.exists(k))
      throw std::invalid_argument("SlidingWindow::addFactor: " + factor->name() + " names " + keyString(k) +
                                  ", which is not a variable of the window");
  graph_.add(std::move(factor));
}

SolveSummary SlidingWindow::optimize() { return graph_.solve(values_, options_.solver); }

bool SlidingWindow::isStateKey(Key k) const {
  for (const State& s : states_)
    if (std::find(s.keys.begin(), s.keys.end(), k) != s.keys.end()) return true;
  return false;
}

const SlidingWindow::State& SlidingWindow::state(StateId id) const {
  for (const State& s : states_)
    if (s.id == id) return s;
  throw std::invalid_argument("SlidingWindow: no state " + std::to_string(id));
}

std::vector<SlidingWindow::StateId> SlidingWindow::stateIds() const {
  std::vector<StateId> ids;
  for (const State& s : states_) ids.push_back(s.id);
  return ids;
}

const std::vector<Key>& SlidingWindow::stateKeys(StateId id) const { return state(id).keys; }

std::vector<Key> SlidingWindow::landmarksOnlyHeldBy(StateId id) const {
  const State& s = state(id);
  const std::set<Key> own(s.keys.begin(), s.keys.end());
  std::map<Key, bool> candidate;  // landmark -> still held only by this state
  for (const auto& f : graph_.factors()) {
    bool touches_state = false;
    for (Key k : f->keys()) touches_state = touches_state || own.count(k);
    for (Key k : f->keys()) {
      if (own.count(k) || isStateKey(k)) continue;
      auto it = candidate.find(k);
      if (it == candidate.end()) {
        candidate[k] = touches_state;
      } else {
        it->second = it->second && touches_state;
      }
    }
  }
  std::vector<Key> out;
  for (const auto& [k, only] : candidate)
    if (only) out.push_back(k);
  return out;
}

MarginalizationReport SlidingWindow::marginalizeOldest() {
  if (states_.empty()) throw std::logic_error("SlidingWindow::marginalizeOldest: window is empty");
  return marginalizeState(states_.front().id);
}

MarginalizationReport SlidingWindow::marginalizeState(StateId id) {
  std::vector<Key> keys = state(id).keys;
  const std::vector<Key> lm = landmarksOnlyHeldBy(id);
  keys.insert(keys.end(), lm.begin(), lm.end());
  return marginalizeKeys(keys);
}

MarginalizationReport SlidingWindow::marginalizeKeys(const std::vector<Key>& keys) {
  for (Key k : keys)
    if (!values_.exists(k)) throw std::invalid_argument("SlidingWindow::marginalizeKeys: no variable " + keyString(k));
  MarginalizationResult res = marginalize(graph_.factors(), values_, keys, options_.marginalization);

  // Drop the absorbed factors (every factor touching a marginalized key), then the keys.
  const std::set<Key> marg(keys.begin(), keys.end());
  auto& fs = graph_.factors();
  fs.erase(std::remove_if(fs.begin(), fs.end(),
                          [&](const FactorPtr& f) {
                            for (Key k : f->keys())
                              if (marg.count(k)) return true;
                            return false;
                          }),
           fs.end());
  for (Key k : keys) values_.erase(k);
  for (auto& s : states_)
    s.keys.erase(std::remove_if(s.keys.begin(), s.keys.end(), [&](Key k) { return marg.count(k) != 0; }), s.keys.end());
  states_.erase(std::remove_if(states_.begin(), states_.end(), [](const State& s) { return s.keys.empty(); }),
                states_.end());
  if (res.prior) graph_.add(res.prior);
  last_prior_ = res.prior;
  return res.report;
}

Eigen::MatrixXd SlidingWindow::marginalCovariance(const std::vector<Key>& keys) const {
  return raillomer::marginalCovariance(graph_.factors(), values_, values_.keys(), keys);
}

}  // namespace raillomer
