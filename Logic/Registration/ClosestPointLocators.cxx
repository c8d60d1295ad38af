#include "ClosestPointLocators.h"

#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace lapnav::registration
{

// ---------------------------------------------------------------------------
// k-d tree over points

namespace
{
struct PointsAdaptor
{
  const Points& Data;
  size_t kdtree_get_point_count() const { return this->Data.size(); }
  double kdtree_get_pt(uint32_t index, size_t axis) const { return this->Data[index][static_cast<Eigen::Index>(axis)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const
  {
    return false;
  }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointsAdaptor>, PointsAdaptor, 3, uint32_t>;

// A one-nearest-neighbour result set whose search radius starts at a known
// upper bound, so that branches farther than the hinted point are never visited.
struct BoundedNearestResult
{
  double Worst;
  uint32_t Index = 0;
  bool Found = false;
  size_t size() const { return this->Found ? 1 : 0; }
  bool full() const { return this->Found; }
  double worstDist() const { return this->Worst; }
  bool addPoint(double distance, uint32_t index)
  {
    if (distance < this->Worst || !this->Found)
    {
      this->Worst = distance;
      this->Index = index;
      this->Found = true;
    }
    return true;
  }
};
} // namespace

struct PointLocator::Internal
{
  const Points& Data;
  PointsAdaptor Adaptor;
  KdTree Tree;
  explicit Internal(const Points& points)
    : Data(points)
    , Adaptor{ points }
    , Tree(3, Adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(8))
  {
  }
};

PointLocator::PointLocator(const Points& points)
{
  if (points.empty())
  {
    throw std::invalid_argument("PointLocator: the point set is empty");
  }
  this->Impl = std::make_unique<Internal>(points);
}

PointLocator::~PointLocator() = default;

ClosestPoint PointLocator::Nearest(const Eigen::Vector3d& query, int hint) const
{
  const Points& data = this->Impl->Data;
  BoundedNearestResult result{ std::numeric_limits<double>::max() };
  if (hint >= 0 && static_cast<size_t>(hint) < data.size())
  {
    // Slightly above the hint's distance so the hint itself is found again when it is the nearest.
    const double d2 = (data[hint] - query).squaredNorm();
    result.Worst = d2 * (1.0 + 1e-12) + 1e-300;
    result.Index = static_cast<uint32_t>(hint);
  }
  this->Impl->Tree.findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (!result.Found)
  {
    // Only reachable when the hint was nearest and its bound excluded nothing closer.
    result.Index = static_cast<uint32_t>(hint);
  }
  ClosestPoint closest;
  closest.index = static_cast<int>(result.Index);
  closest.point = data[result.Index];
  closest.squaredDistance = (closest.point - query).squaredNorm();
  return closest;
}

std::vector<int> PointLocator::Nearest(const Eigen::Vector3d& query, int count, std::vector<double>* squaredDistances) const
{
  const size_t n = std::min(static_cast<size_t>(std::max(count, 0)), this->Impl->Data.size());
  std::vector<uint32_t> indices(n);
  std::vector<double> distances(n);
  if (n > 0)
  {
    const size_t found = this->Impl->Tree.knnSearch(query.data(), n, indices.data(), distances.data());
    indices.resize(found);
    distances.resize(found);
  }
  if (squaredDistances)
  {
    *squaredDistances = distances;
  }
  return std::vector<int>(indices.begin(), indices.end());
}

// ---------------------------------------------------------------------------
// Closest point on a triangle, by the Voronoi region of the query (Ericson 5.1.5)

namespace
{
Eigen::Vector3d ClosestPointOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b)
{
  const Eigen::Vector3d ab = b - a;
  const double length2 = ab.squaredNorm();
  if (length2 <= 0.0)
  {
    return a;
  }
  const double t = std::clamp((p - a).dot(ab) / length2, 0.0, 1.0);
  return a + t * ab;
}
} // namespace

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c)
{
  const Eigen::Vector3d ab = b - a;
  const Eigen::Vector3d ac = c - a;
  const Eigen::Vector3d ap = p - a;
  const double d1 = ab.dot(ap);
  const double d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0)
  {
    return a;
  }
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp);
  const double d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3)
  {
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0)
  {
    return a + (d1 / (d1 - d3)) * ab;
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp);
  const double d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6)
  {
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0)
  {
    return a + (d2 / (d2 - d6)) * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
  {
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double sum = va + vb + vc;
  if (!(sum > 0.0))
  {
    // Zero-area triangle: its closest point lies on one of its edges.
    const Eigen::Vector3d candidates[3] = { ClosestPointOnSegment(p, a, b), ClosestPointOnSegment(p, b, c),
                                            ClosestPointOnSegment(p, c, a) };
    int best = 0;
    for (int i = 1; i < 3; ++i)
    {
      if ((candidates[i] - p).squaredNorm() < (candidates[best] - p).squaredNorm())
      {
        best = i;
      }
    }
    return candidates[best];
  }
  return a + (vb / sum) * ab + (vc / sum) * ac;
}

// ---------------------------------------------------------------------------
// Bounding-volume hierarchy over triangles

namespace
{
struct Box
{
  Eigen::Vector3d Min = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector3d Max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::max());
  void Add(const Eigen::Vector3d& p)
  {
    this->Min = this->Min.cwiseMin(p);
    this->Max = this->Max.cwiseMax(p);
  }
  void Add(const Box& other)
  {
    this->Min = this->Min.cwiseMin(other.Min);
    this->Max = this->Max.cwiseMax(other.Max);
  }
  double SquaredDistance(const Eigen::Vector3d& p) const
  {
    const Eigen::Vector3d below = (this->Min - p).cwiseMax(0.0);
    const Eigen::Vector3d above = (p - this->Max).cwiseMax(0.0);
    return (below + above).squaredNorm();
  }
  // Slab test of the segment from + t * direction, t in [0, 1].
  bool HitBySegment(const Eigen::Vector3d& from, const Eigen::Vector3d& inverseDirection) const
  {
    double tMin = 0.0;
    double tMax = 1.0;
    for (int axis = 0; axis < 3; ++axis)
    {
      double t1 = (this->Min[axis] - from[axis]) * inverseDirection[axis];
      double t2 = (this->Max[axis] - from[axis]) * inverseDirection[axis];
      if (std::isnan(t1) || std::isnan(t2))
      {
        // Segment parallel to this slab and on its boundary plane: treat as inside.
        continue;
      }
      if (t1 > t2)
      {
        std::swap(t1, t2);
      }
      tMin = std::max(tMin, t1);
      tMax = std::min(tMax, t2);
      if (tMin > tMax)
      {
        return false;
      }
    }
    return true;
  }
};

struct Node
{
  Box Bounds;
  int First = 0; ///< leaf: first triangle slot; inner: index of the first child (the second follows)
  int Count = 0; ///< leaf: number of triangles; 0 for inner nodes
};

// Vertex indices only: the vertex array is small enough to stay in cache, and
// a lean node array keeps construction cheap (it happens once per registration).
struct PackedTriangle
{
  int V[3];
  int Id;
};

constexpr int LeafSize = 4;
} // namespace

