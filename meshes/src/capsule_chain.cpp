// Candidate contact regions: a capsule chain along the robot shape against the FCL BVH of the wall; and the point
// tree of the gap query, copied from that BVH. The only translation unit that includes FCL.
#include <fcl/fcl.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "mesh_wall_data.hpp"

namespace contactrod {

struct FclIndex {
  std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> model;
  std::unique_ptr<fcl::CollisionObjectd> object;
};

std::shared_ptr<const FclIndex> buildFclIndex(const TriangleMesh& mesh) {
  auto index = std::make_shared<FclIndex>();
  index->model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> vertices(mesh.vertices.begin(), mesh.vertices.end());
  std::vector<fcl::Triangle> triangles;
  triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles)
    triangles.emplace_back(static_cast<std::size_t>(t[0]), static_cast<std::size_t>(t[1]), static_cast<std::size_t>(t[2]));
  index->model->beginModel(static_cast<int>(triangles.size()), static_cast<int>(vertices.size()));
  index->model->addSubModel(vertices, triangles);
  index->model->endModel();
  index->model->computeLocalAABB();
  index->object = std::make_unique<fcl::CollisionObjectd>(index->model, fcl::Transform3d::Identity());
  index->object->computeAABB();
  return index;
}

namespace {

/// Makes the radius of node i (and of those below it) cover every corner of its triangles, as computed by
/// rectangleDistance, plus `margin`; appends its faces to `faces`. FCL fits the radius already; this check makes the
/// bound a true lower bound of the computed distances whatever the rounding in FCL's fit and in ours.
/// Also records the depth of the tree.
void coverCorners(PointTree& tree, int i, int depth, double margin, std::vector<int>& faces) {
  tree.depth = std::max(tree.depth, depth);
  const std::size_t first = faces.size();
  const int child = tree.nodes[static_cast<std::size_t>(i)].child;
  if (child < 0) {
    faces.push_back(-child - 1);
  } else {
    coverCorners(tree, child, depth + 1, margin, faces);
    coverCorners(tree, child + 1, depth + 1, margin, faces);
  }
  PointTree::Node& n = tree.nodes[static_cast<std::size_t>(i)];
  double r = n.radius;
  for (std::size_t k = first; k < faces.size(); ++k)
    for (const Eigen::Vector3d& v : tree.corners[static_cast<std::size_t>(faces[k])]) r = std::max(r, n.rectangleDistance(v));
  n.radius = r + margin;
}

/// A capsule of `radius` whose core is the segment [a, b] (FCL capsules lie along their local z axis).
fcl::CollisionObjectd capsule(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) {
  const Eigen::Vector3d axis = b - a;
  const double length = axis.norm();
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.translation() = 0.5 * (a + b);
  if (length > 0.0) tf.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis / length).toRotationMatrix();
  fcl::CollisionObjectd obj(std::make_shared<fcl::Capsuled>(radius, length), tf);
  obj.computeAABB();
  return obj;
}

}  // namespace

std::shared_ptr<const PointTree> buildPointTree(const FclIndex& index, const TriangleMesh& mesh) {
  auto tree = std::make_shared<PointTree>();
  const fcl::BVHModel<fcl::OBBRSSd>& model = *index.model;
  tree->nodes.resize(static_cast<std::size_t>(model.getNumBVs()));
  for (int i = 0; i < model.getNumBVs(); ++i) {
    const fcl::BVNode<fcl::OBBRSSd>& b = model.getBV(i);
    const fcl::RSSd& rss = b.bv.rss;  // the distance half of OBBRSS (the OBB is for overlap tests)
    PointTree::Node& n = tree->nodes[static_cast<std::size_t>(i)];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) n.axes[3 * r + c] = rss.axis(c, r);  // FCL's axes are the columns
    for (int k = 0; k < 3; ++k) n.origin[k] = rss.To[k];
    n.length[0] = rss.l[0];
    n.length[1] = rss.l[1];
    n.radius = rss.r;
    n.child = b.first_child;  // FCL: children at first_child and first_child + 1, or -(face + 1) at a leaf
  }
  tree->corners.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) tree->corners.push_back({mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]});
  std::vector<int> faces;
  faces.reserve(mesh.triangles.size());
  coverCorners(*tree, 0, 1, 1e-12 * mesh.diagonal(), faces);
  return tree;
}

