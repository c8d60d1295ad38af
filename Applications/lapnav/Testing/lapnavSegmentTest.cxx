// `lapnav segment` as a user runs it on the sample CT: label-map import and
// export (closed surfaces of the labels' volume, LPS on disk, a scene that
// `lapnav scene info` reads), seeded segmentation of the left kidney, and
// bad input refused with exit 1 (input) or 2 (command line) and a message.
#include "MRMLTestUtilities.h"
#include "lapnavTestRunner.h"

#include "vtkMRMLLabelMapVolumeNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLMarkupsJsonStorageNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLVolumeArchetypeStorageNode.h"

#include <vtkCellArray.h>
#include <vtkIdList.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPolyData.h>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

using lapnavtest::Lapnav;
using lapnavtest::Q;
using lapnavtest::RunResult;

namespace
{
const char* CtFile = "totalseg_ct/example_ct.nii.gz";
const char* LabelFile = "totalseg_ct/example_seg_fast_force_split.nii.gz";

double EnclosedVolume(vtkPolyData* mesh)
{
  double volume = 0.0;
  vtkNew<vtkIdList> ids;
  double a[3], b[3], c[3];
  vtkCellArray* polys = mesh->GetPolys();
  for (polys->InitTraversal(); polys->GetNextCell(ids);)
  {
    mesh->GetPoint(ids->GetId(0), a);
    for (vtkIdType t = 1; t + 1 < ids->GetNumberOfIds(); ++t)
    {
      mesh->GetPoint(ids->GetId(t), b);
      mesh->GetPoint(ids->GetId(t + 1), c);
      volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6.0;
    }
  }
  return volume;
}

// A minimal uncompressed NIfTI-1 file of int16 voxels with `dims` (2 to 4 of them).
void WriteNifti(const std::string& path, const std::vector<int>& dims)
{
  std::array<char, 352> header{};
  auto put32 = [&](int offset, std::int32_t v) { std::memcpy(header.data() + offset, &v, 4); };
  auto put16 = [&](int offset, std::int16_t v) { std::memcpy(header.data() + offset, &v, 2); };
  auto putf = [&](int offset, float v) { std::memcpy(header.data() + offset, &v, 4); };
  put32(0, 348);
  put16(40, static_cast<std::int16_t>(dims.size()));
  long long count = 1;
  for (size_t d = 0; d < dims.size(); ++d)
  {
    put16(42 + 2 * static_cast<int>(d), static_cast<std::int16_t>(dims[d]));
    putf(80 + 4 * static_cast<int>(d), 1.0f);
    count *= dims[d];
  }
  for (size_t d = dims.size(); d < 7; ++d)
    put16(42 + 2 * static_cast<int>(d), 1);
  put16(70, 4);  // NIFTI_TYPE_INT16
  put16(72, 16); // bits per voxel
  putf(76, 1.0f);
  putf(108, 352.0f); // vox_offset
  putf(112, 1.0f);   // scl_slope
  std::memcpy(header.data() + 344, "n+1\0", 4);
  std::ofstream out(path, std::ios::binary);
  out.write(header.data(), header.size());
  const std::vector<std::int16_t> voxels(static_cast<size_t>(count), 40);
  out.write(reinterpret_cast<const char*>(voxels.data()), static_cast<std::streamsize>(voxels.size() * 2));
}

struct SampleGrid
{
  vtkNew<vtkMRMLLabelMapVolumeNode> Labels;
  vtkNew<vtkMRMLScalarVolumeNode> Ct;
  vtkNew<vtkMatrix4x4> IjkToRas;
};

bool ReadSample(SampleGrid& s, const std::string& ct, const std::string& labels)
{
  vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
  storage->SetFileName(labels);
  if (!storage->ReadData(s.Labels))
    return false;
  storage->SetFileName(ct);
  if (!storage->ReadData(s.Ct))
    return false;
  s.Labels->GetIJKToRASMatrix(s.IjkToRas);
  return true;
}

std::array<double, 3> Ras(vtkMatrix4x4* m, double i, double j, double k)
{
  const double ijk[4] = { i, j, k, 1.0 };
  double ras[4];
  m->MultiplyPoint(ijk, ras);
  return { ras[0], ras[1], ras[2] };
}

std::string Comma(const std::array<double, 3>& p)
{
  std::ostringstream s;
  s.precision(10);
  s << p[0] << "," << p[1] << "," << p[2];
  return s.str();
}
} // namespace

