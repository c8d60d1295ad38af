// Synthetic ground truth: the kidney model with a random texture rendered
// off-screen by a known stereo rig, reconstructed and compared with the true
// surface; then registered by ICP back to the model (the end-to-end chain of
// the liver paper: reconstruction, placement in tracker space, filtering,
// point-to-surface ICP).
#include "SyntheticStereo.h"

#include "ClosestPointLocators.h"
#include "IterativeClosestPoint.h"
#include "OffScreenPicture.h"
#include "PointCloudFilters.h"
#include "RegistrationVtk.h"
#include "Statistics.h"
#include "StereoReconstruction.h"

#include <vtkImageData.h>
#include <vtkPolyData.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace rec = lapnav::reconstruction;
namespace reg = lapnav::registration;

namespace
{
std::string KidneyPath()
{
  return std::string(LAPNAV_SHARED_DATA_DIR) + "/sksvtk_kidney/kidney.vtk";
}

class SyntheticStereo : public ::testing::Test
{
protected:
  void SetUp() override
  {
    std::string why;
    if (!lapnav::pictures::OffScreenRenderingAvailable(&why))
    {
      GTEST_SKIP() << why;
    }
    if (!std::filesystem::exists(KidneyPath()))
    {
      GTEST_SKIP() << "shared data missing: " << KidneyPath();
    }
    this->Model = lapnavtest::ReadSurface(KidneyPath());
    // A 720x576 laparoscope, f = 1000 px, 10 mm baseline, the kidney 170 mm away.
    this->Rig = lapnavtest::MakeRig(720, 576, 1000.0, 10.0);
    this->ModelToLeft = lapnavtest::PoseInFront(this->Model, 170.0, 20.0);
    this->Textured = lapnavtest::WithPlanarTextureCoordinates(this->Model, 40.0, this->ModelToLeft);
    this->Texture = lapnavtest::MakeNoiseTexture(512, 7);
  }

  vtkSmartPointer<vtkPolyData> Model;
  vtkSmartPointer<vtkPolyData> Textured;
  vtkSmartPointer<vtkImageData> Texture;
  lapnav::calibration::StereoCalibration Rig;
  Eigen::Matrix4d ModelToLeft = Eigen::Matrix4d::Identity();
};

double RotationDegrees(const Eigen::Matrix3d& r)
{
  return std::acos(std::min(1.0, std::max(-1.0, 0.5 * (r.trace() - 1.0)))) * 180.0 / M_PI;
}
} // namespace

TEST_F(SyntheticStereo, ReconstructionMatchesTheTrueSurface)
{
  const lapnavtest::StereoViews views = lapnavtest::RenderStereo(this->Textured, this->Texture, this->ModelToLeft,
    this->Rig);
  if (const char* folder = std::getenv("LAPNAV_TEST_PICTURES"))
  {
    rec::WriteImage(views.Left, std::string(folder) + "/synthetic_left.png");
    rec::WriteImage(views.Right, std::string(folder) + "/synthetic_right.png");
    rec::WriteImage(views.LeftMask, std::string(folder) + "/synthetic_mask.png");
  }
  const reg::Surface truth = reg::SurfaceFromPolyData(this->Model);
  const reg::TriangleLocator locator(truth.points, truth.triangles);
  const Eigen::Matrix4d leftToModel = this->ModelToLeft.inverse();
  for (rec::TriangulationMethod method : { rec::TriangulationMethod::Midpoint, rec::TriangulationMethod::OpenCV })
  {
    rec::ReconstructionOptions options;
    options.Triangulation = method;
    options.Disparity.NumDisparities = 96;
    options.MinimumDepth = 100.0;
    options.MaximumDepth = 250.0;
    const rec::StereoPatch patch = rec::ReconstructStereoPair(this->Rig, views.Left, views.Right, views.LeftMask,
      options);
    std::vector<double> errors;
    for (const Eigen::Vector3d& p : patch.PointsInCamera)
    {
      errors.push_back(std::sqrt(locator.Closest(reg::TransformPoint(leftToModel, p)).squaredDistance));
    }
    ASSERT_GT(errors.size(), 1000u);
    const double median = lapnav::metrics::Median(errors);
    const double p90 = lapnav::metrics::Percentile(errors, 90.0);
    const double coverage = static_cast<double>(patch.PointsInCamera.size()) / patch.MaskPixels;
    const double expected = rec::ExpectedDepthError(170.0, 1000.0, 10.0, 0.25);
    std::printf("[ synthetic ] %s: %zu points, coverage %.1f %% of %d organ pixels, surface error median %.3f mm, "
                "90th percentile %.3f mm (expected depth error at 170 mm for 0.25 px: %.3f mm)\n",
      method == rec::TriangulationMethod::Midpoint ? "midpoint" : "OpenCV Q", patch.PointsInCamera.size(),
      100.0 * coverage, patch.MaskPixels, median, p90, expected);
    EXPECT_LT(median, 0.5);
    EXPECT_GT(coverage, 0.8);
  }
  std::printf("[ synthetic ] expected depth error (mm) for this rig (f 1000 px, b 10 mm), disparity error 0.5 px:");
  for (double z : { 50.0, 100.0, 150.0, 200.0 })
  {
    std::printf(" %g mm: %.2f;", z, rec::ExpectedDepthError(z, 1000.0, 10.0, 0.5));
  }
  std::printf("\n");
}

