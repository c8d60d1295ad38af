// bench_segmentation: the researcher workstation's four stages on the sample
// CT (../shared/data/totalseg_ct, 122 x 101 x 112 voxels of 3 mm), each beside
// an anchor run in the same process:
//   load     vtkSlicerSegmentationLogic::LoadVolume   vs ITK's ImageFileReader alone
//   segment  random walker, left kidney, 3 clicks     vs ITK's ConnectedThreshold (HU window)
//   surface  flying edges + windowed sinc + normals   vs VTK's discrete marching cubes alone
//   export   model storage node (.stl, LPS header)    vs VTK's vtkSTLWriter
// Prints the median time of each stage, its ratio to the anchor, the Dice of
// both segmentations against TotalSegmentator's label, and the total against
// the goal (3 s on this machine).
#include "vtkSlicerSegmentationLogic.h"

#include "LabelMapSurface.h"
#include "SeededSegmentation.h"
#include "SegmentationComparison.h"

#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"

#include "ItkAnchors.h"

#include <vtkDiscreteMarchingCubes.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPolyData.h>
#include <vtkSTLWriter.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <unistd.h>
#include <vector>

namespace seg = lapnav::segmentation;

namespace
{
double MedianSeconds(int runs, const std::function<void()>& work)
{
  std::vector<double> times;
  for (int r = 0; r < runs; ++r)
  {
    const auto start = std::chrono::steady_clock::now();
    work();
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(times.begin(), times.end());
  return times[times.size() / 2];
}

std::string Data(const std::string& relative)
{
  const std::string path = std::string(LAPNAV_SHARED_DATA_DIR) + "/" + relative;
  return std::ifstream(path).good() ? path : std::string();
}

void Row(const char* stage, double ours, double anchor, const char* anchorName)
{
  std::printf("  %-8s %8.3f s   anchor %8.3f s (%s)   ratio %6.2f\n", stage, ours, anchor, anchorName, ours / anchor);
}
} // namespace

int main()
{
  const std::string ctPath = Data("totalseg_ct/example_ct.nii.gz");
  const std::string labelPath = Data("totalseg_ct/example_seg_fast_force_split.nii.gz");
  if (ctPath.empty() || labelPath.empty())
  {
    std::printf("bench_segmentation: ../shared/data/totalseg_ct is missing; nothing to measure\n");
    return 0;
  }
  const int runs = 5;
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkSlicerSegmentationLogic> logic;
  logic->SetMRMLScene(scene);

  vtkMRMLScalarVolumeNode* ct = nullptr;
  const double load = MedianSeconds(runs, [&] { ct = logic->LoadVolume(ctPath, "CT"); });
  const double loadAnchor = benchanchors::ItkReadSeconds(ctPath, runs);

  vtkMRMLScalarVolumeNode* labels = logic->LoadVolume(labelPath, "labels", true);
  const Eigen::Matrix4d ijkToRas = vtkSlicerSegmentationLogic::GetIJKToRAS(ct->GetGeometry());
  const int label = 3; // kidney_left
  seg::SeededSegmentationOptions options = seg::SegmentationPreset("kidney", false);
  options.ForegroundSeeds = seg::InteriorSeedPoints(labels->GetImageData(), label, ijkToRas, 3, 20.0);
  int extent[6] = { 1 << 30, -1, 1 << 30, -1, 1 << 30, -1 };
  {
    int dims[3];
    labels->GetImageData()->GetDimensions(dims);
    for (int k = 0; k < dims[2]; ++k)
      for (int j = 0; j < dims[1]; ++j)
        for (int i = 0; i < dims[0]; ++i)
          if (labels->GetImageData()->GetScalarComponentAsDouble(i, j, k, 0) == label)
          {
            const int ijk[3] = { i, j, k };
            for (int a = 0; a < 3; ++a)
            {
              extent[2 * a] = std::min(extent[2 * a], ijk[a]);
              extent[2 * a + 1] = std::max(extent[2 * a + 1], ijk[a]);
            }
          }
  }
  options.HasRoi = true;
  options.Roi.Minimum = Eigen::Vector3d::Constant(1e300);
  options.Roi.Maximum = Eigen::Vector3d::Constant(-1e300);
  for (int c = 0; c < 8; ++c)
  {
    const Eigen::Vector3d p = seg::IjkToRas(ijkToRas,
      Eigen::Vector3d(extent[(c & 1) ? 1 : 0], extent[(c & 2) ? 3 : 2], extent[(c & 4) ? 5 : 4]));
    options.Roi.Minimum = options.Roi.Minimum.cwiseMin(p);
    options.Roi.Maximum = options.Roi.Maximum.cwiseMax(p);
  }
  options.Roi.Minimum.array() -= 10.0;
  options.Roi.Maximum.array() += 10.0;

  seg::SeededSegmentationResult segmented;
  const double segment = MedianSeconds(3, [&] { segmented = seg::SegmentFromSeeds(ct->GetImageData(), ijkToRas, options); });
  // Anchor: the HU-window region growing the issue compares against (0 to 50 HU,
  // the same clicks, inside the same ROI).
  std::vector<std::array<long, 3>> seedIndices;
  for (const auto& s : options.ForegroundSeeds)
  {
    const Eigen::Vector3d ijk = seg::RasToIjk(ijkToRas, s);
    seedIndices.push_back({ std::lround(ijk[0]), std::lround(ijk[1]), std::lround(ijk[2]) });
  }
  double segmentAnchor = 0.0;
  std::array<int, 3> grownDims{};
  const std::vector<short> grownVoxels =
    benchanchors::ItkConnectedThreshold(ctPath, seedIndices, 0, 50, segmented.RoiExtent, 3, segmentAnchor, grownDims);
  vtkNew<vtkImageData> grown;
  grown->SetDimensions(grownDims.data());
  grown->AllocateScalars(VTK_SHORT, 1);
  std::copy(grownVoxels.begin(), grownVoxels.end(), static_cast<short*>(grown->GetScalarPointer()));

  vtkSmartPointer<vtkPolyData> surface;
  const double surfaceTime = MedianSeconds(runs, [&] { surface = seg::LabelMapToClosedSurface(segmented.LabelMap, ijkToRas, 1); });
  const double surfaceAnchor = MedianSeconds(runs, [&] {
    vtkNew<vtkDiscreteMarchingCubes> cubes;
    cubes->SetInputData(segmented.LabelMap);
    cubes->SetValue(0, 1);
    cubes->Update();
  });

  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("bench_segmentation_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  vtkNew<vtkMRMLModelNode> model;
  model->SetAndObservePolyData(surface);
  vtkNew<vtkMRMLModelStorageNode> storage;
  storage->SetFileName((dir / "kidney.stl").string());
  const double exportTime = MedianSeconds(runs, [&] {
    if (!storage->WriteData(model))
      std::printf("export failed: %s\n", storage->GetErrorMessage().c_str());
  });
  const double exportAnchor = MedianSeconds(runs, [&] {
    vtkNew<vtkSTLWriter> writer;
    writer->SetInputData(surface);
    writer->SetFileName((dir / "anchor.stl").string().c_str());
    writer->SetFileTypeToBinary();
    writer->Write();
  });
  std::filesystem::remove_all(dir);

  const auto ours = seg::CompareSegmentations(segmented.LabelMap, 1, labels->GetImageData(), label, ijkToRas);
  const auto anchor = seg::CompareSegmentations(grown, 1, labels->GetImageData(), label, ijkToRas);
  std::printf("bench_segmentation: sample CT %s, left kidney, %zu clicks, ROI %lld voxels\n", "122x101x112 @ 3 mm",
    options.ForegroundSeeds.size(), segmented.RoiVoxels);
  std::printf("clicks (RAS mm):");
  for (const auto& s : options.ForegroundSeeds)
    std::printf("  %.2f,%.2f,%.2f", s.x(), s.y(), s.z());
  std::printf("\nROI (RAS mm): %.2f,%.2f,%.2f,%.2f,%.2f,%.2f\n", options.Roi.Minimum.x(), options.Roi.Maximum.x(),
    options.Roi.Minimum.y(), options.Roi.Maximum.y(), options.Roi.Minimum.z(), options.Roi.Maximum.z());
  std::printf("stage times (median of %d; segment of 3), ratio = ours / anchor:\n", runs);
  Row("load", load, loadAnchor, "ITK ImageFileReader");
  Row("segment", segment, segmentAnchor, "ITK ConnectedThreshold 0..50 HU in the ROI");
  Row("surface", surfaceTime, surfaceAnchor, "vtkDiscreteMarchingCubes, no smoothing");
  Row("export", exportTime, exportAnchor, "vtkSTLWriter, binary");
  const double total = load + segment + surfaceTime + exportTime;
  std::printf("  total    %8.3f s   goal 3 s: %s (%.0f %% of it)\n", total, total < 3.0 ? "met" : "NOT met", 100.0 * total / 3.0);
  std::printf("accuracy against TotalSegmentator's kidney_left:\n");
  std::printf("  random walker     Dice %.3f  HD95 %5.1f mm  MSD %5.2f mm  (%d CG iterations)\n", ours.Dice,
    ours.HausdorffDistance95, ours.MeanSurfaceDistance, segmented.Iterations);
  std::printf("  region growing    Dice %.3f  HD95 %5.1f mm  MSD %5.2f mm  (anchor)\n", anchor.Dice,
    anchor.HausdorffDistance95, anchor.MeanSurfaceDistance);
  std::printf("  Dice ratio        %.2f\n", ours.Dice / anchor.Dice);
  std::printf("surface: %lld points, %lld triangles\n", static_cast<long long>(surface->GetNumberOfPoints()),
    static_cast<long long>(surface->GetNumberOfPolys()));
  return 0;
}
