// Seeded segmentation, closed surfaces and comparison metrics against
// synthetic phantoms whose answer is known: an ellipsoidal "organ" of 30 HU in
// 50 HU "muscle" with fat around, plus Gaussian noise, on anisotropic grids.
#include "LabelMapSurface.h"
#include "SeededSegmentation.h"
#include "SegmentationComparison.h"
#include "StudyTargets.h"

#include "RegistrationVtk.h"

#include <gtest/gtest.h>

#include <vtkImageData.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkTriangleFilter.h>

#include <Eigen/Geometry>

#include <cmath>
#include <random>

using namespace lapnav::segmentation;

namespace
{
template <typename F>
void ExpectThrowWith(F&& f, const std::string& phrase)
{
  try
  {
    f();
    ADD_FAILURE() << "no exception; expected one containing '" << phrase << "'";
  }
  catch (const std::exception& e)
  {
    EXPECT_NE(std::string(e.what()).find(phrase), std::string::npos) << e.what();
  }
}

struct Phantom
{
  vtkSmartPointer<vtkImageData> Ct;
  vtkSmartPointer<vtkImageData> Truth;
  Eigen::Matrix4d IjkToRas = Eigen::Matrix4d::Identity();
  Eigen::Vector3d Centre;
  Eigen::Vector3d Radii;
};

// Grid: 64 x 56 x 40 voxels of 1.5 x 1.5 x 3 mm, axes flipped as in an LPS
// NIfTI read into RAS, origin anywhere. Organ: ellipsoid (radii 30, 18, 24 mm)
// at 30 HU; a slab of 55 HU "muscle" touching it; fat (-100 HU) elsewhere.
Phantom MakePhantom(double noiseHu, unsigned seed = 7)
{
  Phantom ph;
  const int dims[3] = { 64, 56, 40 };
  ph.IjkToRas << -1.5, 0, 0, 40, 0, -1.5, 0, 30, 0, 0, 3.0, -500, 0, 0, 0, 1;
  ph.Centre = IjkToRas(ph.IjkToRas, Eigen::Vector3d(31.3, 27.6, 19.2));
  ph.Radii = Eigen::Vector3d(30, 18, 24);
  ph.Ct = vtkSmartPointer<vtkImageData>::New();
  ph.Ct->SetDimensions(dims);
  ph.Ct->AllocateScalars(VTK_SHORT, 1);
  ph.Truth = vtkSmartPointer<vtkImageData>::New();
  ph.Truth->SetDimensions(dims);
  ph.Truth->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, noiseHu);
  auto* ct = static_cast<short*>(ph.Ct->GetScalarPointer());
  auto* truth = static_cast<unsigned char*>(ph.Truth->GetScalarPointer());
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i)
      {
        const Eigen::Vector3d p = IjkToRas(ph.IjkToRas, Eigen::Vector3d(i, j, k));
        const double r = (p - ph.Centre).cwiseQuotient(ph.Radii).norm();
        const bool organ = r <= 1.0;
        const bool muscle = !organ && (p - ph.Centre).x() > 20.0 && std::abs((p - ph.Centre).y()) < 25.0;
        const double hu = organ ? 30.0 : muscle ? 55.0 : -100.0;
        const long long v = (static_cast<long long>(k) * dims[1] + j) * dims[0] + i;
        ct[v] = static_cast<short>(std::lround(hu + noise(random)));
        truth[v] = organ ? 1 : 0;
      }
  return ph;
}
} // namespace

TEST(SeededSegmentation, RandomWalkerFindsThePhantomOrgan)
{
  const Phantom ph = MakePhantom(10.0);
  SeededSegmentationOptions options;
  options.ForegroundSeeds = InteriorSeedPoints(ph.Truth, 1, ph.IjkToRas, 3, 15.0);
  ASSERT_EQ(options.ForegroundSeeds.size(), 3u);
  std::vector<std::string> stages;
  options.Progress = [&](double, const std::string& stage) { stages.push_back(stage); };
  const SeededSegmentationResult r = SegmentFromSeeds(ph.Ct, ph.IjkToRas, options);
  const SegmentationComparison c = CompareSegmentations(r.LabelMap, 1, ph.Truth, 1, ph.IjkToRas);
  std::cout << "random walker: Dice " << c.Dice << ", HD95 " << c.HausdorffDistance95 << " mm, MSD "
            << c.MeanSurfaceDistance << " mm, " << r.Iterations << " CG iterations\n";
  EXPECT_GT(c.Dice, 0.93);
  EXPECT_LT(c.HausdorffDistance95, 3.5);
  // Volume of the ellipsoid: 4/3 pi abc; the walk gives up a little at the weak (25 HU) edge.
  const double ellipsoidMl = 4.0 / 3.0 * M_PI * 30 * 18 * 24 / 1000.0;
  EXPECT_NEAR(r.VolumeMl, ellipsoidMl, 0.12 * ellipsoidMl);
  EXPECT_NEAR(r.VolumeMl, r.VoxelCount * 1.5 * 1.5 * 3.0 / 1000.0, 1e-9);
  ASSERT_FALSE(stages.empty());
  EXPECT_EQ(stages.back(), "done");
}