bool fclCapsuleHits(const FclIndex& index, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) {
  const fcl::CollisionObjectd cap = capsule(a, b, radius);
  fcl::CollisionRequestd request(1, false);
  fcl::CollisionResultd result;
  fcl::collide(index.object.get(), &cap, request, result);
  return result.isCollision();
}

double fclCapsuleDistance(const FclIndex& index, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) {
  const fcl::CollisionObjectd cap = capsule(a, b, radius);
  fcl::DistanceRequestd request(false, false);
  request.gjk_solver_type = fcl::GST_LIBCCD;
  request.distance_tolerance = 1e-12;  // the default 1e-6 is absolute: a micrometre of a vessel in metres
  fcl::DistanceResultd result;
  const double d = fcl::distance(index.object.get(), &cap, request, result);
  return d < 0.0 ? 0.0 : result.min_distance;  // penetrating: FCL reports -1 and no usable depth
}

std::vector<CapsuleClearance> MeshWallConstraint::capsuleClearances(const std::vector<Eigen::Vector3d>& positions,
                                                                    const std::vector<double>& s,
                                                                    const std::vector<double>& radii,
                                                                    double cutoff) const {
  std::vector<CapsuleClearance> out;
  if (positions.size() < 2) return out;
  std::vector<double> d(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) d[i] = distance(positions[i]);
  for (std::size_t i = 0; i + 1 < positions.size(); ++i) {
    CapsuleClearance c;
    c.s0 = s[i];
    c.s1 = s[i + 1];
    const double r = std::max(radii[i], radii[i + 1]);
    const double h = (positions[i + 1] - positions[i]).norm();
    if (d[i] < 0.0 || d[i + 1] < 0.0) {  // a node past the wall: the capsule is through it
      c.clearance = std::min(d[i], d[i + 1]) - r;
      c.exact = true;
    } else {
      // Every point of the segment is at least (d_i + d_i+1 - h) / 2 from the wall (the distance is 1-Lipschitz).
      const double bound = 0.5 * (d[i] + d[i + 1] - h) - r;
      if (bound >= cutoff) {
        c.clearance = bound;
      } else {
        c.clearance = fclCapsuleDistance(*data_->fcl, positions[i], positions[i + 1], r);
        c.exact = true;
      }
    }
    out.push_back(c);
  }
  return out;
}

std::vector<ArcLengthRegion> MeshWallConstraint::candidateRegions(const std::vector<Eigen::Vector3d>& positions,
                                                                  const std::vector<double>& s,
                                                                  const std::vector<double>& radii,
                                                                  double margin) const {
  std::vector<ArcLengthRegion> out;
  auto add = [&](double a, double b) {
    if (!out.empty() && a <= out.back().second) out.back().second = std::max(out.back().second, b);
    else out.push_back({a, b});
  };
  if (positions.size() == 1) {
    if (gap(positions[0], radii[0]) < margin) add(s[0], s[0]);
    return out;
  }
  std::vector<double> d(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) d[i] = distance(positions[i]);
  for (std::size_t i = 0; i + 1 < positions.size(); ++i) {
    const double r = std::max(radii[i], radii[i + 1]);
    bool near = d[i] - radii[i] < margin || d[i + 1] - radii[i + 1] < margin;  // the node test of analytic walls
    if (!near) {
      const double h = (positions[i + 1] - positions[i]).norm();
      const double lower = 0.5 * (d[i] + d[i + 1] - h) - r;  // clearance bound of the capsule
      // Only an undecided capsule goes to FCL: does the capsule grown by the margin touch a wall triangle?
      if (lower < margin) near = fclCapsuleHits(*data_->fcl, positions[i], positions[i + 1], r + margin);
    }
    if (near) add(s[i], s[i + 1]);
  }
  return out;
}

}  // namespace contactrod
