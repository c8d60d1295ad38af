#include "PointCloudFilters.h"

#include "ClosestPointLocators.h"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace lapnav
{
namespace reconstruction
{
void RequireValidCloud(const ColouredPoints& cloud, const std::string& what)
{
  if (!cloud.PointColours.empty() && cloud.PointColours.size() != cloud.Positions.size())
  {
    throw std::invalid_argument(what + " has " + std::to_string(cloud.PointColours.size()) + " colours for " +
      std::to_string(cloud.Positions.size()) + " points");
  }
  for (std::size_t i = 0; i < cloud.Positions.size(); ++i)
  {
    if (!cloud.Positions[i].allFinite())
    {
      throw std::invalid_argument(what + " point " + std::to_string(i) + " is NaN or infinite");
    }
  }
}

ColouredPoints ToCloud(const StereoPatch& patch)
{
  return { patch.PointsInCamera, patch.PointColours };
}

ColouredPoints ToCloud(StereoPatch&& patch)
{
  return { std::move(patch.PointsInCamera), std::move(patch.PointColours) };
}

Eigen::Matrix4d CameraToTracker(const Eigen::Matrix4d& markerToTracker, const Eigen::Matrix4d& cameraToMarker)
{
  return markerToTracker * cameraToMarker;
}

ColouredPoints TransformCloud(const ColouredPoints& cloud, const Eigen::Matrix4d& transform)
{
  RequireValidCloud(cloud, "cloud");
  const Eigen::Matrix3d r = transform.topLeftCorner<3, 3>();
  if (!transform.allFinite() || (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-4 ||
    std::abs(r.determinant() - 1.0) > 1e-4 || (transform.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
  {
    throw std::invalid_argument("the camera pose is not a rigid transform");
  }
  ColouredPoints out;
  out.PointColours = cloud.PointColours;
  out.Positions.reserve(cloud.Positions.size());
  for (const Eigen::Vector3d& p : cloud.Positions)
  {
    out.Positions.push_back(r * p + transform.topRightCorner<3, 1>());
  }
  return out;
}

ColouredPoints Composite(const std::vector<ColouredPoints>& clouds)
{
  ColouredPoints out;
  bool allColoured = true;
  for (const ColouredPoints& c : clouds)
  {
    RequireValidCloud(c, "patch");
    allColoured = allColoured && (c.PointColours.size() == c.Positions.size());
  }
  for (const ColouredPoints& c : clouds)
  {
    out.Positions.insert(out.Positions.end(), c.Positions.begin(), c.Positions.end());
    if (allColoured)
    {
      out.PointColours.insert(out.PointColours.end(), c.PointColours.begin(), c.PointColours.end());
    }
  }
  return out;
}

namespace
{
/// A map from 64-bit keys (never ~0) to dense indices 0, 1, 2, ... in the
/// order the keys were first inserted: open addressing with linear probing,
/// no per-entry allocation (std::unordered_map's node allocations were most of
/// the voxel grid's time on 400 000 points).
class KeyIndex
{
public:
  explicit KeyIndex(std::size_t expected)
  {
    std::size_t capacity = 64;
    while (capacity < 2 * expected)
    {
      capacity *= 2;
    }
    this->Resize(capacity);
  }

  std::size_t Size() const { return this->Count; }

  /// The key's index, inserting it with the next index when it is new.
  int FindOrInsert(std::uint64_t key)
  {
    if (2 * (this->Count + 1) > this->Keys.size())
    {
      this->Resize(2 * this->Keys.size());
    }
    std::size_t slot = Hash(key) & this->Mask;
    while (this->Keys[slot] != Empty)
    {
      if (this->Keys[slot] == key)
      {
        return this->Values[slot];
      }
      slot = (slot + 1) & this->Mask;
    }
    this->Keys[slot] = key;
    this->Values[slot] = static_cast<int>(this->Count);
    return static_cast<int>(this->Count++);
  }

  /// The key's index, or -1.
  int Find(std::uint64_t key) const
  {
    std::size_t slot = Hash(key) & this->Mask;
    while (this->Keys[slot] != Empty)
    {
      if (this->Keys[slot] == key)
      {
        return this->Values[slot];
      }
      slot = (slot + 1) & this->Mask;
    }
    return -1;
  }

private:
  static constexpr std::uint64_t Empty = ~std::uint64_t(0);

  static std::size_t Hash(std::uint64_t k)
  {
    // The finaliser of MurmurHash3: neighbouring cells land far apart.
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    k *= 0xc4ceb9fe1a85ec53ULL;
    k ^= k >> 33;
    return static_cast<std::size_t>(k);
  }

  void Resize(std::size_t capacity)
  {
    std::vector<std::uint64_t> oldKeys(capacity, Empty);
    std::vector<int> oldValues(capacity, -1);
    oldKeys.swap(this->Keys);
    oldValues.swap(this->Values);
    this->Mask = capacity - 1;
    for (std::size_t i = 0; i < oldKeys.size(); ++i)
    {
      if (oldKeys[i] != Empty)
      {
        std::size_t slot = Hash(oldKeys[i]) & this->Mask;
        while (this->Keys[slot] != Empty)
        {
          slot = (slot + 1) & this->Mask;
        }
        this->Keys[slot] = oldKeys[i];
        this->Values[slot] = oldValues[i];
      }
    }
  }

  std::vector<std::uint64_t> Keys;
  std::vector<int> Values;
  std::size_t Mask = 0;
  std::size_t Count = 0;
};

/// Runs body(begin, end) over [0, n) on `threads` threads (0: the hardware's).
void ParallelRanges(std::size_t n, int threads, const std::function<void(std::size_t, std::size_t)>& body)
{
  std::size_t workers = threads > 0 ? static_cast<std::size_t>(threads)
                                    : std::max(1u, std::min(8u, std::thread::hardware_concurrency()));
  // Below a few thousand points a thread costs more than it saves.
  workers = std::min(workers, std::max<std::size_t>(1, n / 4096));
  if (workers <= 1)
  {
    body(0, n);
    return;
  }
  std::vector<std::thread> pool;
  std::exception_ptr failure;
  std::mutex failureLock;
  for (std::size_t w = 0; w < workers; ++w)
  {
    const std::size_t begin = n * w / workers;
    const std::size_t end = n * (w + 1) / workers;
    pool.emplace_back([&, begin, end] {
      try
      {
        body(begin, end);
      }
      catch (...)
      {
        const std::lock_guard<std::mutex> lock(failureLock);
        failure = std::current_exception();
      }
    });
  }
  for (std::thread& t : pool)
  {
    t.join();
  }
  if (failure)
  {
    std::rethrow_exception(failure);
  }
}

/// Exact k-nearest-neighbour search on a uniform grid of cubic cells, points
/// of a cell stored contiguously (compressed rows). A query visits the cells
/// at Chebyshev distance 0, 1, 2 from its own; after shell s every point
/// closer than s * cell + (the query's distance to its own cell's faces) has
/// been seen, so the search stops once the k-th distance is inside that.
class NeighbourGrid
{
public:
  static constexpr int MaximumShell = 2;
  static constexpr std::int64_t MaximumCells = std::int64_t(1) << 20; // per axis, keys pack 21 bits

  /// `perCell`: the mean number of points per occupied cell to aim at.
  NeighbourGrid(const Points& points, double perCell)
    : Cloud(points)
  {
    Eigen::Vector3d lo = points.front();
    Eigen::Vector3d hi = lo;
    for (const Eigen::Vector3d& p : points)
    {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    this->Lo = lo;
    Eigen::Vector3d extent = hi - lo;
    std::sort(extent.data(), extent.data() + 3);
    const double n = static_cast<double>(points.size());
    // First guess: the points spread over a surface of the two largest extents.
    double cell = extent[1] * extent[2] > 0.0 ? std::sqrt(extent[1] * extent[2] * perCell / n)
                                              : extent[2] / std::max(1.0, n / perCell);
    if (!(cell > 0.0))
    {
      cell = 1.0; // all points coincide
    }
    for (int round = 0; round < 3; ++round)
    {
      cell = std::max(cell, extent[2] / static_cast<double>(MaximumCells - 1));
      this->Build(cell);
      const double occupancy = n / static_cast<double>(this->Starts.size() - 1);
      if (round == 2 || (occupancy > 0.5 * perCell && occupancy < 2.0 * perCell))
      {
        break;
      }
      // Occupancy grows with the cell's area on a surface.
      cell *= std::sqrt(perCell / occupancy);
    }
  }

  /// The `count` smallest squared distances from point `i` to the cloud (its
  /// own 0 included), ascending, into `squared`; false when the two shells did
  /// not prove them (the caller asks the k-d tree).
  bool Nearest(std::size_t i, std::size_t count, std::vector<double>& squared) const
  {
    // All candidates of a shell are gathered, then the `count` smallest
    // selected (nth_element): cheaper than a heap for the ~100 candidates of
    // a surface patch.
    squared.clear();
    const Eigen::Vector3d& p = this->Cloud[i];
    const std::array<std::int64_t, 3>& c = this->CellOf[i];
    double margin = std::numeric_limits<double>::max();
    for (int a = 0; a < 3; ++a)
    {
      const double inside = p[a] - (this->Lo[a] + static_cast<double>(c[a]) * this->Cell);
      margin = std::min({ margin, inside, this->Cell - inside });
    }
    margin = std::max(0.0, margin);
    for (int s = 0; s <= MaximumShell; ++s)
    {
      for (std::int64_t dz = -s; dz <= s; ++dz)
      {
        for (std::int64_t dy = -s; dy <= s; ++dy)
        {
          const bool face = std::abs(dz) == s || std::abs(dy) == s;
          for (std::int64_t dx = -s; dx <= s; dx += (face ? 1 : std::max<std::int64_t>(1, 2 * s)))
          {
            const int cell = this->FindCell(c[0] + dx, c[1] + dy, c[2] + dz);
            if (cell < 0)
            {
              continue;
            }
            for (int k = this->Starts[cell]; k < this->Starts[cell + 1]; ++k)
            {
              squared.push_back((this->Cloud[this->Members[k]] - p).squaredNorm());
            }
          }
        }
      }
      if (squared.size() < count)
      {
        continue;
      }
      const auto kth = squared.begin() + static_cast<std::ptrdiff_t>(count) - 1;
      std::nth_element(squared.begin(), kth, squared.end());
      const double covered = s * this->Cell + margin;
      if (*kth <= covered * covered)
      {
        squared.resize(count);
        std::sort(squared.begin(), squared.end());
        return true;
      }
    }
    return false;
  }

  std::size_t CellCount() const { return this->Starts.size() - 1; }

  /// For every point of `cell`, the `count` smallest squared distances (as
  /// Nearest) from the 3x3x3 block of cells around it, gathered once for the
  /// cell; `resolved[k]` is 0 for the members this block did not prove
  /// (their caller asks Nearest). Hash lookups and scattered reads are then
  /// per cell rather than per point.
  template <typename Visit>
  void NearestInBlock(std::size_t cell, std::size_t count, std::vector<double>& block, std::vector<double>& squared,
    Visit&& visit) const
  {
    const std::array<std::int64_t, 3>& c = this->CellOf[this->Members[this->Starts[cell]]];
    // Coordinates one axis after the other, so the distance loop vectorises.
    block.clear();
    std::size_t size = 0;
    for (std::int64_t dz = -1; dz <= 1; ++dz)
    {
      for (std::int64_t dy = -1; dy <= 1; ++dy)
      {
        for (std::int64_t dx = -1; dx <= 1; ++dx)
        {
          const int other = this->FindCell(c[0] + dx, c[1] + dy, c[2] + dz);
          if (other >= 0)
          {
            size += static_cast<std::size_t>(this->Starts[other + 1] - this->Starts[other]);
            this->Neighbours.push_back(other);
          }
        }
      }
    }
    block.resize(3 * size);
    double* bx = block.data();
    double* by = bx + size;
    double* bz = by + size;
    std::size_t b = 0;
    for (int other : this->Neighbours)
    {
      for (int k = this->Starts[other]; k < this->Starts[other + 1]; ++k, ++b)
      {
        const Eigen::Vector3d& q = this->Cloud[this->Members[k]];
        bx[b] = q.x();
        by[b] = q.y();
        bz[b] = q.z();
      }
    }
    this->Neighbours.clear();
    for (int k = this->Starts[cell]; k < this->Starts[cell + 1]; ++k)
    {
      const std::size_t i = static_cast<std::size_t>(this->Members[k]);
      const Eigen::Vector3d& p = this->Cloud[i];
      double margin = std::numeric_limits<double>::max();
      for (int a = 0; a < 3; ++a)
      {
        const double inside = p[a] - (this->Lo[a] + static_cast<double>(c[a]) * this->Cell);
        margin = std::min({ margin, inside, this->Cell - inside });
      }
      const double covered = this->Cell + std::max(0.0, margin);
      const double limit = covered * covered;
      bool proved = false;
      if (size >= count)
      {
        squared.resize(size);
        const double px = p.x(), py = p.y(), pz = p.z();
        for (std::size_t j = 0; j < size; ++j)
        {
          const double ex = bx[j] - px, ey = by[j] - py, ez = bz[j] - pz;
          squared[j] = ex * ex + ey * ey + ez * ez;
        }
        // Only distances inside the block's proven radius can settle the
        // k nearest; fewer than k of them and the point needs more shells.
        const auto inside = std::partition(squared.begin(), squared.end(), [limit](double d) { return d <= limit; });
        if (static_cast<std::size_t>(inside - squared.begin()) >= count)
        {
          const auto kth = squared.begin() + static_cast<std::ptrdiff_t>(count) - 1;
          std::nth_element(squared.begin(), kth, inside);
          squared.resize(count);
          std::sort(squared.begin(), squared.end());
          proved = true;
        }
      }
      visit(i, proved);
    }
  }

private:
  void Build(double cell)
  {
    this->Cell = cell;
    const std::size_t n = this->Cloud.size();
    KeyIndex index(n / 4 + 1);
    this->CellOf.resize(n);
    std::vector<int> cellIds(n);
    std::vector<int> counts;
    counts.reserve(n / 4 + 1);
    for (std::size_t i = 0; i < n; ++i)
    {
      const Eigen::Vector3d q = ((this->Cloud[i] - this->Lo) / cell).array().floor();
      std::array<std::int64_t, 3>& c = this->CellOf[i];
      for (int a = 0; a < 3; ++a)
      {
        c[a] = std::min<std::int64_t>(static_cast<std::int64_t>(q[a]), MaximumCells - 1);
      }
      const int id = index.FindOrInsert(Key(c[0], c[1], c[2]));
      if (id == static_cast<int>(counts.size()))
      {
        counts.push_back(0);
      }
      ++counts[id];
      cellIds[i] = id;
    }
    this->Starts.assign(counts.size() + 1, 0);
    for (std::size_t k = 0; k < counts.size(); ++k)
    {
      this->Starts[k + 1] = this->Starts[k] + counts[k];
    }
    std::vector<int> next(this->Starts.begin(), this->Starts.end() - 1);
    this->Members.resize(n);
    for (std::size_t i = 0; i < n; ++i)
    {
      this->Members[next[cellIds[i]]++] = static_cast<int>(i);
    }
    this->Index = std::make_unique<KeyIndex>(std::move(index));
  }

  static std::uint64_t Key(std::int64_t x, std::int64_t y, std::int64_t z)
  {
    return static_cast<std::uint64_t>(x) | (static_cast<std::uint64_t>(y) << 21) |
      (static_cast<std::uint64_t>(z) << 42);
  }

  int FindCell(std::int64_t x, std::int64_t y, std::int64_t z) const
  {
    if (x < 0 || y < 0 || z < 0 || x >= MaximumCells || y >= MaximumCells || z >= MaximumCells)
    {
      return -1;
    }
    return this->Index->Find(Key(x, y, z));
  }

  const Points& Cloud;
  /// Scratch of NearestInBlock, one grid per thread (thread_local).
  static thread_local std::vector<int> Neighbours;
  Eigen::Vector3d Lo = Eigen::Vector3d::Zero();
  double Cell = 1.0;
  std::vector<std::array<std::int64_t, 3>> CellOf;
  std::unique_ptr<KeyIndex> Index;
  std::vector<int> Starts;
  std::vector<int> Members;
};

thread_local std::vector<int> NeighbourGrid::Neighbours;
} // namespace

ColouredPoints VoxelGridFilter(const ColouredPoints& cloud, double voxelSize)
{
  RequireValidCloud(cloud, "cloud");
  if (!(voxelSize > 0.0) || !std::isfinite(voxelSize))
  {
    throw std::invalid_argument("voxel size must be > 0 mm, not " + std::to_string(voxelSize));
  }
  if (cloud.Positions.empty())
  {
    return cloud;
  }
  Eigen::Vector3d lo = cloud.Positions.front();
  Eigen::Vector3d hi = lo;
  for (const Eigen::Vector3d& p : cloud.Positions)
  {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d cells = ((hi - lo) / voxelSize).array().floor() + 1.0;
  if (cells.x() * cells.y() * cells.z() > 4.0e18)
  {
    throw std::invalid_argument("voxel size " + std::to_string(voxelSize) + " mm is too small for a cloud " +
      std::to_string((hi - lo).maxCoeff()) + " mm across");
  }
  const auto nx = static_cast<std::uint64_t>(cells.x());
  const auto ny = static_cast<std::uint64_t>(cells.y());
  // Sums in the order voxels are first met (the output order, independent of
  // the hash table's layout).
  std::vector<Eigen::Vector3d> positionSums;
  std::vector<Eigen::Vector3d> colourSums;
  std::vector<int> counts;
  const std::size_t n = cloud.Positions.size();
  KeyIndex index(n / 8 + 1);
  const bool coloured = !cloud.PointColours.empty();
  const double inverse = 1.0 / voxelSize;
  std::uint64_t previousKey = ~std::uint64_t(0);
  int previous = -1;
  for (std::size_t i = 0; i < n; ++i)
  {
    const Eigen::Vector3d q = ((cloud.Positions[i] - lo) * inverse).array().floor();
    const std::uint64_t key = static_cast<std::uint64_t>(q.x()) +
      nx * (static_cast<std::uint64_t>(q.y()) + ny * static_cast<std::uint64_t>(q.z()));
    // Neighbouring pixels of a patch mostly fall into the same voxel.
    const int v = key == previousKey ? previous : index.FindOrInsert(key);
    previousKey = key;
    previous = v;
    if (v == static_cast<int>(counts.size()))
    {
      positionSums.push_back(Eigen::Vector3d::Zero());
      colourSums.push_back(Eigen::Vector3d::Zero());
      counts.push_back(0);
    }
    positionSums[v] += cloud.Positions[i];
    if (coloured)
    {
      colourSums[v] += Eigen::Vector3d(cloud.PointColours[i][0], cloud.PointColours[i][1], cloud.PointColours[i][2]);
    }
    ++counts[v];
  }
  ColouredPoints out;
  out.Positions.reserve(counts.size());
  for (std::size_t v = 0; v < counts.size(); ++v)
  {
    out.Positions.push_back(positionSums[v] / counts[v]);
    if (coloured)
    {
      const Eigen::Vector3d c = colourSums[v] / counts[v];
      out.PointColours.push_back({ static_cast<std::uint8_t>(std::lround(c.x())),
        static_cast<std::uint8_t>(std::lround(c.y())), static_cast<std::uint8_t>(std::lround(c.z())) });
    }
  }
  return out;
}

ColouredPoints RemoveStatisticalOutliers(
  const ColouredPoints& cloud, const OutlierOptions& options, std::vector<unsigned char>* kept)
{
  RequireValidCloud(cloud, "cloud");
  if (options.Neighbours < 1 || options.Neighbours > 1000)
  {
    throw std::invalid_argument("outlier removal needs 1 to 1000 neighbours, not " +
      std::to_string(options.Neighbours));
  }
  if (!(options.StandardDeviations >= 0.0) || !std::isfinite(options.StandardDeviations))
  {
    throw std::invalid_argument("outlier removal needs a finite number of standard deviations >= 0");
  }
  if (options.Threads < 0 || options.Threads > 256)
  {
    throw std::invalid_argument("outlier removal needs 0 to 256 threads, not " + std::to_string(options.Threads));
  }
  const std::size_t n = cloud.Positions.size();
  if (kept)
  {
    kept->assign(n, 1);
  }
  if (n <= static_cast<std::size_t>(options.Neighbours))
  {
    return cloud;
  }
  // The point itself is among the k + 1 nearest at distance 0; it is dropped.
  const std::size_t count = static_cast<std::size_t>(options.Neighbours) + 1;
  const auto meanOf = [](const std::vector<double>& squared) {
    double sum = 0.0;
    for (std::size_t j = 1; j < squared.size(); ++j)
    {
      sum += std::sqrt(squared[j]);
    }
    return squared.size() > 1 ? sum / static_cast<double>(squared.size() - 1) : 0.0;
  };
  std::vector<double> meanDistance(n, 0.0);
  std::vector<unsigned char> unresolved(n, options.Search == NeighbourSearch::KdTree ? 1 : 0);
  if (options.Search == NeighbourSearch::Grid)
  {
    const NeighbourGrid grid(cloud.Positions, std::max(2.0, 0.4 * static_cast<double>(count)));
    ParallelRanges(grid.CellCount(), options.Threads, [&](std::size_t begin, std::size_t end) {
      std::vector<double> squared;
      std::vector<double> block;
      for (std::size_t cell = begin; cell < end; ++cell)
      {
        grid.NearestInBlock(cell, count, block, squared, [&](std::size_t i, bool proved) {
          // Two shells when the block was not enough (a sparse neighbourhood).
          if (proved || grid.Nearest(i, count, squared))
          {
            meanDistance[i] = meanOf(squared);
          }
          else
          {
            unresolved[i] = 1;
          }
        });
      }
    });
  }
  std::vector<std::size_t> rest;
  for (std::size_t i = 0; i < n; ++i)
  {
    if (unresolved[i])
    {
      rest.push_back(i);
    }
  }
  if (!rest.empty())
  {
    const registration::PointLocator locator(cloud.Positions);
    ParallelRanges(rest.size(), options.Threads, [&](std::size_t begin, std::size_t end) {
      std::vector<double> squared;
      for (std::size_t r = begin; r < end; ++r)
      {
        locator.Nearest(cloud.Positions[rest[r]], static_cast<int>(count), &squared);
        meanDistance[rest[r]] = meanOf(squared);
      }
    });
  }
  double mean = 0.0;
  for (double d : meanDistance)
  {
    mean += d;
  }
  mean /= static_cast<double>(n);
  double variance = 0.0;
  for (double d : meanDistance)
  {
    variance += (d - mean) * (d - mean);
  }
  const double sigma = std::sqrt(variance / static_cast<double>(n - 1));
  const double limit = mean + options.StandardDeviations * sigma;
  ColouredPoints out;
  for (std::size_t i = 0; i < n; ++i)
  {
    const bool keep = meanDistance[i] <= limit;
    if (kept)
    {
      (*kept)[i] = keep ? 1 : 0;
    }
    if (keep)
    {
      out.Positions.push_back(cloud.Positions[i]);
      if (!cloud.PointColours.empty())
      {
        out.PointColours.push_back(cloud.PointColours[i]);
      }
    }
  }
  return out;
}

ColouredPoints ProjectOntoLocalPlanes(const ColouredPoints& cloud, int neighbours)
{
  RequireValidCloud(cloud, "cloud");
  if (neighbours < 3 || neighbours > 1000)
  {
    throw std::invalid_argument("local-plane smoothing needs 3 to 1000 neighbours, not " + std::to_string(neighbours));
  }
  if (cloud.Positions.size() < static_cast<std::size_t>(neighbours))
  {
    return cloud;
  }
  const registration::PointLocator locator(cloud.Positions);
  ColouredPoints out = cloud;
  std::vector<double> squared;
  for (std::size_t i = 0; i < cloud.Positions.size(); ++i)
  {
    const std::vector<int> near = locator.Nearest(cloud.Positions[i], neighbours, &squared);
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int j : near)
    {
      centroid += cloud.Positions[j];
    }
    centroid /= static_cast<double>(near.size());
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (int j : near)
    {
      const Eigen::Vector3d d = cloud.Positions[j] - centroid;
      covariance += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
    const Eigen::Vector3d normal = solver.eigenvectors().col(0);
    out.Positions[i] = cloud.Positions[i] - normal * normal.dot(cloud.Positions[i] - centroid);
  }
  return out;
}

ColouredPoints FilterCloud(const ColouredPoints& cloud, const CloudFilterOptions& options)
{
  ColouredPoints out = options.VoxelSize > 0.0 ? VoxelGridFilter(cloud, options.VoxelSize) : cloud;
  if (options.VoxelSize < 0.0)
  {
    throw std::invalid_argument("voxel size must be >= 0 mm (0 skips it), not " + std::to_string(options.VoxelSize));
  }
  if (options.RemoveOutliers)
  {
    out = RemoveStatisticalOutliers(out, options.Outliers);
  }
  if (options.SmoothingNeighbours > 0)
  {
    out = ProjectOntoLocalPlanes(out, options.SmoothingNeighbours);
  }
  return out;
}

std::optional<TimedPose> PoseForFrame(const std::vector<TimedPose>& poses, double frameTime, double tolerance)
{
  if (!std::isfinite(frameTime) || !(tolerance >= 0.0) || !std::isfinite(tolerance))
  {
    throw std::invalid_argument("frame time and tolerance must be finite, tolerance >= 0 (got " +
      std::to_string(frameTime) + ", " + std::to_string(tolerance) + ")");
  }
  const TimedPose* best = nullptr;
  for (const TimedPose& p : poses)
  {
    if (!std::isfinite(p.Time))
    {
      throw std::invalid_argument("a camera pose has a NaN or infinite time stamp");
    }
    if (!best || std::abs(p.Time - frameTime) < std::abs(best->Time - frameTime))
    {
      best = &p;
    }
  }
  if (!best || std::abs(best->Time - frameTime) > tolerance)
  {
    return std::nullopt;
  }
  return *best;
}
} // namespace reconstruction
} // namespace lapnav
