// The Segmentation module logic on the real sample CT (TotalSegmentator's
// low-dose, non-contrast abdominal CT, 3 mm): each kidney from three seed
// clicks chosen by rule and a ROI box, against TotalSegmentator's label;
// the label map imported and every segment exported as a closed surface.
#include "MRMLTestUtilities.h"

#include "vtkSlicerSegmentationLogic.h"

#include "RegistrationVtk.h"
#include "SegmentationComparison.h"

#include "vtkMRMLImageGeometry.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLSegmentationNode.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPolyData.h>
#include <vtkTriangleFilter.h>

#include <gtest/gtest.h>

#include <cstdio>

namespace seg = lapnav::segmentation;

namespace
{
struct Sample
{
  vtkNew<vtkMRMLScene> Scene;
  vtkNew<vtkSlicerSegmentationLogic> Logic;
  vtkMRMLScalarVolumeNode* Ct = nullptr;
  vtkMRMLScalarVolumeNode* Labels = nullptr;
  Eigen::Matrix4d IjkToRas = Eigen::Matrix4d::Identity();
};

void Load(Sample& s, const std::string& ct, const std::string& labels)
{
  s.Logic->SetMRMLScene(s.Scene);
  s.Ct = s.Logic->LoadVolume(ct, "CT");
  s.Labels = s.Logic->LoadVolume(labels, "labels", true);
  ASSERT_TRUE(s.Ct->GetGeometry() == s.Labels->GetGeometry()) << "the label map is not on the CT's grid";
  s.IjkToRas = vtkSlicerSegmentationLogic::GetIJKToRAS(s.Ct->GetGeometry());
}

// The rule of the issue: the label's bounding box (voxel centres) grown by `margin` mm.
seg::RasBox LabelBox(vtkImageData* labels, int label, const Eigen::Matrix4d& ijkToRas, double margin)
{
  int dims[3];
  labels->GetDimensions(dims);
  seg::RasBox box;
  box.Minimum = Eigen::Vector3d::Constant(1e300);
  box.Maximum = Eigen::Vector3d::Constant(-1e300);
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i)
        if (labels->GetScalarComponentAsDouble(i, j, k, 0) == label)
        {
          const Eigen::Vector3d p = seg::IjkToRas(ijkToRas, Eigen::Vector3d(i, j, k));
          box.Minimum = box.Minimum.cwiseMin(p);
          box.Maximum = box.Maximum.cwiseMax(p);
        }
  box.Minimum.array() -= margin;
  box.Maximum.array() += margin;
  return box;
}

struct OrganCase
{
  const char* Name;
  int Label;
  seg::SegmentationMethod Method;
  double MinimumDice; ///< the issue's 0.85 for the random walker; NaN: reported only (the liver)
};
} // namespace

class KidneyFromSeeds : public ::testing::TestWithParam<OrganCase>
{
};