struct TriangleLocator::Internal
{
  const Points& Vertices;
  std::vector<Node> Nodes;
  std::vector<PackedTriangle> Triangles; ///< in leaf order
  std::vector<int> SlotOfTriangle;       ///< original triangle id -> slot, -1 when not indexed

  explicit Internal(const Points& vertices)
    : Vertices(vertices)
  {
  }

  void Build(std::vector<int>& order, const std::vector<Eigen::Vector3f>& centroids,
             const std::vector<std::array<int, 3>>& triangles)
  {
    struct Task
    {
      int Node, Begin, End;
    };
    this->Nodes.reserve(order.size());
    this->Nodes.emplace_back();
    std::vector<Task> tasks{ { 0, 0, static_cast<int>(order.size()) } };
    while (!tasks.empty())
    {
      const Task task = tasks.back();
      tasks.pop_back();
      Box bounds;
      Eigen::Vector3f low = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
      Eigen::Vector3f high = -low;
      for (int i = task.Begin; i < task.End; ++i)
      {
        for (int v : triangles[order[i]])
        {
          bounds.Add(this->Vertices[v]);
        }
        low = low.cwiseMin(centroids[order[i]]);
        high = high.cwiseMax(centroids[order[i]]);
      }
      this->Nodes[task.Node].Bounds = bounds;
      const int count = task.End - task.Begin;
      Eigen::Index axis = 0;
      const float extent = (high - low).maxCoeff(&axis);
      if (count <= LeafSize || !(extent > 0.0f))
      {
        this->Nodes[task.Node].First = task.Begin;
        this->Nodes[task.Node].Count = count;
        continue;
      }
      const int middle = task.Begin + count / 2;
      std::nth_element(order.begin() + task.Begin, order.begin() + middle, order.begin() + task.End,
                       [&](int l, int r) { return centroids[l][axis] < centroids[r][axis]; });
      const int firstChild = static_cast<int>(this->Nodes.size());
      this->Nodes.emplace_back();
      this->Nodes.emplace_back();
      this->Nodes[task.Node].First = firstChild;
      this->Nodes[task.Node].Count = 0;
      tasks.push_back({ firstChild, task.Begin, middle });
      tasks.push_back({ firstChild + 1, middle, task.End });
    }
  }

