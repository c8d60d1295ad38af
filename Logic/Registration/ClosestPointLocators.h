// Closest-point queries built once per registration: a k-d tree over points
// (nanoflann, Blanco and Rai 2014) and a bounding-volume hierarchy of
// axis-aligned boxes over triangles with the exact closest point on a
// triangle (Ericson, Real-Time Collision Detection 2005, sections 5.1.5, 6.1).
// Both are immutable after construction, so queries may run in parallel.
#ifndef LapNavClosestPointLocators_h
#define LapNavClosestPointLocators_h

#include "RegistrationTypes.h"

#include <memory>

namespace lapnav::registration
{

struct ClosestPoint
{
  int index = -1;                       ///< point or triangle index, -1 when none
  double squaredDistance = 0.0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero(); ///< the closest point itself
};

/// Nearest neighbour among a fixed set of points. Keeps a reference to
/// `points`: they must outlive the locator and stay unchanged.
class PointLocator
{
public:
  explicit PointLocator(const Points& points);
  ~PointLocator();
  PointLocator(const PointLocator&) = delete;
  PointLocator& operator=(const PointLocator&) = delete;

  /// The nearest point. `hint` (an index, or -1) is a point believed close to
  /// the answer, typically the previous iteration's match: its distance bounds
  /// the search, which is what makes later ICP iterations cheap.
  ClosestPoint Nearest(const Eigen::Vector3d& query, int hint = -1) const;
  /// The `count` nearest points' indices, nearest first.
  std::vector<int> Nearest(const Eigen::Vector3d& query, int count, std::vector<double>* squaredDistances) const;

private:
  struct Internal;
  std::unique_ptr<Internal> Impl;
};

/// Closest point on a triangle mesh. Keeps references to `vertices` and
/// `triangles`: they must outlive the locator and stay unchanged.
class TriangleLocator
{
public:
  /// `triangleSubset` lists the triangles to index (all when empty).
  TriangleLocator(const Points& vertices, const std::vector<std::array<int, 3>>& triangles,
                  const std::vector<int>& triangleSubset = {});
  ~TriangleLocator();
  TriangleLocator(const TriangleLocator&) = delete;
  TriangleLocator& operator=(const TriangleLocator&) = delete;

  /// The closest point on any indexed triangle; `hint` is a triangle index as
  /// for PointLocator::Nearest.
  ClosestPoint Closest(const Eigen::Vector3d& query, int hint = -1) const;
  /// Whether the open segment from `from` to `to` crosses an indexed triangle
  /// other than `ignoreTriangle` (Moller and Trumbore 1997 ray-triangle test).
  bool SegmentHitsAnyTriangle(const Eigen::Vector3d& from, const Eigen::Vector3d& to, int ignoreTriangle = -1) const;

private:
  struct Internal;
  std::unique_ptr<Internal> Impl;
};

/// The closest point to `query` on triangle (a, b, c).
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& query, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

} // namespace lapnav::registration

#endif