TEST(LapnavSegment, LabelMapImportWritesClosedModelsTargetsAndAScene)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, CtFile);
  LAPNAV_REQUIRE_SHARED_DATA(labels, LabelFile);
  mrmltest::TemporaryDirectory dir;
  const std::string out = dir.File("out");
  const RunResult r = Lapnav("segment --labels " + Q(labels) + " --label 2=kidney_right --label 3=kidney_left" +
      " --format stl --merged --out " + Q(out) + " --json", dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const auto doc = nlohmann::json::parse(r.Out);
  ASSERT_EQ(doc["models"].size(), 2u);
  ASSERT_EQ(doc["targets"].size(), 8u); // the right kidney comes first: its poles

  SampleGrid grid;
  ASSERT_TRUE(ReadSample(grid, ct, labels));
  const double voxel = std::abs(grid.IjkToRas->Determinant());
  int dims[3];
  grid.Labels->GetImageData()->GetDimensions(dims);
  for (const auto& [name, value] : { std::pair<std::string, int>{ "kidney_right", 2 }, { "kidney_left", 3 } })
  {
    long long count = 0;
    for (int k = 0; k < dims[2]; ++k)
      for (int j = 0; j < dims[1]; ++j)
        for (int i = 0; i < dims[0]; ++i)
          count += grid.Labels->GetImageData()->GetScalarComponentAsDouble(i, j, k, 0) == value;
    const std::string file = out + "/" + name + ".stl";
    // Slicer's STL header names the file's coordinate system.
    std::ifstream stl(file, std::ios::binary);
    std::string head(80, '\0');
    stl.read(&head[0], 80);
    EXPECT_NE(head.find("SPACE=LPS"), std::string::npos) << head;
    vtkNew<vtkMRMLModelNode> model;
    vtkNew<vtkMRMLModelStorageNode> storage;
    storage->SetFileName(file);
    ASSERT_TRUE(storage->ReadData(model)) << storage->GetErrorMessage();
    const double volume = EnclosedVolume(model->GetPolyData());
    EXPECT_NEAR(volume / (count * voxel), 1.0, 0.02) << name;
    // Read back in RAS, the model lies on its side of the body: the right
    // kidney at +x (R), the left at -x; a lost LPS/RAS flip would swap them.
    double bounds[6];
    model->GetPolyData()->GetBounds(bounds);
    const double centreX = 0.5 * (bounds[0] + bounds[1]);
    const std::array<double, 3> origin = Ras(grid.IjkToRas, 0.5 * (dims[0] - 1), 0.5 * (dims[1] - 1), 0.5 * (dims[2] - 1));
    if (name == "kidney_right")
      EXPECT_GT(centreX, origin[0]);
    else
      EXPECT_LT(centreX, origin[0]);
  }
  EXPECT_TRUE(std::ifstream(out + "/merged.stl").good());
  EXPECT_TRUE(std::ifstream(out + "/kidney_right_vertices.vtp").good());

  vtkNew<vtkMRMLMarkupsFiducialNode> targets;
  vtkNew<vtkMRMLMarkupsJsonStorageNode> markupsStorage;
  markupsStorage->SetFileName(out + "/Targets.mrk.json");
  ASSERT_TRUE(markupsStorage->ReadData(targets)) << markupsStorage->GetErrorMessage();
  EXPECT_EQ(targets->GetNumberOfControlPoints(), 8);
  EXPECT_EQ(targets->GetNthControlPointLabel(0), "upper_pole_1");

  const RunResult info = Lapnav("scene info " + Q(out + "/scene.mrml"), dir);
  ASSERT_EQ(info.ExitCode, 0) << info.Err;
  EXPECT_NE(info.Out.find("kidney_left"), std::string::npos) << info.Out;
  EXPECT_NE(info.Out.find("Targets"), std::string::npos) << info.Out;
}

TEST(LapnavSegment, SeedsInsideTheLeftKidneySegmentIt)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, CtFile);
  LAPNAV_REQUIRE_SHARED_DATA(labels, LabelFile);
  mrmltest::TemporaryDirectory dir;
  SampleGrid grid;
  ASSERT_TRUE(ReadSample(grid, ct, labels));
  // Seeds by rule: split the label's voxels into thirds along S; in each third,
  // the voxel nearest that third's centroid. ROI: the label's box + 10 mm.
  int dims[3];
  grid.Labels->GetImageData()->GetDimensions(dims);
  std::array<double, 3> lo{ { 1e300, 1e300, 1e300 } }, hi{ { -1e300, -1e300, -1e300 } };
  std::vector<std::array<double, 3>> voxels;
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i)
        if (grid.Labels->GetImageData()->GetScalarComponentAsDouble(i, j, k, 0) == 3)
        {
          const auto p = Ras(grid.IjkToRas, i, j, k);
          voxels.push_back(p);
          for (int a = 0; a < 3; ++a)
          {
            lo[a] = std::min(lo[a], p[a]);
            hi[a] = std::max(hi[a], p[a]);
          }
        }
  ASSERT_FALSE(voxels.empty());
  const long long count = static_cast<long long>(voxels.size());
  std::string seedOptions;
  for (int third = 0; third < 3; ++third)
  {
    const double z0 = lo[2] + third * (hi[2] - lo[2]) / 3.0, z1 = lo[2] + (third + 1) * (hi[2] - lo[2]) / 3.0;
    double sum[3] = { 0, 0, 0 };
    int n = 0;
    for (const auto& p : voxels)
      if (p[2] >= z0 && p[2] <= z1)
      {
        for (int a = 0; a < 3; ++a)
          sum[a] += p[a];
        ++n;
      }
    ASSERT_GT(n, 0);
    std::array<double, 3> seed = voxels.front();
    double best = 1e300;
    for (const auto& p : voxels)
    {
      const double d = std::pow(p[0] - sum[0] / n, 2) + std::pow(p[1] - sum[1] / n, 2) + std::pow(p[2] - sum[2] / n, 2);
      if (p[2] >= z0 && p[2] <= z1 && d < best)
      {
        best = d;
        seed = p;
      }
    }
    seedOptions += " --seed " + Comma(seed);
  }
  std::ostringstream roi;
  roi << lo[0] - 10 << "," << hi[0] + 10 << "," << lo[1] - 10 << "," << hi[1] + 10 << "," << lo[2] - 10 << "," << hi[2] + 10;
  const std::string out = dir.File("out");
  const RunResult r = Lapnav("segment --ct " + Q(ct) + seedOptions + " --roi " + roi.str() +
      " --name kidney_left --out " + Q(out) + " --json", dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const auto doc = nlohmann::json::parse(r.Out);
  const double reference = count * std::abs(grid.IjkToRas->Determinant()) / 1000.0;
  const double volume = doc["segment"]["volumeMl"];
  std::printf("left kidney from three seeds: %.1f mL (reference label %.1f mL)\n", volume, reference);
  EXPECT_NEAR(volume / reference, 1.0, 0.15);
  EXPECT_EQ(doc["targets"].size(), 8u);
  EXPECT_TRUE(std::ifstream(out + "/kidney_left.vtp").good());
  const RunResult info = Lapnav("scene info " + Q(out + "/scene.mrml"), dir);
  EXPECT_EQ(info.ExitCode, 0) << info.Err;
}