  void TestLeaf(const Node& node, const Eigen::Vector3d& query, ClosestPoint& best) const
  {
    for (int slot = node.First; slot < node.First + node.Count; ++slot)
    {
      const PackedTriangle& t = this->Triangles[slot];
      const Eigen::Vector3d candidate =
        ClosestPointOnTriangle(query, this->Vertices[t.V[0]], this->Vertices[t.V[1]], this->Vertices[t.V[2]]);
      const double d2 = (candidate - query).squaredNorm();
      if (d2 < best.squaredDistance)
      {
        best.squaredDistance = d2;
        best.index = t.Id;
        best.point = candidate;
      }
    }
  }
};

TriangleLocator::TriangleLocator(const Points& vertices, const std::vector<std::array<int, 3>>& triangles,
                                 const std::vector<int>& triangleSubset)
  : Impl(std::make_unique<Internal>(vertices))
{
  std::vector<int> ids = triangleSubset;
  if (ids.empty())
  {
    ids.resize(triangles.size());
    for (size_t i = 0; i < triangles.size(); ++i)
    {
      ids[i] = static_cast<int>(i);
    }
  }
  if (ids.empty())
  {
    throw std::invalid_argument("TriangleLocator: the mesh has no triangles");
  }
  const int vertexCount = static_cast<int>(vertices.size());
  std::vector<Eigen::Vector3f> centroids(triangles.size());
  this->Impl->SlotOfTriangle.assign(triangles.size(), -1);
  for (int id : ids)
  {
    if (id < 0 || static_cast<size_t>(id) >= triangles.size())
    {
      throw std::invalid_argument("TriangleLocator: triangle subset index " + std::to_string(id) + " out of range");
    }
    for (int v : triangles[id])
    {
      if (v < 0 || v >= vertexCount)
      {
        throw std::invalid_argument("TriangleLocator: triangle " + std::to_string(id) + " refers to vertex " +
                                    std::to_string(v) + " of " + std::to_string(vertexCount));
      }
    }
    centroids[id] = ((vertices[triangles[id][0]] + vertices[triangles[id][1]] + vertices[triangles[id][2]]) / 3.0).cast<float>();
  }
  this->Impl->Build(ids, centroids, triangles);
  this->Impl->Triangles.reserve(ids.size());
  for (size_t slot = 0; slot < ids.size(); ++slot)
  {
    const auto& t = triangles[ids[slot]];
    this->Impl->Triangles.push_back({ { t[0], t[1], t[2] }, ids[slot] });
    this->Impl->SlotOfTriangle[ids[slot]] = static_cast<int>(slot);
  }
}