TEST_P(KidneyFromSeeds, ReachesTheReferenceLabel)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, "totalseg_ct/example_ct.nii.gz");
  LAPNAV_REQUIRE_SHARED_DATA(labels, "totalseg_ct/example_seg_fast_force_split.nii.gz");
  const OrganCase c = GetParam();
  Sample s;
  Load(s, ct, labels);
  vtkImageData* reference = s.Labels->GetImageData();

  const bool liver = std::string(c.Name) == "liver";
  seg::SeededSegmentationOptions options = seg::SegmentationPreset(liver ? "liver" : "kidney", false);
  options.Method = c.Method;
  // Seed clicks by rule: the three voxels deepest inside the label, 20 mm apart.
  options.ForegroundSeeds = seg::InteriorSeedPoints(reference, c.Label, s.IjkToRas, 3, 20.0);
  ASSERT_EQ(options.ForegroundSeeds.size(), 3u);
  options.HasRoi = true;
  options.Roi = LabelBox(reference, c.Label, s.IjkToRas, 10.0);

  int events = 0;
  vtkNew<vtkCallbackCommand> counter;
  counter->SetClientData(&events);
  counter->SetCallback([](vtkObject*, unsigned long, void* data, void*) { ++*static_cast<int*>(data); });
  s.Logic->AddObserver(vtkCommand::ProgressEvent, counter);

  const auto result = s.Logic->SegmentFromSeeds(s.Ct, options, c.Name);
  ASSERT_NE(result.Segmentation, nullptr);
  EXPECT_GT(events, 2);
  const seg::SegmentationComparison m =
    seg::CompareSegmentations(result.Segmentation->GetLabelMap(), 1, reference, c.Label, s.IjkToRas);
  std::printf("%-13s %-13s Dice %.3f  HD95 %5.1f mm  MSD %4.2f mm  volume %.1f mL (reference %.1f mL), %d iterations\n",
    c.Name, seg::SegmentationMethodName(c.Method), m.Dice, m.HausdorffDistance95, m.MeanSurfaceDistance,
    result.Algorithm.VolumeMl, m.ReferenceVoxels * seg::VoxelVolume(s.IjkToRas) / 1000.0, result.Algorithm.Iterations);
  if (!std::isnan(c.MinimumDice))
  {
    EXPECT_GE(m.Dice, c.MinimumDice);
  }
  EXPECT_NEAR(result.Algorithm.VolumeMl, result.Algorithm.VoxelCount * seg::VoxelVolume(s.IjkToRas) / 1000.0, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(SampleCt, KidneyFromSeeds,
  ::testing::Values(OrganCase{ "kidney_right", 2, seg::SegmentationMethod::RandomWalker, 0.85 },
    OrganCase{ "kidney_left", 3, seg::SegmentationMethod::RandomWalker, 0.85 },
    // The thesis's method: offered, but below the bar on this low-dose CT.
    OrganCase{ "kidney_right", 2, seg::SegmentationMethod::FastMarchingLevelSet, 0.80 },
    OrganCase{ "kidney_left", 3, seg::SegmentationMethod::FastMarchingLevelSet, 0.80 },
    OrganCase{ "liver", 5, seg::SegmentationMethod::RandomWalker, std::nan("") }),
  [](const ::testing::TestParamInfo<OrganCase>& info) {
    return std::string(info.param.Name) + "_" +
      (info.param.Method == seg::SegmentationMethod::RandomWalker ? "RandomWalker" : "LevelSet");
  });

TEST(SegmentationLogic, ImportedLabelsExportAsClosedSurfacesOfTheirVolume)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, "totalseg_ct/example_ct.nii.gz");
  LAPNAV_REQUIRE_SHARED_DATA(labels, "totalseg_ct/example_seg_fast_force_split.nii.gz");
  Sample s;
  Load(s, ct, labels);
  vtkMRMLSegmentationNode* segmentation =
    s.Logic->ImportLabelMap(s.Labels, vtkSlicerSegmentationLogic::TotalSegmentatorNames(), "TotalSegmentator");
  ASSERT_GE(segmentation->GetNumberOfSegments(), 5);
  EXPECT_FALSE(segmentation->GetSegmentIdBySegmentName("kidney_left").empty());
  const auto models = s.Logic->ExportSegmentsToModels(segmentation, seg::ClosedSurfaceOptions{});
  ASSERT_EQ(static_cast<int>(models.size()), segmentation->GetNumberOfSegments());
  const double voxel = seg::VoxelVolume(s.IjkToRas);
  for (vtkMRMLModelNode* model : models)
  {
    const std::string id = model->GetAttribute("Segmentation.SegmentID");
    const double labelVolume = segmentation->GetSegmentVoxelCount(id) * voxel;
    vtkNew<vtkTriangleFilter> triangles;
    triangles->SetInputData(model->GetPolyData());
    triangles->Update();
    const auto mesh = lapnav::registration::SurfaceFromPolyData(triangles->GetOutput());
    const seg::MeshTopology topology = seg::CheckMeshTopology(mesh);
    const double volume = seg::SignedVolume(mesh);
    std::printf("%-28s %7lld voxels  label %9.1f mm3  surface %9.1f mm3  %+6.2f %%  boundary edges %lld\n",
      model->GetName(), static_cast<long long>(segmentation->GetSegmentVoxelCount(id)), labelVolume, volume,
      100.0 * (volume - labelVolume) / labelVolume, topology.BoundaryEdges);
    EXPECT_TRUE(topology.IsClosedAndOriented()) << model->GetName();
    EXPECT_NEAR(volume / labelVolume, 1.0, 0.02) << model->GetName();
  }

  // Targets on the left kidney's model and its vertices as the moving cloud.
  vtkMRMLModelNode* kidney = nullptr;
  for (vtkMRMLModelNode* m : models)
    if (std::string(m->GetName()) == "kidney_left")
      kidney = m;
  ASSERT_NE(kidney, nullptr);
  vtkMRMLMarkupsFiducialNode* targets = s.Logic->CreateStudyTargets(kidney, nullptr, seg::PoleTargetOptions{}, "Targets");
  ASSERT_EQ(targets->GetNumberOfControlPoints(), 8);
  const auto kidneyMesh = lapnav::registration::SurfaceFromPolyData(kidney->GetPolyData());
  for (int n = 0; n < 8; ++n)
  {
    double p[3];
    targets->GetNthControlPointPosition(n, p);
    EXPECT_GT(std::abs(seg::WindingNumber(kidneyMesh, Eigen::Vector3d(p[0], p[1], p[2]))), 0.5);
  }
  vtkMRMLPointCloudNode* cloud = s.Logic->CreatePointCloudFromModel(kidney, "kidney vertices");
  EXPECT_EQ(cloud->GetNumberOfPoints(), kidney->GetNumberOfPoints());
  EXPECT_STREQ(cloud->GetNodeReferenceID("sourceModel"), kidney->GetID());
}

TEST(SegmentationLogic, BadInputIsRefused)
{
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkSlicerSegmentationLogic> logic;
  EXPECT_THROW(logic->LoadVolume("x.nii", "x"), std::invalid_argument);
  logic->SetMRMLScene(scene);
  mrmltest::WriteFile(dir.File("text.nii.gz"), "this is not an image\n");
  try
  {
    logic->LoadVolume(dir.File("text.nii.gz"), "x");
    ADD_FAILURE() << "a text file read as a volume";
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("text.nii.gz"), std::string::npos) << e.what();
  }
  EXPECT_THROW(logic->ExportSegmentsToModels(nullptr, {}), std::invalid_argument);
  EXPECT_THROW(logic->CreatePointCloudFromModel(nullptr, "x"), std::invalid_argument);
}