TEST(SeededSegmentation, LevelSetFindsThePhantomOrgan)
{
  const Phantom ph = MakePhantom(10.0);
  SeededSegmentationOptions options;
  options.Method = SegmentationMethod::FastMarchingLevelSet;
  options.ForegroundSeeds = InteriorSeedPoints(ph.Truth, 1, ph.IjkToRas, 3, 15.0);
  // The contour does not stop at the weak organ-muscle edge by itself: the HU
  // window (organ 30 HU, muscle 55 HU) does.
  options.HuMinimum = 0.0;
  options.HuMaximum = 45.0;
  const SeededSegmentationResult r = SegmentFromSeeds(ph.Ct, ph.IjkToRas, options);
  const SegmentationComparison c = CompareSegmentations(r.LabelMap, 1, ph.Truth, 1, ph.IjkToRas);
  std::cout << "level set: Dice " << c.Dice << ", HD95 " << c.HausdorffDistance95 << " mm, MSD "
            << c.MeanSurfaceDistance << " mm, " << r.Iterations << " iterations\n";
  EXPECT_GT(c.Dice, 0.85);
}

TEST(SeededSegmentation, NeverLeavesTheRoi)
{
  const Phantom ph = MakePhantom(10.0);
  SeededSegmentationOptions options;
  options.ForegroundSeeds = { ph.Centre };
  options.HasRoi = true;
  options.Roi.Minimum = ph.Centre - Eigen::Vector3d(10, 40, 40);
  options.Roi.Maximum = ph.Centre + Eigen::Vector3d(40, 40, 12);
  const SeededSegmentationResult r = SegmentFromSeeds(ph.Ct, ph.IjkToRas, options);
  int dims[3];
  r.LabelMap->GetDimensions(dims);
  const auto* labels = static_cast<unsigned char*>(r.LabelMap->GetScalarPointer());
  long long inside = 0;
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i)
        if (labels[(static_cast<long long>(k) * dims[1] + j) * dims[0] + i])
        {
          const Eigen::Vector3d p = IjkToRas(ph.IjkToRas, Eigen::Vector3d(i, j, k));
          ASSERT_TRUE((p.array() >= options.Roi.Minimum.array()).all() && (p.array() <= options.Roi.Maximum.array()).all())
            << p.transpose();
          ++inside;
        }
  EXPECT_EQ(inside, r.VoxelCount);
  EXPECT_GT(inside, 1000);
}

