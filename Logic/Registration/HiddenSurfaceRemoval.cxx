#include "HiddenSurfaceRemoval.h"

#include "ClosestPointLocators.h"

#include <stdexcept>
#include <string>

namespace lapnav::registration
{

std::vector<unsigned char> VisibleTriangles(const Points& vertices, const std::vector<std::array<int, 3>>& triangles,
                                            const Eigen::Vector3d& viewpoint, const VisibilityOptions& options)
{
  if (!viewpoint.allFinite())
  {
    throw std::invalid_argument("hidden-surface removal: the viewpoint is NaN or infinite");
  }
  const int count = static_cast<int>(vertices.size());
  std::vector<unsigned char> visible(triangles.size(), 0);
  std::vector<int> front;
  for (size_t i = 0; i < triangles.size(); ++i)
  {
    const auto& t = triangles[i];
    for (int v : t)
    {
      if (v < 0 || v >= count)
      {
        throw std::invalid_argument("hidden-surface removal: triangle " + std::to_string(i) + " refers to vertex " +
                                    std::to_string(v) + " of " + std::to_string(count));
      }
    }
    const Eigen::Vector3d normal = (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
    const Eigen::Vector3d centroid = (vertices[t[0]] + vertices[t[1]] + vertices[t[2]]) / 3.0;
    if ((viewpoint - centroid).dot(normal) > 0.0)
    {
      visible[i] = 1;
      front.push_back(static_cast<int>(i));
    }
  }
  if (options.rayCasting && !front.empty())
  {
    // Only front faces can occlude: a back face in the way implies a front face of the same closed surface nearer.
    // Meshes need not be closed, though, so all triangles are tested as occluders.
    const TriangleLocator occluders(vertices, triangles);
    for (int i : front)
    {
      const auto& t = triangles[i];
      const Eigen::Vector3d centroid = (vertices[t[0]] + vertices[t[1]] + vertices[t[2]]) / 3.0;
      if (occluders.SegmentHitsAnyTriangle(centroid, viewpoint, i))
      {
        visible[i] = 0;
      }
    }
  }
  return visible;
}

Surface VisiblePart(const Surface& surface, const Eigen::Vector3d& viewpoint, const VisibilityOptions& options)
{
  const bool hasNormals = !surface.normals.empty();
  if (hasNormals && surface.normals.size() != surface.points.size())
  {
    throw std::invalid_argument("hidden-surface removal: " + std::to_string(surface.normals.size()) + " normals for " +
                                std::to_string(surface.points.size()) + " points");
  }
  Surface visible;
  if (surface.triangles.empty())
  {
    if (!hasNormals)
    {
      throw std::invalid_argument("hidden-surface removal: a point cloud needs normals (or triangles) to be culled");
    }
    if (options.rayCasting)
    {
      throw std::invalid_argument("hidden-surface removal: ray casting needs triangles");
    }
    for (size_t i = 0; i < surface.points.size(); ++i)
    {
      if ((viewpoint - surface.points[i]).dot(surface.normals[i]) > 0.0)
      {
        visible.points.push_back(surface.points[i]);
        visible.normals.push_back(surface.normals[i]);
      }
    }
    return visible;
  }
  const std::vector<unsigned char> keep = VisibleTriangles(surface.points, surface.triangles, viewpoint, options);
  std::vector<int> newIndex(surface.points.size(), -1);
  for (size_t i = 0; i < surface.triangles.size(); ++i)
  {
    if (!keep[i])
    {
      continue;
    }
    std::array<int, 3> t{};
    for (int k = 0; k < 3; ++k)
    {
      const int v = surface.triangles[i][k];
      if (newIndex[v] < 0)
      {
        newIndex[v] = static_cast<int>(visible.points.size());
        visible.points.push_back(surface.points[v]);
        if (hasNormals)
        {
          visible.normals.push_back(surface.normals[v]);
        }
      }
      t[k] = newIndex[v];
    }
    visible.triangles.push_back(t);
  }
  return visible;
}

} // namespace lapnav::registration
