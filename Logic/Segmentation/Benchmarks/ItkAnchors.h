// The ITK anchors of bench_segmentation, in their own translation unit so
// that ITK's bundled Eigen never meets the system Eigen of the rest.
#ifndef LapNavBenchSegmentationItkAnchors_h
#define LapNavBenchSegmentationItkAnchors_h

#include <array>
#include <string>
#include <vector>

namespace benchanchors
{
/// Median seconds of reading `path` with itk::ImageFileReader<short, 3>.
double ItkReadSeconds(const std::string& path, int runs);

/// ITK's ConnectedThresholdImageFilter from IJK seeds within [lower, upper],
/// inside the IJK box `roi` (i0, i1, j0, j1, k0, k1; voxels outside it are set
/// to -1000 HU first): the label (0/1, I fastest) and the median seconds.
std::vector<short> ItkConnectedThreshold(const std::string& path, const std::vector<std::array<long, 3>>& seeds,
  short lower, short upper, const std::array<int, 6>& roi, int runs, double& seconds, std::array<int, 3>& dims);
} // namespace benchanchors

#endif