TEST(SeededSegmentation, BadInputIsRefused)
{
  const Phantom ph = MakePhantom(5.0);
  SeededSegmentationOptions options;
  ExpectThrowWith([&] { SegmentFromSeeds(ph.Ct, ph.IjkToRas, options); }, "at least one foreground seed");
  options.ForegroundSeeds = { ph.Centre + Eigen::Vector3d(0, 0, 400) };
  ExpectThrowWith([&] { SegmentFromSeeds(ph.Ct, ph.IjkToRas, options); }, "is outside the volume");
  // Air: a CT with a -1000 HU corner.
  auto air = vtkSmartPointer<vtkImageData>::New();
  air->DeepCopy(ph.Ct);
  static_cast<short*>(air->GetScalarPointer())[0] = -1000;
  options.ForegroundSeeds = { IjkToRas(ph.IjkToRas, Eigen::Vector3d(0, 0, 0)) };
  ExpectThrowWith([&] { SegmentFromSeeds(air, ph.IjkToRas, options); }, "is in air (-1000 HU)");
  options.ForegroundSeeds = { ph.Centre };
  options.HasRoi = true;
  options.Roi.Minimum = ph.Centre + Eigen::Vector3d(5, 5, 5);
  options.Roi.Maximum = ph.Centre + Eigen::Vector3d(30, 30, 30);
  ExpectThrowWith([&] { SegmentFromSeeds(ph.Ct, ph.IjkToRas, options); }, "is outside the ROI");
  options.Roi.Maximum = ph.Centre - Eigen::Vector3d(30, 30, 30);
  ExpectThrowWith([&] { SegmentFromSeeds(ph.Ct, ph.IjkToRas, options); }, "is empty or not finite");
  options.HasRoi = false;
  options.HuMinimum = 100;
  options.HuMaximum = 50;
  ExpectThrowWith([&] { SegmentFromSeeds(ph.Ct, ph.IjkToRas, options); }, "HU window");
  auto flat = vtkSmartPointer<vtkImageData>::New();
  flat->SetDimensions(64, 56, 1);
  flat->AllocateScalars(VTK_SHORT, 1);
  ExpectThrowWith([&] { SegmentFromSeeds(flat, ph.IjkToRas, SeededSegmentationOptions{}); }, "the image is not 3D (64 x 56 x 1");
  auto vector = vtkSmartPointer<vtkImageData>::New();
  vector->SetDimensions(8, 8, 8);
  vector->AllocateScalars(VTK_FLOAT, 3);
  ExpectThrowWith([&] { SegmentFromSeeds(vector, ph.IjkToRas, SeededSegmentationOptions{}); }, "3 components per voxel");
  ExpectThrowWith([] { SegmentationMethodFromName("grow"); }, "unknown segmentation method 'grow'");
  ExpectThrowWith([] { SegmentationPreset("spleen", false); }, "no segmentation preset for organ 'spleen'");
}

TEST(ClosedSurface, EnclosesTheLabelVolumeAndIsClosed)
{
  const Phantom ph = MakePhantom(0.0);
  const long long voxels = LabelVoxelCounts(ph.Truth).at(1);
  const double voxelVolume = voxels * 1.5 * 1.5 * 3.0;
  for (double smoothing : { 0.0, 0.5, 1.0 })
  {
    ClosedSurfaceOptions options;
    options.SmoothingFactor = smoothing;
    const auto surface = LabelMapToClosedSurface(ph.Truth, ph.IjkToRas, 1, options);
    const double volume = EnclosedVolume(surface);
    std::cout << "smoothing " << smoothing << ": surface " << volume << " mm3, voxels " << voxelVolume << " mm3\n";
    EXPECT_NEAR(volume / voxelVolume, 1.0, 0.02) << "smoothing " << smoothing;
    vtkNew<vtkTriangleFilter> triangles;
    triangles->SetInputData(surface);
    triangles->Update();
    const auto mesh = lapnav::registration::SurfaceFromPolyData(triangles->GetOutput());
    EXPECT_TRUE(CheckMeshTopology(mesh).IsClosedAndOriented()) << "smoothing " << smoothing;
    ASSERT_NE(surface->GetPointData()->GetNormals(), nullptr);
    // In RAS: the centroid is the ellipsoid's centre.
    EXPECT_LT((TumourCentroid(mesh) - ph.Centre).norm(), 0.8);
  }
  // Slicer's rule alone (no volume restoring) shrinks this blob by a third at
  // smoothing 1 (pass band 1e-4, 60 iterations).
  ClosedSurfaceOptions slicer;
  slicer.SmoothingFactor = 1.0;
  slicer.PreserveVolume = false;
  EXPECT_LT(EnclosedVolume(LabelMapToClosedSurface(ph.Truth, ph.IjkToRas, 1, slicer)), 0.8 * voxelVolume);

  ClosedSurfaceOptions decimated;
  decimated.DecimationFactor = 0.5;
  const auto coarse = LabelMapToClosedSurface(ph.Truth, ph.IjkToRas, 1, decimated);
  const auto fine = LabelMapToClosedSurface(ph.Truth, ph.IjkToRas, 1);
  EXPECT_LT(coarse->GetNumberOfPolys(), 0.6 * fine->GetNumberOfPolys());
  EXPECT_NEAR(EnclosedVolume(coarse) / voxelVolume, 1.0, 0.03);
}

