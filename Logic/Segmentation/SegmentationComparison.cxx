#include "SegmentationComparison.h"

#include "ClosestPointLocators.h"
#include "Statistics.h"

#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkPointData.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lapnav::segmentation
{
using lapnav::registration::Points;
using lapnav::registration::PointLocator;

namespace
{
struct Mask
{
  int Dims[3] = { 0, 0, 0 };
  std::vector<bool> In;
  bool At(int i, int j, int k) const
  {
    if (i < 0 || j < 0 || k < 0 || i >= this->Dims[0] || j >= this->Dims[1] || k >= this->Dims[2])
      return false;
    return this->In[(static_cast<long long>(k) * this->Dims[1] + j) * this->Dims[0] + i];
  }
};

Mask MakeMask(vtkImageData* image, int label, const char* what)
{
  if (!image || !image->GetPointData() || !image->GetPointData()->GetScalars())
    throw std::invalid_argument(std::string(what) + ": no image");
  Mask m;
  image->GetDimensions(m.Dims);
  vtkDataArray* scalars = image->GetPointData()->GetScalars();
  const vtkIdType n = scalars->GetNumberOfTuples();
  m.In.resize(n);
  long long count = 0;
  for (vtkIdType v = 0; v < n; ++v)
  {
    m.In[v] = scalars->GetComponent(v, 0) == label;
    count += m.In[v];
  }
  if (count == 0)
    throw std::invalid_argument(std::string(what) + ": empty label " + std::to_string(label));
  return m;
}

Eigen::Vector3d Ras(const Eigen::Matrix4d& m, int i, int j, int k)
{
  return m.topLeftCorner<3, 3>() * Eigen::Vector3d(i, j, k) + m.topRightCorner<3, 1>();
}

const int Offsets[6][3] = { { -1, 0, 0 }, { 1, 0, 0 }, { 0, -1, 0 }, { 0, 1, 0 }, { 0, 0, -1 }, { 0, 0, 1 } };

// Centres of the label's voxels with a 6-neighbour outside it (inside = true),
// or of the outside voxels with a 6-neighbour inside it (inside = false).
Points BoundaryVoxels(const Mask& m, const Eigen::Matrix4d& ijkToRas, bool inside)
{
  Points points;
  for (int k = -1; k <= m.Dims[2]; ++k)
    for (int j = -1; j <= m.Dims[1]; ++j)
      for (int i = -1; i <= m.Dims[0]; ++i)
      {
        if (m.At(i, j, k) != inside)
          continue;
        for (const auto& o : Offsets)
          if (m.At(i + o[0], j + o[1], k + o[2]) != inside)
          {
            points.push_back(Ras(ijkToRas, i, j, k));
            break;
          }
      }
  return points;
}

std::vector<double> Distances(const Points& from, const Points& to)
{
  PointLocator locator(to);
  std::vector<double> d;
  d.reserve(from.size());
  for (const auto& p : from)
    d.push_back(std::sqrt(locator.Nearest(p).squaredDistance));
  return d;
}
} // namespace

SegmentationComparison CompareSegmentations(vtkImageData* test, int testLabel, vtkImageData* reference,
  int referenceLabel, const Eigen::Matrix4d& ijkToRas)
{
  const Mask a = MakeMask(test, testLabel, "CompareSegmentations (test)");
  const Mask b = MakeMask(reference, referenceLabel, "CompareSegmentations (reference)");
  if (a.Dims[0] != b.Dims[0] || a.Dims[1] != b.Dims[1] || a.Dims[2] != b.Dims[2])
  {
    throw std::invalid_argument("CompareSegmentations: the grids differ (" + std::to_string(a.Dims[0]) + "x" +
      std::to_string(a.Dims[1]) + "x" + std::to_string(a.Dims[2]) + " vs " + std::to_string(b.Dims[0]) + "x" +
      std::to_string(b.Dims[1]) + "x" + std::to_string(b.Dims[2]) + ")");
  }
  SegmentationComparison c;
  for (size_t v = 0; v < a.In.size(); ++v)
  {
    c.TestVoxels += a.In[v];
    c.ReferenceVoxels += b.In[v];
    c.CommonVoxels += a.In[v] && b.In[v];
  }
  c.Dice = 2.0 * c.CommonVoxels / static_cast<double>(c.TestVoxels + c.ReferenceVoxels);
  const Points boundaryA = BoundaryVoxels(a, ijkToRas, true);
  const Points boundaryB = BoundaryVoxels(b, ijkToRas, true);
  const std::vector<double> ab = Distances(boundaryA, boundaryB);
  const std::vector<double> ba = Distances(boundaryB, boundaryA);
  c.HausdorffDistance95 = std::max(lapnav::metrics::Percentile(ab, 95.0), lapnav::metrics::Percentile(ba, 95.0));
  std::vector<double> all = ab;
  all.insert(all.end(), ba.begin(), ba.end());
  c.MeanSurfaceDistance = lapnav::metrics::Mean(all);
  return c;
}

std::vector<Eigen::Vector3d> InteriorSeedPoints(vtkImageData* labelMap, int label, const Eigen::Matrix4d& ijkToRas,
  int count, double minimumSeparation)
{
  const Mask m = MakeMask(labelMap, label, "InteriorSeedPoints");
  const Points outside = BoundaryVoxels(m, ijkToRas, false);
  PointLocator locator(outside);
  struct Candidate
  {
    long long Index;
    double Depth;
    Eigen::Vector3d Position;
  };
  std::vector<Candidate> candidates;
  for (int k = 0; k < m.Dims[2]; ++k)
    for (int j = 0; j < m.Dims[1]; ++j)
      for (int i = 0; i < m.Dims[0]; ++i)
        if (m.At(i, j, k))
        {
          const Eigen::Vector3d p = Ras(ijkToRas, i, j, k);
          candidates.push_back({ (static_cast<long long>(k) * m.Dims[1] + j) * m.Dims[0] + i,
            std::sqrt(locator.Nearest(p).squaredDistance), p });
        }
  std::stable_sort(candidates.begin(), candidates.end(),
    [](const Candidate& x, const Candidate& y) { return x.Depth > y.Depth; });
  std::vector<Eigen::Vector3d> seeds;
  for (const auto& c : candidates)
  {
    if (static_cast<int>(seeds.size()) >= count)
      break;
    bool farEnough = true;
    for (const auto& s : seeds)
      farEnough = farEnough && (s - c.Position).norm() >= minimumSeparation;
    if (farEnough)
      seeds.push_back(c.Position);
  }
  return seeds;
}

} // namespace lapnav::segmentation
