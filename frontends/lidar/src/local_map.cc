#include "raillomer/lidar/local_map.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <sstream>
#include <stdexcept>

// nanoflann 1.4.3 copies a not-yet-computed bounding box when it builds its dynamic index's
// empty sub-trees (KDTreeBaseClass copy in KDTreeSingleIndexDynamicAdaptor::init); GCC 12 flags
// it as maybe-uninitialized. The copied box is recomputed before use, so the warning is
// silenced for that header only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <nanoflann.hpp>
#pragma GCC diagnostic pop

namespace raillomer::lidar {

bool parseLocalMapIndex(const std::string& name, LocalMapIndex* out) {
  if (name == "rebuilt_tree") {
    *out = LocalMapIndex::RebuiltTree;
  } else if (name == "per_keyframe_trees") {
    *out = LocalMapIndex::PerKeyframeTrees;
  } else if (name == "dynamic_tree") {
    *out = LocalMapIndex::DynamicTree;
  } else {
    return false;
  }
  return true;
}

std::string localMapIndexName(LocalMapIndex index) {
  switch (index) {
    case LocalMapIndex::RebuiltTree:
      return "rebuilt_tree";
    case LocalMapIndex::PerKeyframeTrees:
      return "per_keyframe_trees";
    case LocalMapIndex::DynamicTree:
      return "dynamic_tree";
  }
  return "unknown";
}

namespace {

using Points = std::vector<Eigen::Vector3d>;

// nanoflann dataset interface over a vector of points.
struct PointsAdaptor {
  const Points* points = nullptr;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*points)[i][static_cast<int>(dim)]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox& /*bb*/) const {
    return false;  // let nanoflann compute it
  }
};

using Metric = nanoflann::L2_Simple_Adaptor<double, PointsAdaptor, double, std::uint32_t>;
using StaticTree = nanoflann::KDTreeSingleIndexAdaptor<Metric, PointsAdaptor, 3, std::uint32_t>;
using DynamicTreeIndex = nanoflann::KDTreeSingleIndexDynamicAdaptor<Metric, PointsAdaptor, 3, std::uint32_t>;

// A k-NN result set on the stack, with the interface nanoflann's searches call (addPoint,
// worstDist, full). The index is a 64-bit handle so that results from several trees can be
// merged: (tree slot << 32) | index in that tree.
class KnnResult {
 public:
  using DistanceType = double;
  using IndexType = std::uint32_t;
  explicit KnnResult(int k) : k_(k) {}
  void setSlot(std::uint64_t slot) { slot_ = slot << 32; }
  bool addPoint(double dist, std::uint32_t index) {
    const std::uint64_t handle = slot_ | index;
    int i = count_;
    // Insertion into the sorted prefix (k <= 64, and usually 5).
    while (i > 0 && dist_[i - 1] > dist) {
      if (i < k_) {
        dist_[i] = dist_[i - 1];
        handle_[i] = handle_[i - 1];
      }
      --i;
    }
    if (i < k_) {
      dist_[i] = dist;
      handle_[i] = handle;
      if (count_ < k_) ++count_;
    }
    return true;
  }
  double worstDist() const { return count_ < k_ ? std::numeric_limits<double>::max() : dist_[k_ - 1]; }
  bool full() const { return count_ == k_; }
  int size() const { return count_; }
  double dist(int i) const { return dist_[i]; }
  std::uint64_t handle(int i) const { return handle_[i]; }

 private:
  int k_;
  int count_ = 0;
  std::uint64_t slot_ = 0;
  double dist_[LocalMap::kMaxNeighbors];
  std::uint64_t handle_[LocalMap::kMaxNeighbors];
};

struct Keyframe {
  std::uint64_t id = 0;
  Points points[2];  // [Edge, Plane]
};

int kindIndex(FeatureKind kind) { return kind == FeatureKind::Edge ? 0 : 1; }

// The search structure of one feature kind. Implementations see the keyframe list after every
// change (insert or remove) and keep whatever they need.
class KindIndex {
 public:
  virtual ~KindIndex() = default;
  virtual void onInsert(const std::deque<Keyframe>& keyframes, int kind) = 0;
  // `removed` is the keyframe's position before removal; keyframes no longer contains it.
  virtual void onRemove(const std::deque<Keyframe>& keyframes, int kind, std::size_t removed) = 0;
  // A full window's insertion: the oldest keyframe (position 0 before the change) was removed
  // and the new one appended, in one change, so that an index rebuilt on every change is
  // rebuilt once and not twice.
  virtual void onReplaceOldest(const std::deque<Keyframe>& keyframes, int kind) = 0;
  virtual void search(const double* q, KnnResult& result) const = 0;
  // The point a handle refers to.
  virtual const Eigen::Vector3d& point(std::uint64_t handle) const = 0;
};

