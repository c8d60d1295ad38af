// Private to LapNavSegmentation: the region-of-interest problem that both
// seeded methods solve, so that the ITK level set stays in its own
// translation unit (it is the slow one to compile).
#ifndef LapNavSeededSegmentationInternal_h
#define LapNavSeededSegmentationInternal_h

#include "SeededSegmentation.h"

#include <cstdint>
#include <vector>

namespace lapnav::segmentation::internal
{

enum : std::uint8_t
{
  Unknown = 0,
  Foreground = 1,
  Background = 2,
};

struct RoiProblem
{
  std::array<int, 3> Size{ { 0, 0, 0 } }; ///< voxels along I, J, K
  std::array<double, 3> Spacing{ { 1, 1, 1 } };
  std::vector<float> Smoothed;            ///< smoothed HU, I fastest
  std::vector<std::uint8_t> Seeds;        ///< Unknown / Foreground / Background
  long long Index(int i, int j, int k) const
  {
    return (static_cast<long long>(k) * this->Size[1] + j) * this->Size[0] + i;
  }
  long long Count() const { return static_cast<long long>(this->Size[0]) * this->Size[1] * this->Size[2]; }
};

/// The level set's inside (true) per ROI voxel; fills iterations and RMS change.
std::vector<bool> SolveLevelSet(const RoiProblem& problem, const SeededSegmentationOptions& options, int& iterations,
  double& rmsChange);

} // namespace lapnav::segmentation::internal

#endif
