// Synthetic organ deformations with known correspondence, for the deformation
// benchmark (the FFD thesis's experiments E1-E4): a smooth, local, tool-like
// indentation or push, modelled as a Gaussian displacement field
// u(p) = a exp(-|p - c|^2 / (2 sigma^2)) (as in the Gaussian-kernel
// deformation models of Myronenko and Song, CPD, IEEE PAMI 2010). Its
// Jacobian determinant stays positive while |a| / sigma < e^(1/2) ~ 1.65.
#ifndef LapNavDeformationSimulation_h
#define LapNavDeformationSimulation_h

#include "FreeFormDeformation.h"

#include <array>
#include <vector>

namespace lapnav::deformable
{

/// One Gaussian displacement bump in D dimensions.
template <int D>
struct GaussianDeformation
{
  Eigen::Matrix<double, D, 1> centre = Eigen::Matrix<double, D, 1>::Zero();
  Eigen::Matrix<double, D, 1> displacement = Eigen::Matrix<double, D, 1>::Zero(); ///< at the centre, mm
  double sigma = 15.0;                                                         ///< mm

  Eigen::Matrix<double, D, 1> Apply(const Eigen::Matrix<double, D, 1>& p) const;
  PointsT<D> Apply(const PointsT<D>& points) const;
};

/// The benchmark's six levels L1-L6: indentation depth at the centre, mm.
constexpr std::array<double, 6> DeformationLevelAmplitudes = { 2.0, 4.0, 6.0, 8.0, 10.0, 12.0 };

/// `count` well-spread vertex indices (farthest-point sampling from vertex 0).
template <int D>
std::vector<int> SpreadLocations(const PointsT<D>& vertices, int count);

/// The inward push at `vertices[location]`: along the negative normal for an
/// indentation, or tilted 45 degrees towards a tangent for a push (the tool
/// also drags the surface), with the given depth. `normal` must be outward
/// and of unit length.
template <int D>
GaussianDeformation<D> ToolDeformation(const PointsT<D>& vertices, int location,
  const Eigen::Matrix<double, D, 1>& outwardNormal, double amplitude, bool push, double sigma = 15.0);

/// The projected outline of a triangle mesh: the boundary pixels of its
/// silhouette on the plane spanned by `axisU`, `axisV` (unit, orthogonal),
/// rasterised at `pixel` mm, as 2-D points in (u, v) mm. Throws
/// std::invalid_argument on bad input.
Points2 ProjectedBoundary(const Points3& vertices, const std::vector<std::array<int, 3>>& triangles,
  const Eigen::Vector3d& axisU, const Eigen::Vector3d& axisV, double pixel = 0.5);

/// Outward unit normals of a closed 2-D outline (points unordered): the
/// direction away from the outline's centroid, smoothed over neighbours.
Points2 OutlineNormals(const Points2& outline);

} // namespace lapnav::deformable

#endif