TEST(ClosedSurface, ThinTubeKeepsItsVolume)
{
  // A tube two voxels wide (3 mm voxels), the size of a vessel on the sample CT.
  auto labels = vtkSmartPointer<vtkImageData>::New();
  labels->SetDimensions(12, 12, 30);
  labels->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  auto* v = static_cast<unsigned char*>(labels->GetScalarPointer());
  long long count = 0;
  for (int k = 0; k < 30; ++k)
    for (int j = 0; j < 12; ++j)
      for (int i = 0; i < 12; ++i)
      {
        const bool in = k >= 3 && k < 27 && (i == 5 || i == 6) && (j == 5 || j == 6);
        v[(k * 12 + j) * 12 + i] = in ? 4 : 0;
        count += in;
      }
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() *= 3.0;
  const auto surface = LabelMapToClosedSurface(labels, m, 4);
  EXPECT_NEAR(EnclosedVolume(surface) / (count * 27.0), 1.0, 0.02);
  ClosedSurfaceOptions slicer;
  slicer.PreserveVolume = false;
  EXPECT_LT(EnclosedVolume(LabelMapToClosedSurface(labels, m, 4, slicer)), 0.9 * count * 27.0);
}

TEST(ClosedSurface, BadInputIsRefused)
{
  const Phantom ph = MakePhantom(0.0);
  ExpectThrowWith([&] { LabelMapToClosedSurface(ph.Truth, ph.IjkToRas, 7); }, "empty label 7");
  ClosedSurfaceOptions bad;
  bad.SmoothingFactor = 2.0;
  ExpectThrowWith([&] { LabelMapToClosedSurface(ph.Truth, ph.IjkToRas, 1, bad); }, "smoothing factor must be in [0, 1]");
  ExpectThrowWith([&] { LabelMapToClosedSurface(nullptr, ph.IjkToRas, 1); }, "no label map image");
}

TEST(SegmentationComparison, KnownOverlapsAndDistances)
{
  // Two 10^3 boxes on a 1 mm grid, shifted by 2 voxels along I: 800 common voxels, Dice 0.8.
  auto a = vtkSmartPointer<vtkImageData>::New();
  a->SetDimensions(30, 30, 30);
  a->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  auto b = vtkSmartPointer<vtkImageData>::New();
  b->DeepCopy(a);
  auto* pa = static_cast<unsigned char*>(a->GetScalarPointer());
  auto* pb = static_cast<unsigned char*>(b->GetScalarPointer());
  for (int k = 0; k < 30; ++k)
    for (int j = 0; j < 30; ++j)
      for (int i = 0; i < 30; ++i)
      {
        const int v = (k * 30 + j) * 30 + i;
        pa[v] = (i >= 5 && i < 15 && j >= 5 && j < 15 && k >= 5 && k < 15) ? 1 : 0;
        pb[v] = (i >= 7 && i < 17 && j >= 5 && j < 15 && k >= 5 && k < 15) ? 3 : 0;
      }
  const SegmentationComparison c = CompareSegmentations(a, 1, b, 3, Eigen::Matrix4d::Identity());
  EXPECT_EQ(c.TestVoxels, 1000);
  EXPECT_EQ(c.CommonVoxels, 800);
  EXPECT_DOUBLE_EQ(c.Dice, 0.8);
  // The I-faces of each box lie 2 mm from the other's boundary; every other boundary voxel 0 mm.
  EXPECT_DOUBLE_EQ(c.HausdorffDistance95, 2.0);
  EXPECT_GT(c.MeanSurfaceDistance, 0.0);
  EXPECT_LT(c.MeanSurfaceDistance, 2.0);
  const SegmentationComparison same = CompareSegmentations(a, 1, a, 1, Eigen::Matrix4d::Identity());
  EXPECT_DOUBLE_EQ(same.Dice, 1.0);
  EXPECT_DOUBLE_EQ(same.HausdorffDistance95, 0.0);

  // The deepest voxels of a 10^3 box are its 8 central ones at depth 5 mm;
  // the lowest index among them comes first: (9, 9, 9).
  const auto seeds = InteriorSeedPoints(a, 1, Eigen::Matrix4d::Identity(), 2, 3.0);
  ASSERT_EQ(seeds.size(), 2u);
  EXPECT_TRUE(seeds[0].isApprox(Eigen::Vector3d(9, 9, 9)));
  EXPECT_GE((seeds[1] - seeds[0]).norm(), 3.0);
  ExpectThrowWith([&] { CompareSegmentations(a, 2, b, 3, Eigen::Matrix4d::Identity()); }, "empty label 2");
}