TriangleLocator::~TriangleLocator() = default;

ClosestPoint TriangleLocator::Closest(const Eigen::Vector3d& query, int hint) const
{
  const Internal& impl = *this->Impl;
  ClosestPoint best;
  best.squaredDistance = std::numeric_limits<double>::max();
  if (hint >= 0 && static_cast<size_t>(hint) < impl.SlotOfTriangle.size() && impl.SlotOfTriangle[hint] >= 0)
  {
    const PackedTriangle& t = impl.Triangles[impl.SlotOfTriangle[hint]];
    best.point = ClosestPointOnTriangle(query, impl.Vertices[t.V[0]], impl.Vertices[t.V[1]], impl.Vertices[t.V[2]]);
    best.squaredDistance = (best.point - query).squaredNorm();
    best.index = t.Id;
  }
  // A fixed-size stack suffices: the tree depth is about log2(triangles / LeafSize) < 64.
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0)
  {
    const Node& node = impl.Nodes[stack[--top]];
    if (node.Bounds.SquaredDistance(query) >= best.squaredDistance)
    {
      continue;
    }
    if (node.Count > 0)
    {
      impl.TestLeaf(node, query, best);
      continue;
    }
    const double d0 = impl.Nodes[node.First].Bounds.SquaredDistance(query);
    const double d1 = impl.Nodes[node.First + 1].Bounds.SquaredDistance(query);
    // Push the farther child first so the nearer one is searched first and tightens the bound.
    if (d0 <= d1)
    {
      if (d1 < best.squaredDistance)
        stack[top++] = node.First + 1;
      if (d0 < best.squaredDistance)
        stack[top++] = node.First;
    }
    else
    {
      if (d0 < best.squaredDistance)
        stack[top++] = node.First;
      if (d1 < best.squaredDistance)
        stack[top++] = node.First + 1;
    }
  }
  return best;
}

bool TriangleLocator::SegmentHitsAnyTriangle(const Eigen::Vector3d& from, const Eigen::Vector3d& to, int ignoreTriangle) const
{
  const Internal& impl = *this->Impl;
  const Eigen::Vector3d direction = to - from;
  const Eigen::Vector3d inverse = direction.cwiseInverse();
  constexpr double epsilon = 1e-12;
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0)
  {
    const Node& node = impl.Nodes[stack[--top]];
    if (!node.Bounds.HitBySegment(from, inverse))
    {
      continue;
    }
    if (node.Count == 0)
    {
      stack[top++] = node.First;
      stack[top++] = node.First + 1;
      continue;
    }
    for (int slot = node.First; slot < node.First + node.Count; ++slot)
    {
      const PackedTriangle& t = impl.Triangles[slot];
      if (t.Id == ignoreTriangle)
      {
        continue;
      }
      const Eigen::Vector3d& a = impl.Vertices[t.V[0]];
      const Eigen::Vector3d e1 = impl.Vertices[t.V[1]] - a;
      const Eigen::Vector3d e2 = impl.Vertices[t.V[2]] - a;
      const Eigen::Vector3d p = direction.cross(e2);
      const double determinant = e1.dot(p);
      if (std::abs(determinant) < epsilon * e1.norm() * e2.norm() * direction.norm())
      {
        continue; // segment parallel to the triangle's plane
      }
      const double inverseDeterminant = 1.0 / determinant;
      const Eigen::Vector3d s = from - a;
      const double u = s.dot(p) * inverseDeterminant;
      if (u < 0.0 || u > 1.0)
      {
        continue;
      }
      const Eigen::Vector3d q = s.cross(e1);
      const double v = direction.dot(q) * inverseDeterminant;
      if (v < 0.0 || u + v > 1.0)
      {
        continue;
      }
      const double along = e2.dot(q) * inverseDeterminant;
      if (along > 1e-9 && along < 1.0 - 1e-9)
      {
        return true;
      }
    }
  }
  return false;
}

} // namespace lapnav::registration