// One static tree over all points, rebuilt on every change.
class RebuiltTreeIndex final : public KindIndex {
 public:
  explicit RebuiltTreeIndex(int leaf) : leaf_(leaf) { adaptor_.points = &all_; }
  void onInsert(const std::deque<Keyframe>& keyframes, int kind) override { rebuild(keyframes, kind); }
  void onRemove(const std::deque<Keyframe>& keyframes, int kind, std::size_t /*removed*/) override {
    rebuild(keyframes, kind);
  }
  void onReplaceOldest(const std::deque<Keyframe>& keyframes, int kind) override { rebuild(keyframes, kind); }
  void search(const double* q, KnnResult& result) const override {
    if (tree_) tree_->findNeighbors(result, q, nanoflann::SearchParams());
  }
  const Eigen::Vector3d& point(std::uint64_t handle) const override { return all_[handle & 0xffffffffu]; }

 private:
  void rebuild(const std::deque<Keyframe>& keyframes, int kind) {
    all_.clear();
    for (const Keyframe& kf : keyframes) all_.insert(all_.end(), kf.points[kind].begin(), kf.points[kind].end());
    tree_.reset();
    if (!all_.empty()) {
      tree_ = std::make_unique<StaticTree>(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_));
    }
  }
  int leaf_;
  Points all_;
  PointsAdaptor adaptor_;
  std::unique_ptr<StaticTree> tree_;
};

// One static tree per keyframe; the tree of keyframe slot s is trees_[s] (same order as the
// keyframe deque).
class PerKeyframeIndex final : public KindIndex {
 public:
  explicit PerKeyframeIndex(int leaf) : leaf_(leaf) {}
  void onInsert(const std::deque<Keyframe>& keyframes, int kind) override {
    Entry e;
    e.adaptor = std::make_unique<PointsAdaptor>();
    e.adaptor->points = &keyframes.back().points[kind];
    if (!e.adaptor->points->empty()) {
      e.tree = std::make_unique<StaticTree>(3, *e.adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_));
    }
    entries_.push_back(std::move(e));
    refreshPointers(keyframes, kind);
  }
  void onRemove(const std::deque<Keyframe>& keyframes, int kind, std::size_t removed) override {
    entries_.erase(entries_.begin() + static_cast<std::ptrdiff_t>(removed));
    refreshPointers(keyframes, kind);
  }
  void onReplaceOldest(const std::deque<Keyframe>& keyframes, int kind) override {
    entries_.erase(entries_.begin());
    onInsert(keyframes, kind);
  }
  void search(const double* q, KnnResult& result) const override {
    for (std::size_t s = 0; s < entries_.size(); ++s) {
      if (!entries_[s].tree) continue;
      result.setSlot(s);
      entries_[s].tree->findNeighbors(result, q, nanoflann::SearchParams());
    }
  }
  const Eigen::Vector3d& point(std::uint64_t handle) const override {
    return (*entries_[handle >> 32].adaptor->points)[handle & 0xffffffffu];
  }

 private:
  // std::deque keeps element addresses on push_back/pop_front but not on erase in the middle;
  // the adaptors are re-pointed after every change (the point vectors themselves are not
  // reallocated, so the trees stay valid).
  void refreshPointers(const std::deque<Keyframe>& keyframes, int kind) {
    for (std::size_t s = 0; s < entries_.size(); ++s) entries_[s].adaptor->points = &keyframes[s].points[kind];
  }
  struct Entry {
    std::unique_ptr<PointsAdaptor> adaptor;
    std::unique_ptr<StaticTree> tree;
  };
  int leaf_;
  std::vector<Entry> entries_;
};