TEST_F(SyntheticStereo, VoxelGridFirstIsAsAccurateAsOutlierRemovalFirst)
{
  // The default filter order (voxel grid, then outlier removal on the voxel
  // means, neighbours by the grid search) against the expensive one (outlier
  // removal on every point by the k-d tree, then the voxel grid): the same
  // median and 90th-percentile error against the true surface (0.02 mm) and
  // no less coverage (3 points), as Documentation/Reconstruction.md states.
  const lapnavtest::StereoViews views = lapnavtest::RenderStereo(this->Textured, this->Texture, this->ModelToLeft,
    this->Rig);
  rec::ReconstructionOptions options;
  options.Disparity.NumDisparities = 96;
  options.MinimumDepth = 100.0;
  options.MaximumDepth = 250.0;
  const rec::ColouredPoints patch =
    rec::ToCloud(rec::ReconstructStereoPair(this->Rig, views.Left, views.Right, views.LeftMask, options));
  rec::CloudFilterOptions filter;
  filter.VoxelSize = 1.0;
  const rec::ColouredPoints fast = rec::FilterCloud(patch, filter);
  rec::OutlierOptions tree;
  tree.Search = rec::NeighbourSearch::KdTree;
  const rec::ColouredPoints slow =
    rec::VoxelGridFilter(rec::RemoveStatisticalOutliers(patch, tree), filter.VoxelSize);
  const double voxels = static_cast<double>(rec::VoxelGridFilter(patch, filter.VoxelSize).Positions.size());

  const reg::Surface truth = reg::SurfaceFromPolyData(this->Model);
  const reg::TriangleLocator locator(truth.points, truth.triangles);
  const Eigen::Matrix4d leftToModel = this->ModelToLeft.inverse();
  const auto errors = [&](const rec::ColouredPoints& cloud) {
    std::vector<double> e;
    for (const Eigen::Vector3d& p : cloud.Positions)
    {
      e.push_back(std::sqrt(locator.Closest(reg::TransformPoint(leftToModel, p)).squaredDistance));
    }
    return e;
  };
  const std::vector<double> fastErrors = errors(fast);
  const std::vector<double> slowErrors = errors(slow);
  const double fastMedian = lapnav::metrics::Median(fastErrors);
  const double slowMedian = lapnav::metrics::Median(slowErrors);
  const double fastCoverage = static_cast<double>(fast.Positions.size()) / voxels;
  const double slowCoverage = static_cast<double>(slow.Positions.size()) / voxels;
  std::printf("[ filter order ] %zu patch points in %.0f voxels; voxel grid first: %zu points, median %.3f mm, "
              "90th percentile %.3f mm, coverage %.1f %%; outliers first: %zu points, median %.3f mm, 90th "
              "percentile %.3f mm, coverage %.1f %%\n",
    patch.Positions.size(), voxels, fast.Positions.size(), fastMedian, lapnav::metrics::Percentile(fastErrors, 90.0),
    100.0 * fastCoverage, slow.Positions.size(), slowMedian, lapnav::metrics::Percentile(slowErrors, 90.0),
    100.0 * slowCoverage);
  EXPECT_LT(fastMedian, 0.5);
  EXPECT_NEAR(fastMedian, slowMedian, 0.02);
  EXPECT_NEAR(lapnav::metrics::Percentile(fastErrors, 90.0), lapnav::metrics::Percentile(slowErrors, 90.0), 0.02);
  // Coverage: no worse (it is better: on every pixel's point, k = 16 nearest
  // neighbours are all within a pixel or two, so the patch's borders and
  // sparse strips stand out and are cut; their voxel means do not).
  EXPECT_GT(fastCoverage, slowCoverage - 0.03);
}

