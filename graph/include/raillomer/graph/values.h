#pragma once
// The values container: for every key, its ambient parameters, its manifold, and whether it is
// held constant. Storage is node-stable (std::map), so the pointers handed to Ceres stay valid
// while other keys are inserted or erased.
#include <map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/key.h"
#include "raillomer/graph/manifold.h"

namespace raillomer {

class Values {
 public:
  // Inserts a block; throws std::invalid_argument if the key exists or the size is wrong.
  void insert(Key key, const Eigen::VectorXd& ambient, ManifoldPtr manifold);
  void insertPose(Key key, const Eigen::Isometry3d& T_w_b);
  void insertVector(Key key, const Eigen::VectorXd& v);
  void update(Key key, const Eigen::VectorXd& ambient);
  void erase(Key key);
  bool exists(Key key) const { return blocks_.count(key) != 0; }
  size_t size() const { return blocks_.size(); }
  std::vector<Key> keys() const;

  double* data(Key key);
  const double* data(Key key) const;
  const ManifoldPtr& manifold(Key key) const;
  Eigen::VectorXd vector(Key key) const;  // ambient copy
  Eigen::Isometry3d pose(Key key) const;  // for pose blocks
  void setConstant(Key key, bool constant);
  bool isConstant(Key key) const;

  // x (+) delta for one block, delta in its tangent space.
  void retract(Key key, const Eigen::VectorXd& delta);

 private:
  struct Block {
    std::vector<double> x;
    ManifoldPtr manifold;
    bool constant = false;
  };
  const Block& block(Key key) const;
  Block& block(Key key);
  std::map<Key, Block> blocks_;
};

// Pose block layout helpers: [px py pz qx qy qz qw].
Eigen::Matrix<double, 7, 1> poseToAmbient(const Eigen::Isometry3d& T);
Eigen::Isometry3d ambientToPose(const double* x);

}  // namespace raillomer