// nanoflann's dynamic index over an append-only pool; removal marks points; compaction when
// the removed points outnumber the live ones (so the pool stays below twice the window).
class DynamicIndex final : public KindIndex {
 public:
  explicit DynamicIndex(int leaf) : leaf_(leaf) {
    adaptor_.points = &pool_;
    reset();
  }
  void onInsert(const std::deque<Keyframe>& keyframes, int kind) override {
    const Points& pts = keyframes.back().points[kind];
    ranges_.push_back({pool_.size(), pts.size()});
    if (pts.empty()) return;
    const std::size_t start = pool_.size();
    pool_.insert(pool_.end(), pts.begin(), pts.end());
    tree_->addPoints(static_cast<std::uint32_t>(start), static_cast<std::uint32_t>(pool_.size() - 1));
    live_ += pts.size();
  }
  void onRemove(const std::deque<Keyframe>& keyframes, int kind, std::size_t removed) override {
    markRemoved(removed);
    compactIfSparse(keyframes, kind);
  }
  void onReplaceOldest(const std::deque<Keyframe>& keyframes, int kind) override {
    markRemoved(0);
    // A compaction rebuilds from the keyframes, which already hold the new one.
    if (!compactIfSparse(keyframes, kind)) onInsert(keyframes, kind);
  }
  void search(const double* q, KnnResult& result) const override {
    if (live_ > 0) tree_->findNeighbors(result, q, nanoflann::SearchParams());
  }
  const Eigen::Vector3d& point(std::uint64_t handle) const override { return pool_[handle & 0xffffffffu]; }

 private:
  void markRemoved(std::size_t removed) {
    const Range r = ranges_[removed];
    ranges_.erase(ranges_.begin() + static_cast<std::ptrdiff_t>(removed));
    for (std::size_t i = r.start; i < r.start + r.count; ++i) tree_->removePoint(i);
    live_ -= r.count;
  }
  // Compacts (rebuilds from the live keyframes) when the removed points outnumber the live
  // ones; true if it did.
  bool compactIfSparse(const std::deque<Keyframe>& keyframes, int kind) {
    if (pool_.size() - live_ > live_) {
      reset();
      ranges_.clear();
      for (const Keyframe& kf : keyframes) {
        const Points& pts = kf.points[kind];
        ranges_.push_back({pool_.size(), pts.size()});
        pool_.insert(pool_.end(), pts.begin(), pts.end());
      }
      if (!pool_.empty()) tree_->addPoints(0, static_cast<std::uint32_t>(pool_.size() - 1));
      live_ = pool_.size();
      return true;
    }
    return false;
  }
  // Room for 2^24 = 16.8 M points in the logarithmic method's tree set (24 trees).
  static constexpr std::size_t kMaxPoolPoints = std::size_t{1} << 24;
  void reset() {
    pool_.clear();
    tree_ = std::make_unique<DynamicTreeIndex>(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_),
                                               kMaxPoolPoints);
  }
  struct Range {
    std::size_t start, count;
  };
  int leaf_;
  Points pool_;
  PointsAdaptor adaptor_;
  std::unique_ptr<DynamicTreeIndex> tree_;
  std::vector<Range> ranges_;
  std::size_t live_ = 0;
};

std::unique_ptr<KindIndex> makeIndex(LocalMapIndex kind, int leaf) {
  switch (kind) {
    case LocalMapIndex::RebuiltTree:
      return std::make_unique<RebuiltTreeIndex>(leaf);
    case LocalMapIndex::PerKeyframeTrees:
      return std::make_unique<PerKeyframeIndex>(leaf);
    case LocalMapIndex::DynamicTree:
      return std::make_unique<DynamicIndex>(leaf);
  }
  throw std::invalid_argument("LocalMap: unknown index organisation");
}

}  // namespace

struct LocalMap::Impl {
  LocalMapConfig config;
  std::deque<Keyframe> keyframes;
  std::unique_ptr<KindIndex> index[2];
  std::size_t counts[2] = {0, 0};
  std::uint64_t revision = 0;

  void removeAt(std::size_t pos) {
    ++revision;
    counts[0] -= keyframes[pos].points[0].size();
    counts[1] -= keyframes[pos].points[1].size();
    keyframes.erase(keyframes.begin() + static_cast<std::ptrdiff_t>(pos));
    index[0]->onRemove(keyframes, 0, pos);
    index[1]->onRemove(keyframes, 1, pos);
  }
};

LocalMap::LocalMap(const LocalMapConfig& config) : impl_(std::make_unique<Impl>()) {
  if (config.max_keyframes < 1) {
    throw std::invalid_argument("LocalMapConfig.max_keyframes must be >= 1, got " +
                                std::to_string(config.max_keyframes));
  }
  if (config.leaf_max_size < 1) {
    throw std::invalid_argument("LocalMapConfig.leaf_max_size must be >= 1, got " +
                                std::to_string(config.leaf_max_size));
  }
  impl_->config = config;
  impl_->index[0] = makeIndex(config.index, config.leaf_max_size);
  impl_->index[1] = makeIndex(config.index, config.leaf_max_size);
}

LocalMap::~LocalMap() = default;
LocalMap::LocalMap(LocalMap&&) noexcept = default;
LocalMap& LocalMap::operator=(LocalMap&&) noexcept = default;