TEST_F(SyntheticStereo, KidneyPoseRecoveredByIcpWithin1mmAnd1Degree)
{
  const lapnavtest::StereoViews views = lapnavtest::RenderStereo(this->Textured, this->Texture, this->ModelToLeft,
    this->Rig);
  rec::ReconstructionOptions options;
  options.Disparity.NumDisparities = 96;
  options.MinimumDepth = 100.0;
  options.MaximumDepth = 250.0;
  const rec::StereoPatch patch = rec::ReconstructStereoPair(this->Rig, views.Left, views.Right, views.LeftMask,
    options);
  // The scope is tracked: a known camera pose in tracker space.
  Eigen::Matrix4d cameraToTracker = Eigen::Matrix4d::Identity();
  cameraToTracker.topLeftCorner<3, 3>() =
    Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1.0, 0.3).normalized()).toRotationMatrix();
  cameraToTracker.topRightCorner<3, 1>() = Eigen::Vector3d(-40.0, 220.0, -1300.0);
  const rec::ColouredPoints placed = rec::TransformCloud(rec::ToCloud(patch), cameraToTracker);
  rec::CloudFilterOptions filter;
  filter.VoxelSize = 1.0;
  const rec::ColouredPoints cloud = rec::FilterCloud(placed, filter);
  ASSERT_GT(cloud.Positions.size(), 1000u);

  // Truth: tracker -> model. Start ICP 5 mm and 5 degrees (about the kidney's
  // centre) away, as a manual initialisation would.
  const Eigen::Matrix4d trackerToModel = this->ModelToLeft.inverse() * cameraToTracker.inverse();
  double bounds[6];
  this->Model->GetBounds(bounds);
  const Eigen::Vector3d centre(0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]),
    0.5 * (bounds[4] + bounds[5]));
  Eigen::Matrix4d perturbation = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d turn =
    Eigen::AngleAxisd(5.0 * M_PI / 180.0, Eigen::Vector3d(1.0, -1.0, 0.5).normalized()).toRotationMatrix();
  perturbation.topLeftCorner<3, 3>() = turn;
  perturbation.topRightCorner<3, 1>() = centre - turn * centre + Eigen::Vector3d(3.0, -3.0, 2.65);
  reg::IcpOptions icp;
  icp.method = reg::IcpMethod::PointToSurface;
  icp.initialTransform = perturbation * trackerToModel;
  icp.maximumIterations = 200;
  {
    const reg::Surface truthSurface = reg::SurfaceFromPolyData(this->Model);
    const reg::TriangleLocator locator(truthSurface.points, truthSurface.triangles);
    std::vector<double> atTruth;
    for (const Eigen::Vector3d& p : cloud.Positions)
    {
      atTruth.push_back(std::sqrt(locator.Closest(reg::TransformPoint(trackerToModel, p)).squaredDistance));
    }
    std::printf("[ end to end ] at the true pose: median %.3f mm, RMS %.3f mm\n", lapnav::metrics::Median(atTruth),
      lapnav::metrics::RootMeanSquare(atTruth));
  }
  const reg::IcpResult result = reg::RegisterIcp(cloud.Positions, reg::SurfaceFromPolyData(this->Model), icp);

  const Eigen::Matrix4d error = result.transform * trackerToModel.inverse();
  const double translation = (reg::TransformPoint(error, centre) - centre).norm();
  const double rotation = RotationDegrees(error.topLeftCorner<3, 3>());
  std::printf("[ end to end ] %zu filtered points, ICP %s after %d iterations, RMS %.3f mm; pose error %.3f mm at the "
              "kidney centre, %.3f degrees\n",
    cloud.Positions.size(), reg::ToString(result.stopReason).c_str(), result.iterations, result.rms, translation,
    rotation);
  EXPECT_LT(translation, 1.0);
  EXPECT_LT(rotation, 1.0);
}
