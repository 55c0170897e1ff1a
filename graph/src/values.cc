#include "raillomer/graph/values.h"

#include <algorithm>
#include <stdexcept>

namespace raillomer {

void Values::insert(Key key, const Eigen::VectorXd& ambient, ManifoldPtr manifold) {
  if (!manifold) throw std::invalid_argument("Values::insert " + keyString(key) + ": null manifold");
  if (ambient.size() != manifold->AmbientSize())
    throw std::invalid_argument("Values::insert " + keyString(key) + ": " + std::to_string(ambient.size()) +
                                " values for a " + manifold->name() + " block of " +
                                std::to_string(manifold->AmbientSize()));
  auto [it, inserted] = blocks_.try_emplace(key);
  if (!inserted) throw std::invalid_argument("Values::insert: key " + keyString(key) + " exists");
  it->second.x.assign(ambient.data(), ambient.data() + ambient.size());
  it->second.manifold = std::move(manifold);
}

void Values::insertPose(Key key, const Eigen::Isometry3d& T_w_b) { insert(key, poseToAmbient(T_w_b), manifolds::pose()); }

void Values::insertVector(Key key, const Eigen::VectorXd& v) {
  insert(key, v, manifolds::vector(static_cast<int>(v.size())));
}

void Values::update(Key key, const Eigen::VectorXd& ambient) {
  Block& b = block(key);
  if (ambient.size() != static_cast<long>(b.x.size()))
    throw std::invalid_argument("Values::update " + keyString(key) + ": wrong size");
  b.x.assign(ambient.data(), ambient.data() + ambient.size());
}

void Values::erase(Key key) {
  if (blocks_.erase(key) == 0) throw std::invalid_argument("Values::erase: no key " + keyString(key));
}

std::vector<Key> Values::keys() const {
  std::vector<Key> k;
  k.reserve(blocks_.size());
  for (const auto& [key, b] : blocks_) k.push_back(key);
  return k;
}

const Values::Block& Values::block(Key key) const {
  auto it = blocks_.find(key);
  if (it == blocks_.end()) throw std::out_of_range("Values: no key " + keyString(key));
  return it->second;
}
Values::Block& Values::block(Key key) {
  auto it = blocks_.find(key);
  if (it == blocks_.end()) throw std::out_of_range("Values: no key " + keyString(key));
  return it->second;
}

double* Values::data(Key key) { return block(key).x.data(); }
const double* Values::data(Key key) const { return block(key).x.data(); }
const ManifoldPtr& Values::manifold(Key key) const { return block(key).manifold; }
Eigen::VectorXd Values::vector(Key key) const {
  const Block& b = block(key);
  return Eigen::Map<const Eigen::VectorXd>(b.x.data(), static_cast<long>(b.x.size()));
}
Eigen::Isometry3d Values::pose(Key key) const {
  const Block& b = block(key);
  if (b.x.size() != 7) throw std::invalid_argument("Values::pose: " + keyString(key) + " is not a pose block");
  return ambientToPose(b.x.data());
}
void Values::setConstant(Key key, bool constant) { block(key).constant = constant; }
bool Values::isConstant(Key key) const { return block(key).constant; }

void Values::retract(Key key, const Eigen::VectorXd& delta) {
  Block& b = block(key);
  if (delta.size() != b.manifold->TangentSize())
    throw std::invalid_argument("Values::retract " + keyString(key) + ": wrong tangent size");
  std::vector<double> out(b.x.size());
  b.manifold->Plus(b.x.data(), delta.data(), out.data());
  std::copy(out.begin(), out.end(), b.x.begin());  // keep the data pointer stable
}

Eigen::Matrix<double, 7, 1> poseToAmbient(const Eigen::Isometry3d& T) {
  Eigen::Matrix<double, 7, 1> x;
  x.head<3>() = T.translation();
  x.tail<4>() = Eigen::Quaterniond(T.rotation()).normalized().coeffs();
  return x;
}

Eigen::Isometry3d ambientToPose(const double* x) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Map<const Eigen::Vector3d>(x);
  T.linear() = Eigen::Map<const Eigen::Quaterniond>(x + 3).normalized().toRotationMatrix();
  return T;
}

}  // namespace raillomer