std::optional<std::uint64_t> LocalMap::insertKeyframe(std::uint64_t id, std::vector<Eigen::Vector3d> edges_w,
                                                      std::vector<Eigen::Vector3d> planes_w) {
  if (contains(id)) {
    throw std::invalid_argument("LocalMap::insertKeyframe: keyframe " + std::to_string(id) + " is already in the map");
  }
  const std::vector<Eigen::Vector3d>* sets[2] = {&edges_w, &planes_w};
  for (int kind = 0; kind < 2; ++kind) {
    if (sets[kind]->size() >= (std::size_t{1} << 32)) {
      throw std::invalid_argument("LocalMap::insertKeyframe: keyframe " + std::to_string(id) + " has too many points");
    }
    for (std::size_t i = 0; i < sets[kind]->size(); ++i) {
      if (!(*sets[kind])[i].allFinite()) {
        std::ostringstream os;
        os << "LocalMap::insertKeyframe: keyframe " << id << " " << (kind == 0 ? "edge" : "plane") << " point " << i
           << " is not finite (" << (*sets[kind])[i].transpose() << "); expected finite coordinates in metres";
        throw std::invalid_argument(os.str());
      }
    }
  }
  std::optional<std::uint64_t> evicted;
  if (numKeyframes() >= impl_->config.max_keyframes) {
    // The oldest leaves and the new one enters as one change of the indexes.
    const Keyframe& oldest = impl_->keyframes.front();
    evicted = oldest.id;
    impl_->counts[0] -= oldest.points[0].size();
    impl_->counts[1] -= oldest.points[1].size();
    impl_->keyframes.pop_front();
  }
  Keyframe kf;
  kf.id = id;
  kf.points[0] = std::move(edges_w);
  kf.points[1] = std::move(planes_w);
  impl_->counts[0] += kf.points[0].size();
  impl_->counts[1] += kf.points[1].size();
  impl_->keyframes.push_back(std::move(kf));
  impl_->revision += evicted ? 2 : 1;  // the same count as a removal and an insertion
  for (int kind = 0; kind < 2; ++kind) {
    if (evicted) {
      impl_->index[kind]->onReplaceOldest(impl_->keyframes, kind);
    } else {
      impl_->index[kind]->onInsert(impl_->keyframes, kind);
    }
  }
  return evicted;
}

bool LocalMap::removeKeyframe(std::uint64_t id) {
  for (std::size_t i = 0; i < impl_->keyframes.size(); ++i) {
    if (impl_->keyframes[i].id == id) {
      impl_->removeAt(i);
      return true;
    }
  }
  return false;
}

std::optional<std::uint64_t> LocalMap::removeOldest() {
  if (impl_->keyframes.empty()) return std::nullopt;
  const std::uint64_t id = impl_->keyframes.front().id;
  impl_->removeAt(0);
  return id;
}

void LocalMap::clear() {
  while (!impl_->keyframes.empty()) impl_->removeAt(impl_->keyframes.size() - 1);
}

int LocalMap::kNearest(FeatureKind kind, const Eigen::Vector3d& p_w, int k, MapNeighbor* out) const {
  if (k < 1 || k > kMaxNeighbors) {
    throw std::invalid_argument("LocalMap::kNearest: k must be in [1, " + std::to_string(kMaxNeighbors) + "], got " +
                                std::to_string(k));
  }
  const KindIndex& index = *impl_->index[kindIndex(kind)];
  KnnResult result(k);
  index.search(p_w.data(), result);
  for (int i = 0; i < result.size(); ++i) {
    out[i].p_w = index.point(result.handle(i));
    out[i].sq_dist_m2 = result.dist(i);
  }
  return result.size();
}

std::vector<std::uint64_t> LocalMap::keyframeIds() const {
  std::vector<std::uint64_t> ids;
  ids.reserve(impl_->keyframes.size());
  for (const Keyframe& kf : impl_->keyframes) ids.push_back(kf.id);
  return ids;
}

int LocalMap::numKeyframes() const { return static_cast<int>(impl_->keyframes.size()); }

bool LocalMap::contains(std::uint64_t id) const {
  return std::any_of(impl_->keyframes.begin(), impl_->keyframes.end(),
                     [id](const Keyframe& kf) { return kf.id == id; });
}

std::size_t LocalMap::numPoints(FeatureKind kind) const { return impl_->counts[kindIndex(kind)]; }

const LocalMapConfig& LocalMap::config() const { return impl_->config; }

std::uint64_t LocalMap::revision() const { return impl_->revision; }

}  // namespace raillomer::lidar
