// Shared types of the rigid registration algorithms: point sets, a fixed
// surface (points, optional normals and triangles) and 4x4 transform helpers.
// Coordinates are millimetres; transforms map moving into fixed coordinates
// (fixed <- moving), as Slicer's registration results do.
#ifndef LapNavRegistrationTypes_h
#define LapNavRegistrationTypes_h

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <string>
#include <vector>

namespace lapnav::registration
{

using Points = std::vector<Eigen::Vector3d>;

/// A fixed surface: its points (mesh vertices or a point cloud), optionally a
/// unit normal per point and triangles as indices into `points`.
struct Surface
{
  Points points;
  Points normals;                           ///< empty, or one unit normal per point
  std::vector<std::array<int, 3>> triangles; ///< empty for a plain point cloud
};

/// Applies a 4x4 homogeneous transform to a point.
inline Eigen::Vector3d TransformPoint(const Eigen::Matrix4d& transform, const Eigen::Vector3d& point)
{
  return transform.topLeftCorner<3, 3>() * point + transform.topRightCorner<3, 1>();
}

/// Applies a 4x4 homogeneous transform to every point.
Points TransformPoints(const Eigen::Matrix4d& transform, const Points& points);

/// Builds [s R | t] from a rotation, a translation and a scale.
Eigen::Matrix4d ComposeTransform(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation, double scale = 1.0);

/// Throws std::invalid_argument naming `what` when any coordinate is NaN or inf.
void RequireFinite(const Points& points, const std::string& what);

/// Throws std::invalid_argument unless `transform` is finite with last row 0 0 0 1
/// and an upper-left block that is a positive multiple of a rotation
/// (to 1e-6 relative).
void RequireSimilarityTransform(const Eigen::Matrix4d& transform, const std::string& what);

/// Unit area-weighted vertex normals of a triangle mesh (vertices with no
/// triangle get the zero vector). Throws std::invalid_argument on bad indices.
Points ComputeVertexNormals(const Points& vertices, const std::vector<std::array<int, 3>>& triangles);
/// The same, turned as a whole so that they point away from the vertices'
/// centroid on balance (a mesh stored with inward winding gets outward
/// normals); the centroid is returned when asked for.
Points ComputeOutwardVertexNormals(const Points& vertices, const std::vector<std::array<int, 3>>& triangles,
  Eigen::Vector3d* centroid = nullptr);

/// A denser point set on a triangle mesh: every vertex plus, on each triangle,
/// a regular barycentric grid whose step along the longest edge is at most
/// `spacing` mm, each with its triangle's unit normal. Point-to-point ICP
/// against bare vertices cannot do better than the vertex spacing allows: this
/// gives it a finer target. Throws std::invalid_argument on bad input.
Surface DensifySurface(const Surface& surface, double spacing);

/// Unit normals of a point cloud from the principal axes of each point's
/// `neighbours` nearest neighbours (Hoppe et al. 1992). Their sign is
/// arbitrary: point-to-plane ICP does not need it, hidden-surface removal does.
Points EstimateNormals(const Points& points, int neighbours = 10);

} // namespace lapnav::registration

#endif