TEST(LapnavSegment, BadInputIsRefused)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, CtFile);
  LAPNAV_REQUIRE_SHARED_DATA(labels, LabelFile);
  mrmltest::TemporaryDirectory dir;
  SampleGrid grid;
  ASSERT_TRUE(ReadSample(grid, ct, labels));
  // A voxel in air (below -900 HU): the first one in storage order.
  int dims[3];
  grid.Ct->GetImageData()->GetDimensions(dims);
  std::array<double, 3> air{ { 0, 0, 0 } };
  bool found = false;
  for (int k = 0; k < dims[2] && !found; ++k)
    for (int j = 0; j < dims[1] && !found; ++j)
      for (int i = 0; i < dims[0] && !found; ++i)
        if (grid.Ct->GetImageData()->GetScalarComponentAsDouble(i, j, k, 0) < -900)
        {
          air = Ras(grid.IjkToRas, i, j, k);
          found = true;
        }
  ASSERT_TRUE(found);
  mrmltest::WriteFile(dir.File("notes.nii.gz"), "not an image at all\n");
  WriteNifti(dir.File("flat.nii"), { 20, 20 });
  WriteNifti(dir.File("series.nii"), { 10, 10, 10, 3 });
  const std::string out = " --out " + Q(dir.File("out"));

  struct Case
  {
    std::string Args;
    int Exit;
    std::string Phrase;
  };
  const std::vector<Case> cases = {
    { "segment --ct " + Q(ct) + " --seed 1000,1000,1000" + out, 1, "is outside the volume" },
    { "segment --ct " + Q(ct) + " --seed " + Comma(air) + out, 1, "is in air" },
    { "segment --labels " + Q(labels) + " --label 200=nothing" + out, 1, "empty label 200 (nothing)" },
    { "segment --ct " + Q(dir.File("notes.nii.gz")) + " --seed 0,0,0" + out, 1, "notes.nii.gz" },
    { "segment --ct " + Q(dir.File("flat.nii")) + " --seed 0,0,0" + out, 1, "expected a 3D image" },
    { "segment --ct " + Q(dir.File("series.nii")) + " --seed 0,0,0" + out, 1, "found 4 dimensions" },
    { "segment --ct " + Q(ct) + " --seed 1,2" + out, 2, "expects 3 comma-separated numbers" },
    { "segment --ct " + Q(ct) + out, 2, "at least one --seed" },
    { "segment --ct " + Q(ct) + " --seed 0,0,0 --roi 1,2,3" + out, 2, "expects 6 comma-separated numbers" },
    { "segment --ct " + Q(ct) + " --seed 0,0,0 --method magic" + out, 2, "unknown segmentation method 'magic'" },
    { "segment --labels " + Q(labels) + " --label kidney" + out, 2, "expects VALUE=NAME" },
    { "segment --labels " + Q(labels), 2, "--out" },
    { "segment --labels " + Q(labels) + " --names nnunet" + out, 2, "expects totalsegmentator or kits" },
  };
  for (const Case& c : cases)
  {
    const RunResult r = Lapnav(c.Args, dir);
    EXPECT_EQ(r.ExitCode, c.Exit) << c.Args << "\n" << r.Err;
    EXPECT_NE(r.Err.find(c.Phrase), std::string::npos) << c.Args << "\n" << r.Err;
  }
}
