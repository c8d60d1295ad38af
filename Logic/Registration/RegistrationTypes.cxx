#include "RegistrationTypes.h"

#include "ClosestPointLocators.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lapnav::registration
{

Points TransformPoints(const Eigen::Matrix4d& transform, const Points& points)
{
  Points out;
  out.reserve(points.size());
  for (const Eigen::Vector3d& p : points)
  {
    out.push_back(TransformPoint(transform, p));
  }
  return out;
}

Eigen::Matrix4d ComposeTransform(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation, double scale)
{
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  transform.topLeftCorner<3, 3>() = scale * rotation;
  transform.topRightCorner<3, 1>() = translation;
  return transform;
}

void RequireFinite(const Points& points, const std::string& what)
{
  for (size_t i = 0; i < points.size(); ++i)
  {
    if (!points[i].allFinite())
    {
      throw std::invalid_argument(what + ": point " + std::to_string(i) + " has a NaN or infinite coordinate");
    }
  }
}

void RequireSimilarityTransform(const Eigen::Matrix4d& transform, const std::string& what)
{
  if (!transform.allFinite())
  {
    throw std::invalid_argument(what + ": the transform has a NaN or infinite element");
  }
  if (transform.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
  {
    throw std::invalid_argument(what + ": the transform's last row is not 0 0 0 1");
  }
  const Eigen::Matrix3d a = transform.topLeftCorner<3, 3>();
  const double determinant = a.determinant();
  if (!(determinant > 0.0))
  {
    throw std::invalid_argument(what + ": the transform is not a rotation (determinant <= 0)");
  }
  const double scale = std::cbrt(determinant);
  const Eigen::Matrix3d r = a / scale;
  if ((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6)
  {
    throw std::invalid_argument(what + ": the transform is not rigid or a similarity (it shears or scales unevenly)");
  }
}

Points ComputeVertexNormals(const Points& vertices, const std::vector<std::array<int, 3>>& triangles)
{
  Points normals(vertices.size(), Eigen::Vector3d::Zero());
  const int count = static_cast<int>(vertices.size());
  for (size_t i = 0; i < triangles.size(); ++i)
  {
    const auto& t = triangles[i];
    for (int v : t)
    {
      if (v < 0 || v >= count)
      {
        throw std::invalid_argument("ComputeVertexNormals: triangle " + std::to_string(i) + " refers to vertex " +
                                    std::to_string(v) + " of " + std::to_string(count));
      }
    }
    // The cross product's length is twice the area: summing it weights by area.
    const Eigen::Vector3d n = (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
    for (int v : t)
    {
      normals[v] += n;
    }
  }
  for (Eigen::Vector3d& n : normals)
  {
    const double length = n.norm();
    if (length > 0.0)
    {
      n /= length;
    }
  }
  return normals;
}

Points ComputeOutwardVertexNormals(const Points& vertices, const std::vector<std::array<int, 3>>& triangles,
  Eigen::Vector3d* centroid)
{
  Points normals = ComputeVertexNormals(vertices, triangles);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : vertices)
  {
    centre += p / static_cast<double>(vertices.size());
  }
  double outward = 0.0;
  for (size_t i = 0; i < normals.size(); ++i)
  {
    outward += normals[i].dot(vertices[i] - centre);
  }
  if (outward < 0.0)
  {
    for (Eigen::Vector3d& n : normals)
    {
      n = -n;
    }
  }
  if (centroid)
  {
    *centroid = centre;
  }
  return normals;
}

Surface DensifySurface(const Surface& surface, double spacing)
{
  if (!(spacing > 0.0) || !std::isfinite(spacing))
  {
    throw std::invalid_argument("DensifySurface: the spacing must be a positive number of mm");
  }
  if (surface.triangles.empty())
  {
    throw std::invalid_argument("DensifySurface: the surface has no triangles");
  }
  const Points vertexNormals = ComputeVertexNormals(surface.points, surface.triangles);
  Surface dense;
  dense.points = surface.points;
  dense.normals = vertexNormals;
  for (const auto& t : surface.triangles)
  {
    const Eigen::Vector3d& a = surface.points[t[0]];
    const Eigen::Vector3d& b = surface.points[t[1]];
    const Eigen::Vector3d& c = surface.points[t[2]];
    const double longest = std::max({ (b - a).norm(), (c - b).norm(), (a - c).norm() });
    const double steps = std::ceil(longest / spacing);
    if (steps > 1e4)
    {
      throw std::invalid_argument("DensifySurface: a triangle needs more than 10^4 steps at this spacing");
    }
    const int n = static_cast<int>(steps);
    const Eigen::Vector3d normal = (b - a).cross(c - a).normalized();
    // Interior and edge grid points only: the corners are the vertices already added.
    for (int i = 0; i <= n; ++i)
    {
      for (int j = 0; i + j <= n; ++j)
      {
        if ((i == 0 && j == 0) || (i == n && j == 0) || (i == 0 && j == n))
        {
          continue;
        }
        dense.points.push_back(a + (static_cast<double>(i) / n) * (b - a) + (static_cast<double>(j) / n) * (c - a));
        dense.normals.push_back(normal.allFinite() ? normal : Eigen::Vector3d::Zero());
      }
    }
  }
  return dense;
}

Points EstimateNormals(const Points& points, int neighbours)
{
  if (neighbours < 3)
  {
    throw std::invalid_argument("EstimateNormals: need at least 3 neighbours, got " + std::to_string(neighbours));
  }
  if (points.size() < 3)
  {
    throw std::invalid_argument("EstimateNormals: need at least 3 points, got " + std::to_string(points.size()));
  }
  RequireFinite(points, "EstimateNormals");
  const PointLocator locator(points);
  Points normals(points.size());
  for (size_t i = 0; i < points.size(); ++i)
  {
    const std::vector<int> near = locator.Nearest(points[i], neighbours, nullptr);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j : near)
    {
      mean += points[j];
    }
    mean /= static_cast<double>(near.size());
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (int j : near)
    {
      const Eigen::Vector3d d = points[j] - mean;
      covariance += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
    normals[i] = solver.eigenvectors().col(0).normalized();
  }
  return normals;
}

} // namespace lapnav::registration
