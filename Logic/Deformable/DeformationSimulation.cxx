#include "DeformationSimulation.h"

#include "ClosestPointLocators.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace lapnav::deformable
{

template <int D>
Eigen::Matrix<double, D, 1> GaussianDeformation<D>::Apply(const Eigen::Matrix<double, D, 1>& p) const
{
  const double r2 = (p - this->centre).squaredNorm();
  return p + this->displacement * std::exp(-r2 / (2.0 * this->sigma * this->sigma));
}

template <int D>
PointsT<D> GaussianDeformation<D>::Apply(const PointsT<D>& points) const
{
  PointsT<D> out;
  out.reserve(points.size());
  for (const auto& p : points)
  {
    out.push_back(this->Apply(p));
  }
  return out;
}

template <int D>
std::vector<int> SpreadLocations(const PointsT<D>& vertices, int count)
{
  if (vertices.empty() || count < 1 || count > static_cast<int>(vertices.size()))
  {
    throw std::invalid_argument("SpreadLocations: need 1.." + std::to_string(vertices.size()) +
      " locations, asked for " + std::to_string(count));
  }
  std::vector<double> distance(vertices.size(), std::numeric_limits<double>::infinity());
  std::vector<int> chosen;
  int next = 0;
  for (int c = 0; c < count; ++c)
  {
    chosen.push_back(next);
    int best = 0;
    for (size_t i = 0; i < vertices.size(); ++i)
    {
      distance[i] = std::min(distance[i], (vertices[i] - vertices[static_cast<size_t>(next)]).squaredNorm());
      if (distance[i] > distance[static_cast<size_t>(best)])
      {
        best = static_cast<int>(i);
      }
    }
    next = best;
  }
  return chosen;
}

template <int D>
GaussianDeformation<D> ToolDeformation(const PointsT<D>& vertices, int location,
  const Eigen::Matrix<double, D, 1>& outwardNormal, double amplitude, bool push, double sigma)
{
  if (location < 0 || location >= static_cast<int>(vertices.size()))
  {
    throw std::invalid_argument("ToolDeformation: location " + std::to_string(location) + " is not a vertex");
  }
  if (!(std::fabs(outwardNormal.norm() - 1.0) < 1e-6) || !(sigma > 0))
  {
    throw std::invalid_argument("ToolDeformation: the normal must have unit length and sigma be positive");
  }
  GaussianDeformation<D> deformation;
  deformation.centre = vertices[static_cast<size_t>(location)];
  deformation.sigma = sigma;
  Eigen::Matrix<double, D, 1> direction = -outwardNormal;
  if (push)
  {
    // Any tangent: the component of a coordinate axis orthogonal to the normal.
    Eigen::Matrix<double, D, 1> tangent = Eigen::Matrix<double, D, 1>::Zero();
    for (int a = 0; a < D && tangent.norm() < 0.5; ++a)
    {
      Eigen::Matrix<double, D, 1> e = Eigen::Matrix<double, D, 1>::Unit(a);
      tangent = e - e.dot(outwardNormal) * outwardNormal;
    }
    tangent.normalize();
    direction = (direction + tangent).normalized();
  }
  deformation.displacement = amplitude * direction;
  return deformation;
}

Points2 ProjectedBoundary(const Points3& vertices, const std::vector<std::array<int, 3>>& triangles,
  const Eigen::Vector3d& axisU, const Eigen::Vector3d& axisV, double pixel)
{
  if (vertices.empty() || triangles.empty())
  {
    throw std::invalid_argument("ProjectedBoundary: the mesh is empty");
  }
  if (!(pixel > 0) || std::fabs(axisU.norm() - 1) > 1e-6 || std::fabs(axisV.norm() - 1) > 1e-6 ||
    std::fabs(axisU.dot(axisV)) > 1e-6)
  {
    throw std::invalid_argument("ProjectedBoundary: axes must be orthonormal and the pixel size positive");
  }
  Points2 projected;
  projected.reserve(vertices.size());
  Eigen::Vector2d low(std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  Eigen::Vector2d high = -low;
  for (const auto& p : vertices)
  {
    Eigen::Vector2d q(p.dot(axisU), p.dot(axisV));
    if (!q.allFinite())
    {
      throw std::invalid_argument("ProjectedBoundary: a vertex is NaN or infinite");
    }
    projected.push_back(q);
    low = low.cwiseMin(q);
    high = high.cwiseMax(q);
  }
  low.array() -= 2 * pixel;
  high.array() += 2 * pixel;
  const double cellsX = std::ceil((high.x() - low.x()) / pixel);
  const double cellsY = std::ceil((high.y() - low.y()) / pixel);
  if (cellsX * cellsY > 1e8)
  {
    throw std::invalid_argument("ProjectedBoundary: pixel size too small for the mesh extent");
  }
  const int nx = static_cast<int>(cellsX);
  const int ny = static_cast<int>(cellsY);
  std::vector<unsigned char> inside(static_cast<size_t>(nx) * ny, 0);
  for (const auto& t : triangles)
  {
    for (int v : t)
    {
      if (v < 0 || v >= static_cast<int>(vertices.size()))
      {
        throw std::invalid_argument("ProjectedBoundary: a triangle index is out of range");
      }
    }
    const Eigen::Vector2d a = projected[static_cast<size_t>(t[0])];
    const Eigen::Vector2d b = projected[static_cast<size_t>(t[1])];
    const Eigen::Vector2d c = projected[static_cast<size_t>(t[2])];
    const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (std::fabs(area) < 1e-12)
    {
      continue;
    }
    const Eigen::Vector2d lo = a.cwiseMin(b).cwiseMin(c);
    const Eigen::Vector2d hi = a.cwiseMax(b).cwiseMax(c);
    const int x0 = std::max(0, static_cast<int>(std::floor((lo.x() - low.x()) / pixel)));
    const int x1 = std::min(nx - 1, static_cast<int>(std::ceil((hi.x() - low.x()) / pixel)));
    const int y0 = std::max(0, static_cast<int>(std::floor((lo.y() - low.y()) / pixel)));
    const int y1 = std::min(ny - 1, static_cast<int>(std::ceil((hi.y() - low.y()) / pixel)));
    for (int y = y0; y <= y1; ++y)
    {
      for (int x = x0; x <= x1; ++x)
      {
        const Eigen::Vector2d p(low.x() + (x + 0.5) * pixel, low.y() + (y + 0.5) * pixel);
        const double w0 = ((b - p).x() * (c - p).y() - (b - p).y() * (c - p).x()) / area;
        const double w1 = ((c - p).x() * (a - p).y() - (c - p).y() * (a - p).x()) / area;
        const double w2 = 1.0 - w0 - w1;
        if (w0 >= -1e-9 && w1 >= -1e-9 && w2 >= -1e-9)
        {
          inside[static_cast<size_t>(y) * nx + x] = 1;
        }
      }
    }
  }
  Points2 boundary;
  for (int y = 1; y < ny - 1; ++y)
  {
    for (int x = 1; x < nx - 1; ++x)
    {
      const size_t i = static_cast<size_t>(y) * nx + x;
      if (inside[i] && (!inside[i - 1] || !inside[i + 1] || !inside[i - nx] || !inside[i + nx]))
      {
        boundary.emplace_back(low.x() + (x + 0.5) * pixel, low.y() + (y + 0.5) * pixel);
      }
    }
  }
  return boundary;
}

Points2 OutlineNormals(const Points2& outline)
{
  if (outline.size() < 3)
  {
    throw std::invalid_argument("OutlineNormals: need at least 3 outline points");
  }
  // The principal direction of each point's neighbours is the tangent; the
  // normal is its perpendicular, oriented away from the centroid.
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  registration::Points embedded;
  for (const auto& p : outline)
  {
    centroid += p;
    embedded.emplace_back(p.x(), p.y(), 0.0);
  }
  centroid /= static_cast<double>(outline.size());
  registration::PointLocator locator(embedded);
  const int k = std::min<int>(12, static_cast<int>(outline.size()));
  Points2 normals;
  for (size_t i = 0; i < outline.size(); ++i)
  {
    std::vector<int> near = locator.Nearest(embedded[i], k, nullptr);
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int j : near)
    {
      mean += outline[static_cast<size_t>(j)];
    }
    mean /= static_cast<double>(near.size());
    Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
    for (int j : near)
    {
      const Eigen::Vector2d d = outline[static_cast<size_t>(j)] - mean;
      covariance += d * d.transpose();
    }
    // Smallest-eigenvalue eigenvector of a symmetric 2x2 matrix.
    const double a = covariance(0, 0);
    const double b = covariance(0, 1);
    const double c = covariance(1, 1);
    const double smallest = 0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b);
    Eigen::Vector2d n(b, smallest - a);
    if (n.norm() < 1e-12)
    {
      n = Eigen::Vector2d(smallest - c, b);
    }
    if (n.norm() < 1e-12)
    {
      n = outline[i] - centroid;
    }
    n.normalize();
    if (n.dot(outline[i] - centroid) < 0)
    {
      n = -n;
    }
    normals.push_back(n);
  }
  return normals;
}

template struct GaussianDeformation<2>;
template struct GaussianDeformation<3>;
template std::vector<int> SpreadLocations<2>(const PointsT<2>&, int);
template std::vector<int> SpreadLocations<3>(const PointsT<3>&, int);
template GaussianDeformation<2> ToolDeformation<2>(
  const PointsT<2>&, int, const Eigen::Vector2d&, double, bool, double);
template GaussianDeformation<3> ToolDeformation<3>(
  const PointsT<3>&, int, const Eigen::Vector3d&, double, bool, double);

} // namespace lapnav::deformable
