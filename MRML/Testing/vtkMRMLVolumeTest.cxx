// Scalar and label map volumes: Slicer's geometry (IJKToRAS), `.mrml`
// attributes, ITK file formats in both directions (LPS on disk, RAS in
// memory), DICOM series, the real TotalSegmentator CT, transform hardening
// and the refusal of broken files.
#include "MRMLTestUtilities.h"

#include "vtkMRMLImageIOHelpers.h"
#include "vtkMRMLLabelMapVolumeNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLVolumeArchetypeStorageNode.h"

#include <vtkCallbackCommand.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkThinPlateSplineTransform.h>
#include <vtkTransform.h>

#include <itkGDCMImageIO.h>
#include <itkImage.h>
#include <itkImageFileReader.h>
#include <itkImageFileWriter.h>
#include <itkImageSeriesWriter.h>
#include <itkMetaDataObject.h>
#include <itkNumericSeriesFileNames.h>

#include <zlib.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <sstream>
#include <vector>

namespace
{
// A grid that is neither axis aligned nor isotropic, with float-exact numbers
// so that NIfTI (single precision on disk) can hold the origin exactly.
vtkMRMLImageGeometry ObliqueGeometry()
{
  vtkNew<vtkTransform> rotation;
  rotation->RotateWXYZ(30, 1, 2, 3);
  double dirs[3][3];
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      dirs[r][c] = rotation->GetMatrix()->GetElement(r, c);
    }
  }
  vtkMRMLImageGeometry g;
  g.SetIJKToRASDirections(dirs);
  const double spacing[3] = { 0.75, 1.25, 2.5 };
  const double origin[3] = { -120.5, 35.25, 10.125 };
  g.SetSpacing(spacing);
  g.SetOrigin(origin);
  return g;
}

// Distinct values, with the type's extremes at two corners.
vtkSmartPointer<vtkImageData> MakeImage(int type, int nx = 7, int ny = 5, int nz = 4)
{
  vtkSmartPointer<vtkImageData> image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(nx, ny, nz);
  image->AllocateScalars(type, 1);
  vtkDataArray* a = image->GetPointData()->GetScalars();
  bool isFloat = type == VTK_FLOAT || type == VTK_DOUBLE;
  for (vtkIdType i = 0; i < a->GetNumberOfTuples(); ++i)
  {
    double v = isFloat ? i * 0.375 - 50.25 : static_cast<double>((i * 37 + 11) % 120);
    if (a->GetDataTypeMin() < 0 && !isFloat)
    {
      v -= 60;
    }
    a->SetTuple1(i, v);
  }
  a->SetTuple1(0, type == VTK_FLOAT ? -3.0e38 : a->GetDataTypeMin() > -1e300 ? a->GetDataTypeMin() : -1e300);
  a->SetTuple1(a->GetNumberOfTuples() - 1, type == VTK_FLOAT ? 3.0e38 : a->GetDataTypeMax() < 1e300 ? a->GetDataTypeMax() : 1e300);
  return image;
}

vtkSmartPointer<vtkMRMLScalarVolumeNode> MakeVolume(int type, const vtkMRMLImageGeometry& g = ObliqueGeometry())
{
  vtkSmartPointer<vtkMRMLScalarVolumeNode> v = vtkSmartPointer<vtkMRMLScalarVolumeNode>::New();
  v->SetAndObserveImageData(MakeImage(type));
  v->SetGeometry(g);
  return v;
}

void ExpectSameMatrix(vtkMatrix4x4* a, vtkMatrix4x4* b, double tolerance)
{
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      EXPECT_NEAR(a->GetElement(i, j), b->GetElement(i, j), tolerance) << "element " << i << "," << j;
    }
  }
}

void ExpectSameGeometry(const vtkMRMLImageGeometry& a, const vtkMRMLImageGeometry& b, double tolerance)
{
  vtkNew<vtkMatrix4x4> ma, mb;
  a.GetIJKToRASMatrix(ma);
  b.GetIJKToRASMatrix(mb);
  ExpectSameMatrix(ma, mb, tolerance);
}

void ExpectSameVoxels(vtkImageData* a, vtkImageData* b)
{
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  int da[3], db[3];
  a->GetDimensions(da);
  b->GetDimensions(db);
  ASSERT_EQ(da[0], db[0]);
  ASSERT_EQ(da[1], db[1]);
  ASSERT_EQ(da[2], db[2]);
  EXPECT_EQ(a->GetScalarType(), b->GetScalarType());
  vtkDataArray* sa = a->GetPointData()->GetScalars();
  vtkDataArray* sb = b->GetPointData()->GetScalars();
  int mismatches = 0;
  for (vtkIdType i = 0; i < sa->GetNumberOfTuples(); ++i)
  {
    mismatches += sa->GetTuple1(i) != sb->GetTuple1(i) ? 1 : 0;
  }
  EXPECT_EQ(mismatches, 0);
}

struct Silencer
{
  // VTK error macros print; these tests provoke them on purpose.
  vtkNew<vtkCallbackCommand> Command;
  void Attach(vtkObject* o) { o->AddObserver(vtkCommand::ErrorEvent, this->Command); }
};

double RASDistance(vtkMatrix4x4* m, const double ijk[3], const double expected[3])
{
  double p[4] = { ijk[0], ijk[1], ijk[2], 1 };
  double q[4];
  m->MultiplyPoint(p, q);
  return std::sqrt(std::pow(q[0] - expected[0], 2) + std::pow(q[1] - expected[1], 2) + std::pow(q[2] - expected[2], 2));
}
} // namespace

TEST(VolumeNode, GeometryMatricesFollowSlicer)
{
  vtkNew<vtkMRMLScalarVolumeNode> v;
  vtkMRMLImageGeometry g = ObliqueGeometry();
  v->SetGeometry(g);
  vtkNew<vtkMatrix4x4> ijkToRAS;
  v->GetIJKToRASMatrix(ijkToRAS);
  double dirs[3][3];
  v->GetIJKToRASDirections(dirs);
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      // Column c is axis c's direction scaled by its spacing.
      EXPECT_DOUBLE_EQ(ijkToRAS->GetElement(r, c), dirs[r][c] * v->GetSpacing()[c]);
    }
    EXPECT_DOUBLE_EQ(ijkToRAS->GetElement(r, 3), v->GetOrigin()[r]);
  }
  // RASToIJK is the inverse: the origin maps to voxel 0.
  vtkNew<vtkMatrix4x4> rasToIJK;
  v->GetRASToIJKMatrix(rasToIJK);
  double origin[4] = { v->GetOrigin()[0], v->GetOrigin()[1], v->GetOrigin()[2], 1 };
  double ijk[4];
  rasToIJK->MultiplyPoint(origin, ijk);
  EXPECT_NEAR(ijk[0], 0, 1e-12);
  EXPECT_NEAR(ijk[1], 0, 1e-12);
  EXPECT_NEAR(ijk[2], 0, 1e-12);

  // Setting the matrix splits it back into the same spacing and directions.
  vtkNew<vtkMRMLScalarVolumeNode> w;
  ASSERT_TRUE(w->SetIJKToRASMatrix(ijkToRAS));
  EXPECT_NEAR(w->GetSpacing()[0], 0.75, 1e-14);
  EXPECT_NEAR(w->GetSpacing()[1], 1.25, 1e-14);
  EXPECT_NEAR(w->GetSpacing()[2], 2.5, 1e-14);
  ExpectSameGeometry(w->GetGeometry(), g, 1e-13);
  ASSERT_TRUE(w->SetRASToIJKMatrix(rasToIJK));
  ExpectSameGeometry(w->GetGeometry(), g, 1e-12);

  // A singular matrix is refused and changes nothing.
  vtkNew<vtkMatrix4x4> singular;
  singular->SetElement(1, 1, 0);
  EXPECT_FALSE(w->SetIJKToRASMatrix(singular));
  ExpectSameGeometry(w->GetGeometry(), g, 1e-12);

  // The RAS box holds the voxel corners.
  v->SetAndObserveImageData(MakeImage(VTK_SHORT, 2, 2, 2));
  vtkMRMLImageGeometry axis;
  const double s[3] = { 2, 3, 4 };
  axis.SetSpacing(s);
  v->SetGeometry(axis);
  double bounds[6];
  v->GetRASBounds(bounds);
  EXPECT_DOUBLE_EQ(bounds[0], -1);
  EXPECT_DOUBLE_EQ(bounds[1], 3);
  EXPECT_DOUBLE_EQ(bounds[5], 6);
}

TEST(VolumeNode, FiresModifiedWhenGeometryOrVoxelsChange)
{
  vtkNew<vtkMRMLScalarVolumeNode> v;
  int modified = 0;
  int imageModified = 0;
  vtkNew<vtkCallbackCommand> cb;
  cb->SetClientData(&modified);
  cb->SetCallback([](vtkObject*, unsigned long, void* cd, void*) { ++*static_cast<int*>(cd); });
  vtkNew<vtkCallbackCommand> icb;
  icb->SetClientData(&imageModified);
  icb->SetCallback([](vtkObject*, unsigned long, void* cd, void*) { ++*static_cast<int*>(cd); });
  v->AddObserver(vtkCommand::ModifiedEvent, cb);
  v->AddObserver(vtkMRMLScalarVolumeNode::ImageDataModifiedEvent, icb);
  vtkSmartPointer<vtkImageData> image = MakeImage(VTK_SHORT);
  image->SetOrigin(5, 6, 7);
  ASSERT_TRUE(v->SetAndObserveImageData(image));
  EXPECT_EQ(image->GetOrigin()[0], 0.0); // the node's geometry places the voxels
  EXPECT_EQ(image->GetSpacing()[2], 1.0);
  int afterSet = modified;
  EXPECT_GE(afterSet, 1);
  image->GetPointData()->GetScalars()->SetTuple1(3, 42);
  image->Modified();
  EXPECT_GT(modified, afterSet);
  EXPECT_GE(imageModified, 2);
  int beforeGeometry = modified;
  v->SetOrigin(1, 2, 3);
  EXPECT_EQ(modified, beforeGeometry + 1);
  v->SetOrigin(1, 2, 3); // no change, no event
  EXPECT_EQ(modified, beforeGeometry + 1);

  // A label map takes integers only.
  vtkNew<vtkMRMLLabelMapVolumeNode> labels;
  EXPECT_FALSE(labels->SetAndObserveImageData(MakeImage(VTK_FLOAT)));
  EXPECT_TRUE(labels->SetAndObserveImageData(MakeImage(VTK_SHORT)));

  // Only scalar images are accepted.
  vtkNew<vtkImageData> rgb;
  rgb->SetDimensions(2, 2, 2);
  rgb->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  EXPECT_FALSE(v->SetAndObserveImageData(rgb));
  EXPECT_EQ(v->GetImageData(), image.GetPointer());
}

TEST(VolumeNode, XMLAttributesAreSlicers)
{
  vtkSmartPointer<vtkMRMLScalarVolumeNode> v = MakeVolume(VTK_SHORT);
  std::ostringstream xml;
  v->WriteXML(xml, 2);
  EXPECT_NE(xml.str().find("ijkToRASDirections=\""), std::string::npos);
  EXPECT_NE(xml.str().find("spacing=\"0.75 1.25 2.5\""), std::string::npos);
  EXPECT_NE(xml.str().find("origin=\"-120.5 35.25 10.125\""), std::string::npos);

  // As Slicer writes them (row by row, extra blanks).
  const char* atts[] = { "id", "vtkMRMLScalarVolumeNode1", "name", "CT", "ijkToRASDirections",
    "-1 0 0   0 -1 0   0 0 1 ", "spacing", "0.5 0.6 3", "origin", "10 20 -30", nullptr, nullptr };
  vtkNew<vtkMRMLScalarVolumeNode> r;
  r->ReadXMLAttributes(atts);
  EXPECT_STREQ(r->GetName(), "CT");
  vtkNew<vtkMatrix4x4> m;
  r->GetIJKToRASMatrix(m);
  EXPECT_DOUBLE_EQ(m->GetElement(0, 0), -0.5);
  EXPECT_DOUBLE_EQ(m->GetElement(1, 1), -0.6);
  EXPECT_DOUBLE_EQ(m->GetElement(2, 2), 3);
  EXPECT_DOUBLE_EQ(m->GetElement(2, 3), -30);

  struct Case
  {
    const char* Name;
    const char* Value;
    const char* Phrase;
  };
  const Case bad[] = {
    { "spacing", "1 nan 1", "not finite" },
    { "spacing", "1 0 1", "must be positive" },
    { "spacing", "1 -2 1", "must be positive" },
    { "origin", "1 2", "expected 3 numbers" },
    { "origin", "1 inf 2", "not finite" },
    { "ijkToRASDirections", "1 0 0 0 1 0 0 0 0", "singular" },
    { "ijkToRASDirections", "1 0 0", "expected 9 numbers" },
  };
  for (const Case& c : bad)
  {
    SCOPED_TRACE(std::string(c.Name) + "=" + c.Value);
    const char* a[] = { c.Name, c.Value, nullptr, nullptr };
    vtkNew<vtkMRMLScalarVolumeNode> n;
    try
    {
      n->ReadXMLAttributes(a);
      ADD_FAILURE() << "accepted";
    }
    catch (const std::runtime_error& e)
    {
      EXPECT_NE(std::string(e.what()).find(c.Phrase), std::string::npos) << e.what();
    }
  }
}

TEST(VolumeNode, CopyIsDeep)
{
  vtkSmartPointer<vtkMRMLScalarVolumeNode> v = MakeVolume(VTK_FLOAT);
  vtkNew<vtkMRMLScalarVolumeNode> c;
  c->Copy(v);
  ASSERT_NE(c->GetImageData(), nullptr);
  EXPECT_NE(c->GetImageData(), v->GetImageData());
  ExpectSameVoxels(c->GetImageData(), v->GetImageData());
  EXPECT_TRUE(c->GetGeometry() == v->GetGeometry());
  v->GetImageData()->GetPointData()->GetScalars()->SetTuple1(1, 999);
  EXPECT_NE(c->GetImageData()->GetPointData()->GetScalars()->GetTuple1(1), 999);
}

// Every writable format and every voxel type: geometry and values come back.
TEST(VolumeStorage, RoundTripsEveryFormatAndVoxelType)
{
  struct Format
  {
    const char* Extension;
    double Tolerance; // NIfTI keeps geometry in single precision
  };
  const Format formats[] = { { ".nrrd", 1e-12 }, { ".mha", 1e-12 }, { ".mhd", 1e-12 }, { ".nii", 1e-6 },
    { ".nii.gz", 1e-6 } };
  const int types[] = { VTK_UNSIGNED_CHAR, VTK_SIGNED_CHAR, VTK_SHORT, VTK_UNSIGNED_SHORT, VTK_INT, VTK_UNSIGNED_INT,
    VTK_FLOAT, VTK_DOUBLE };
  mrmltest::TemporaryDirectory dir;
  for (const Format& f : formats)
  {
    for (int type : types)
    {
      SCOPED_TRACE(std::string(f.Extension) + " " + vtkImageScalarTypeNameMacro(type));
      vtkSmartPointer<vtkMRMLScalarVolumeNode> v = MakeVolume(type);
      vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
      storage->SetFileName(dir.File(std::string("v_") + std::to_string(type) + f.Extension));
      ASSERT_TRUE(storage->WriteData(v)) << storage->GetErrorMessage();
      vtkNew<vtkMRMLScalarVolumeNode> r;
      ASSERT_TRUE(storage->ReadData(r)) << storage->GetErrorMessage();
      ExpectSameVoxels(r->GetImageData(), v->GetImageData());
      ExpectSameGeometry(r->GetGeometry(), v->GetGeometry(), f.Tolerance);
    }
  }
  // One file per save: no temporary or detached data file is left behind.
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.Path()))
  {
    EXPECT_EQ(entry.path().filename().string().rfind("v_", 0), 0u) << entry.path();
    ++files;
  }
  EXPECT_EQ(files, 5 * 8);
}

namespace
{
// Byte and token mutations of a valid file, as a fuzzer makes them.
std::string Mutate(std::string s, std::mt19937& rng)
{
  static const char* nasty[] = { "nan", "-inf", "1e309", "-1", "0", "99999999999999999999", "4294967296", "" };
  for (int round = 0, rounds = 1 + static_cast<int>(rng() % 4); round < rounds; ++round)
  {
    if (s.empty())
    {
      s = "x";
    }
    size_t pos = rng() % s.size();
    switch (rng() % 7)
    {
      case 0:
        s[pos] = static_cast<char>(s[pos] ^ (1 << (rng() % 8)));
        break;
      case 1:
        s.erase(pos, 1 + rng() % 16);
        break;
      case 2:
        s.insert(pos, 1 + rng() % 8, static_cast<char>(rng() % 256));
        break;
      case 3:
        s.resize(pos);
        break;
      case 4:
        s.insert(pos, s.substr(pos, 1 + rng() % 200));
        break;
      case 5:
      {
        size_t start = s.find_first_of("0123456789", pos);
        if (start != std::string::npos)
        {
          size_t end = s.find_first_not_of("0123456789.eE-+", start);
          s.replace(start, (end == std::string::npos ? s.size() : end) - start, nasty[rng() % 8]);
        }
        break;
      }
      default:
      {
        size_t p = s.find_first_of(":=(),", pos);
        if (p != std::string::npos)
        {
          s.erase(p, 1);
        }
        break;
      }
    }
  }
  return s;
}
} // namespace

// Mutated files of every format: each is read or refused with a message,
// never a crash or a hang (MetaIO loops for ever on a huge NDims, for one).
TEST(VolumeStorage, MutatedFilesAreReadOrRefusedWithAMessage)
{
  mrmltest::TemporaryDirectory dir;
  vtkSmartPointer<vtkMRMLScalarVolumeNode> seed = MakeVolume(VTK_SHORT);
  vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
  storage->SetUseCompression(false); // mutations should hit numbers, not only the deflate stream
  std::mt19937 rng(2024);
  for (const char* ext : { ".nrrd", ".mha", ".nii", ".nii.gz" })
  {
    SCOPED_TRACE(ext);
    std::string seedFile = dir.File(std::string("seed") + ext);
    storage->SetFileName(seedFile);
    ASSERT_TRUE(storage->WriteData(seed)) << storage->GetErrorMessage();
    std::string content = mrmltest::ReadFile(seedFile);
    int refused = 0;
    for (int i = 0; i < 150; ++i)
    {
      std::string mutant = dir.File(std::string("mutant") + ext);
      mrmltest::WriteFile(mutant, Mutate(content, rng));
      vtkNew<vtkMRMLScalarVolumeNode> v;
      vtkNew<vtkMRMLVolumeArchetypeStorageNode> reader;
      reader->SetFileName(mutant);
      if (!reader->ReadData(v))
      {
        ++refused;
        EXPECT_FALSE(reader->GetErrorMessage().empty()) << "mutant " << i;
        EXPECT_EQ(v->GetImageData(), nullptr);
      }
      else
      {
        EXPECT_EQ(v->GetGeometry().Validate(), "") << "mutant " << i;
      }
    }
    EXPECT_GT(refused, 0);
  }
}

// Detached NRRD: the header names the voxel file (NRRD format spec, "data file").
TEST(VolumeStorage, ReadsDetachedNRRDHeaders)
{
  mrmltest::TemporaryDirectory dir;
  const int nx = 100, ny = 100, nz = 40; // more voxels than the header's size could ever hold inline
  std::string voxels(static_cast<size_t>(nx * ny * nz), '\0');
  for (size_t i = 0; i < voxels.size(); ++i)
  {
    voxels[i] = static_cast<char>(i % 251);
  }
  mrmltest::WriteFile(dir.File("voxels.raw"), voxels);
  const std::string header = "type: unsigned char\ndimension: 3\nspace: left-posterior-superior\nsizes: 100 100 40\n"
                             "space directions: (0.5,0,0) (0,0.5,0) (0,0,2)\nspace origin: (1,2,3)\nencoding: raw\n"
                             "data file: voxels.raw\n\n";
  mrmltest::WriteFile(dir.File("detached.nhdr"), "NRRD0004\n" + header);
  mrmltest::WriteFile(dir.File("detached.nrrd"), "NRRD0004\n" + header);
  for (const char* name : { "detached.nhdr", "detached.nrrd" })
  {
    SCOPED_TRACE(name);
    vtkNew<vtkMRMLScalarVolumeNode> v;
    vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
    storage->SetFileName(dir.File(name));
    ASSERT_TRUE(storage->ReadData(v)) << storage->GetErrorMessage();
    EXPECT_EQ(v->GetImageData()->GetScalarComponentAsDouble(7, 3, 2, 0), (7 + 3 * nx + 2 * nx * ny) % 251);
    EXPECT_DOUBLE_EQ(v->GetOrigin()[0], -1);
    EXPECT_DOUBLE_EQ(v->GetOrigin()[1], -2);
    EXPECT_DOUBLE_EQ(v->GetSpacing()[2], 2);
  }
}

// LPS on disk: ITK's own physical point of a voxel is ours with x, y negated.
TEST(VolumeStorage, DiskGeometryIsLPS)
{
  mrmlimageio::RegisterImageIOFactories(); // for the ITK reader and writer used directly below
  mrmltest::TemporaryDirectory dir;
  vtkSmartPointer<vtkMRMLScalarVolumeNode> v = MakeVolume(VTK_SHORT);
  vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
  storage->SetFileName(dir.File("lps.nrrd"));
  ASSERT_TRUE(storage->WriteData(v)) << storage->GetErrorMessage();
  EXPECT_NE(mrmltest::ReadFile(dir.File("lps.nrrd")).find("space: left-posterior-superior"), std::string::npos);

  using ImageType = itk::Image<short, 3>;
  auto reader = itk::ImageFileReader<ImageType>::New();
  reader->SetFileName(dir.File("lps.nrrd"));
  reader->Update();
  vtkNew<vtkMatrix4x4> ijkToRAS;
  v->GetIJKToRASMatrix(ijkToRAS);
  const int indices[][3] = { { 0, 0, 0 }, { 6, 0, 0 }, { 0, 4, 0 }, { 0, 0, 3 }, { 6, 4, 3 }, { 2, 1, 2 } };
  for (const auto& idx : indices)
  {
    ImageType::IndexType index = { { idx[0], idx[1], idx[2] } };
    ImageType::PointType lps;
    reader->GetOutput()->TransformIndexToPhysicalPoint(index, lps);
    double ijk[4] = { double(idx[0]), double(idx[1]), double(idx[2]), 1 };
    double ras[4];
    ijkToRAS->MultiplyPoint(ijk, ras);
    EXPECT_NEAR(ras[0], -lps[0], 1e-9);
    EXPECT_NEAR(ras[1], -lps[1], 1e-9);
    EXPECT_NEAR(ras[2], lps[2], 1e-9);
  }

  // The other way: a file ITK writes with an LPS origin reads as RAS.
  auto image = ImageType::New();
  ImageType::RegionType region;
  region.SetSize({ { 3, 3, 3 } });
  image->SetRegions(region);
  image->Allocate();
  image->FillBuffer(7);
  ImageType::PointType origin;
  origin[0] = 10;
  origin[1] = 20;
  origin[2] = 30;
  image->SetOrigin(origin);
  auto writer = itk::ImageFileWriter<ImageType>::New();
  writer->SetInput(image);
  writer->SetFileName(dir.File("itk.mha"));
  writer->Update();
  vtkNew<vtkMRMLScalarVolumeNode> r;
  storage->SetFileName(dir.File("itk.mha"));
  ASSERT_TRUE(storage->ReadData(r)) << storage->GetErrorMessage();
  EXPECT_DOUBLE_EQ(r->GetOrigin()[0], -10);
  EXPECT_DOUBLE_EQ(r->GetOrigin()[1], -20);
  EXPECT_DOUBLE_EQ(r->GetOrigin()[2], 30);
  double dirs[3][3];
  r->GetIJKToRASDirections(dirs);
  EXPECT_DOUBLE_EQ(dirs[0][0], -1); // ITK's identity is L, P, S
  EXPECT_DOUBLE_EQ(dirs[1][1], -1);
  EXPECT_DOUBLE_EQ(dirs[2][2], 1);
}

TEST(VolumeStorage, StorageOptionsFollowSlicer)
{
  mrmltest::TemporaryDirectory dir;
  vtkSmartPointer<vtkMRMLScalarVolumeNode> v = MakeVolume(VTK_SHORT);
  vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
  storage->SetFileName(dir.File("opt.nrrd"));
  ASSERT_TRUE(storage->WriteData(v)) << storage->GetErrorMessage();

  // centerImage: the middle of the grid goes to the RAS origin.
  storage->SetCenterImage(true);
  vtkNew<vtkMRMLScalarVolumeNode> centred;
  ASSERT_TRUE(storage->ReadData(centred)) << storage->GetErrorMessage();
  vtkNew<vtkMatrix4x4> m;
  centred->GetIJKToRASMatrix(m);
  const double middle[3] = { 3, 2, 1.5 };
  const double zero[3] = { 0, 0, 0 };
  EXPECT_LT(RASDistance(m, middle, zero), 1e-9);

  // UseOrientationFromFile off: axes along L, P, S.
  storage->SetCenterImage(false);
  storage->SetUseOrientationFromFile(false);
  vtkNew<vtkMRMLScalarVolumeNode> plain;
  ASSERT_TRUE(storage->ReadData(plain)) << storage->GetErrorMessage();
  double dirs[3][3];
  plain->GetIJKToRASDirections(dirs);
  EXPECT_EQ(dirs[0][0], -1);
  EXPECT_EQ(dirs[0][1], 0);
  EXPECT_EQ(dirs[2][2], 1);

  std::ostringstream xml;
  storage->WriteXML(xml, 0);
  EXPECT_NE(xml.str().find("UseOrientationFromFile=\"0\""), std::string::npos);
  EXPECT_NE(xml.str().find("centerImage=\"0\""), std::string::npos);
  EXPECT_NE(xml.str().find("useCompression=\"1\""), std::string::npos);
}

namespace
{
struct NiftiHeader
{
  short Dim[8];
  float PixDim[8];
  short QFormCode;
  short SFormCode;
  float SRow[3][4];
};

// The NIfTI-1 header fields at their offsets (nifti1.h), read with zlib
// alone so that the check does not depend on ITK.
bool ReadNiftiHeader(const std::string& path, NiftiHeader& h)
{
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f)
  {
    return false;
  }
  unsigned char buffer[348];
  int n = gzread(f, buffer, sizeof(buffer));
  gzclose(f);
  int sizeofHdr;
  std::memcpy(&sizeofHdr, buffer, 4);
  if (n != 348 || sizeofHdr != 348)
  {
    return false; // also refuses a big-endian header, which this test does not expect
  }
  std::memcpy(h.Dim, buffer + 40, sizeof(h.Dim));
  std::memcpy(h.PixDim, buffer + 76, sizeof(h.PixDim));
  std::memcpy(&h.QFormCode, buffer + 252, 2);
  std::memcpy(&h.SFormCode, buffer + 254, 2);
  std::memcpy(h.SRow, buffer + 280, sizeof(h.SRow));
  return true;
}
} // namespace

TEST(VolumeStorage, ReadsTheTotalSegmentatorCT)
{
  LAPNAV_REQUIRE_SHARED_DATA(path, "totalseg_ct/example_ct.nii.gz");
  NiftiHeader header;
  ASSERT_TRUE(ReadNiftiHeader(path, header));
  ASSERT_GT(header.SFormCode, 0);

  vtkNew<vtkMRMLScalarVolumeNode> ct;
  vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
  storage->SetFileName(path);
  ASSERT_TRUE(storage->ReadData(ct)) << storage->GetErrorMessage();
  int dims[3];
  ct->GetImageData()->GetDimensions(dims);
  EXPECT_EQ(dims[0], 122);
  EXPECT_EQ(dims[1], 101);
  EXPECT_EQ(dims[2], 112);
  EXPECT_EQ(dims[0], header.Dim[1]);
  for (int i = 0; i < 3; ++i)
  {
    EXPECT_NEAR(ct->GetSpacing()[i], 3.0, 1e-4);
  }
  // NIfTI's sform maps voxel indices to RAS: it must be our IJKToRAS.
  vtkNew<vtkMatrix4x4> ijkToRAS;
  ct->GetIJKToRASMatrix(ijkToRAS);
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      EXPECT_NEAR(ijkToRAS->GetElement(r, c), header.SRow[r][c], 1e-4) << "sform " << r << "," << c;
    }
  }
  // Hounsfield units, unscaled: the minimum at air (about -1024; scanners
  // store down to -2048), bone well above soft tissue, and the abdomen's
  // voxels split between air around the body and soft tissue (-200..200 HU).
  double range[2];
  ct->GetImageData()->GetScalarRange(range);
  EXPECT_GE(range[0], -2048);
  EXPECT_LE(range[0], -1000);
  EXPECT_GT(range[1], 500);
  EXPECT_LT(range[1], 4000);
  vtkDataArray* hu = ct->GetImageData()->GetPointData()->GetScalars();
  double air = 0, soft = 0;
  for (vtkIdType i = 0; i < hu->GetNumberOfTuples(); ++i)
  {
    double v = hu->GetTuple1(i);
    air += (v >= -1100 && v < -900) ? 1 : 0;
    soft += (v >= -200 && v < 200) ? 1 : 0;
  }
  EXPECT_GT(air / hu->GetNumberOfTuples(), 0.15);
  EXPECT_LT(air / hu->GetNumberOfTuples(), 0.6);
  EXPECT_GT(soft / hu->GetNumberOfTuples(), 0.3);
  // A corner of the field of view is air.
  EXPECT_LT(ct->GetImageData()->GetScalarComponentAsDouble(0, 0, 0, 0), -900);
  EXPECT_LT(ct->GetImageData()->GetScalarComponentAsDouble(dims[0] - 1, dims[1] - 1, 0, 0), -900);
}

TEST(VolumeStorage, ReadsTheTotalSegmentatorLabelMapOnTheCTGrid)
{
  LAPNAV_REQUIRE_SHARED_DATA(ctPath, "totalseg_ct/example_ct.nii.gz");
  LAPNAV_REQUIRE_SHARED_DATA(segPath, "totalseg_ct/example_seg_fast_force_split.nii.gz");
  vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
  vtkNew<vtkMRMLScalarVolumeNode> ct;
  storage->SetFileName(ctPath);
  ASSERT_TRUE(storage->ReadData(ct)) << storage->GetErrorMessage();
  vtkNew<vtkMRMLLabelMapVolumeNode> labels;
  storage->SetFileName(segPath);
  ASSERT_TRUE(storage->ReadData(labels)) << storage->GetErrorMessage();
  EXPECT_TRUE(mrmlimageio::IsIntegerScalarType(labels->GetImageData()->GetScalarType()));
  ExpectSameGeometry(labels->GetGeometry(), ct->GetGeometry(), 1e-6);
  // Kidneys (labels 2 right, 3 left) of an adult: roughly 50 to 400 ml each.
  const double voxelMl = 27.0 / 1000.0;
  for (int label : { 2, 3 })
  {
    SCOPED_TRACE(label);
    double ml = static_cast<double>(labels->GetNumberOfVoxelsWithLabel(label)) * voxelMl;
    EXPECT_GT(ml, 50);
    EXPECT_LT(ml, 400);
  }
}

// A DICOM series written by ITK/GDCM (tilted, anisotropic) reads back as
// the same grid and the same HU values.
TEST(VolumeStorage, ReadsADICOMSeries)
{
  using ImageType = itk::Image<short, 3>;
  using SliceType = itk::Image<short, 2>;
  mrmltest::TemporaryDirectory dir;
  const int nx = 16, ny = 12, nz = 6;
  const double spacing[3] = { 0.7, 0.8, 2.5 };
  // LPS axes: a rotation of 20 degrees about the patient's S axis.
  const double a = 20.0 * 3.14159265358979323846 / 180.0;
  const double rowDir[3] = { std::cos(a), std::sin(a), 0 };
  const double colDir[3] = { -std::sin(a), std::cos(a), 0 };
  const double normal[3] = { 0, 0, 1 };
  const double originLPS[3] = { -40.5, 12.25, 101.0 };

  auto image = ImageType::New();
  ImageType::RegionType region;
  region.SetSize({ { nx, ny, nz } });
  image->SetRegions(region);
  image->Allocate();
  for (int k = 0; k < nz; ++k)
  {
    for (int j = 0; j < ny; ++j)
    {
      for (int i = 0; i < nx; ++i)
      {
        image->SetPixel({ { i, j, k } }, static_cast<short>(-1024 + 7 * i + 31 * j + 301 * k));
      }
    }
  }
  ImageType::SpacingType itkSpacing;
  ImageType::PointType itkOrigin;
  ImageType::DirectionType direction;
  for (int r = 0; r < 3; ++r)
  {
    itkSpacing[r] = spacing[r];
    itkOrigin[r] = originLPS[r];
    direction[r][0] = rowDir[r];
    direction[r][1] = colDir[r];
    direction[r][2] = normal[r];
  }
  image->SetSpacing(itkSpacing);
  image->SetOrigin(itkOrigin);
  image->SetDirection(direction);

  // Each slice says where it is (Image Position/Orientation Patient).
  auto io = itk::GDCMImageIO::New();
  std::vector<itk::MetaDataDictionary> dictionaries(nz);
  std::vector<itk::MetaDataDictionary*> dictionaryPointers;
  std::ostringstream orientation;
  orientation.precision(12);
  orientation << rowDir[0] << "\\" << rowDir[1] << "\\" << rowDir[2] << "\\" << colDir[0] << "\\" << colDir[1] << "\\"
              << colDir[2];
  for (int k = 0; k < nz; ++k)
  {
    itk::MetaDataDictionary& d = dictionaries[static_cast<size_t>(k)];
    ImageType::PointType p;
    image->TransformIndexToPhysicalPoint({ { 0, 0, k } }, p);
    std::ostringstream position;
    position.precision(12);
    position << p[0] << "\\" << p[1] << "\\" << p[2];
    itk::EncapsulateMetaData<std::string>(d, "0008|0060", "CT");
    itk::EncapsulateMetaData<std::string>(d, "0028|0004", "MONOCHROME2");
    itk::EncapsulateMetaData<std::string>(d, "0020|000d", "1.2.826.0.1.3680043.2.1125.77.1");
    itk::EncapsulateMetaData<std::string>(d, "0020|000e", "1.2.826.0.1.3680043.2.1125.77.1.1");
    itk::EncapsulateMetaData<std::string>(d, "0020|0013", std::to_string(k + 1));
    itk::EncapsulateMetaData<std::string>(d, "0020|0032", position.str());
    itk::EncapsulateMetaData<std::string>(d, "0020|0037", orientation.str());
    itk::EncapsulateMetaData<std::string>(d, "0018|0050", "2.5");
    itk::EncapsulateMetaData<std::string>(d, "0028|1052", "0");
    itk::EncapsulateMetaData<std::string>(d, "0028|1053", "1");
    dictionaryPointers.push_back(&d);
  }
  auto names = itk::NumericSeriesFileNames::New();
  names->SetSeriesFormat(dir.File("slice%03d.dcm"));
  names->SetStartIndex(1);
  names->SetEndIndex(nz);
  auto writer = itk::ImageSeriesWriter<ImageType, SliceType>::New();
  writer->SetInput(image);
  writer->SetImageIO(io);
  writer->SetFileNames(names->GetFileNames());
  writer->SetMetaDataDictionaryArray(&dictionaryPointers);
  ASSERT_NO_THROW(writer->Update());

  vtkMRMLImageGeometry expected;
  {
    double dirs[3][3];
    double o[3];
    const double sign[3] = { -1, -1, 1 };
    for (int r = 0; r < 3; ++r)
    {
      dirs[r][0] = sign[r] * rowDir[r];
      dirs[r][1] = sign[r] * colDir[r];
      dirs[r][2] = sign[r] * normal[r];
      o[r] = sign[r] * originLPS[r];
    }
    expected.SetIJKToRASDirections(dirs);
    expected.SetSpacing(spacing);
    expected.SetOrigin(o);
  }
  // The folder, or any one file of the series.
  for (const std::string& name : { dir.Path(), dir.File("slice004.dcm") })
  {
    SCOPED_TRACE(name);
    vtkNew<vtkMRMLScalarVolumeNode> v;
    vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
    storage->SetFileName(name);
    ASSERT_TRUE(storage->ReadData(v)) << storage->GetErrorMessage();
    int dims[3];
    v->GetImageData()->GetDimensions(dims);
    ASSERT_EQ(dims[0], nx);
    ASSERT_EQ(dims[1], ny);
    ASSERT_EQ(dims[2], nz);
    EXPECT_EQ(v->GetImageData()->GetScalarType(), VTK_SHORT);
    ExpectSameGeometry(v->GetGeometry(), expected, 1e-4);
    int mismatches = 0;
    for (int k = 0; k < nz; ++k)
    {
      for (int j = 0; j < ny; ++j)
      {
        for (int i = 0; i < nx; ++i)
        {
          mismatches += v->GetImageData()->GetScalarComponentAsDouble(i, j, k, 0) != -1024 + 7 * i + 31 * j + 301 * k;
        }
      }
    }
    EXPECT_EQ(mismatches, 0);
  }

  // A folder without DICOM files.
  mrmltest::TemporaryDirectory empty;
  mrmltest::WriteFile(empty.File("notes.txt"), "no images here");
  vtkNew<vtkMRMLScalarVolumeNode> none;
  vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
  storage->SetFileName(empty.Path());
  EXPECT_FALSE(storage->ReadData(none));
  EXPECT_NE(storage->GetErrorMessage().find("no DICOM series found"), std::string::npos) << storage->GetErrorMessage();
  EXPECT_EQ(none->GetImageData(), nullptr);
}

TEST(VolumeTransform, HardeningALinearTransformMovesTheGridExactly)
{
  vtkNew<vtkMRMLScene> scene;
  vtkSmartPointer<vtkMRMLScalarVolumeNode> v = MakeVolume(VTK_SHORT);
  scene->AddNode(v);
  vtkNew<vtkMRMLLinearTransformNode> t;
  vtkNew<vtkTransform> tr;
  tr->Translate(12.5, -3, 40);
  tr->RotateZ(20);
  tr->RotateX(-7);
  t->SetMatrixTransformToParent(tr->GetMatrix());
  scene->AddNode(t);
  v->SetAndObserveTransformNodeID(t->GetID());
  vtkNew<vtkMatrix4x4> before;
  v->GetIJKToRASMatrix(before);
  vtkSmartPointer<vtkImageData> voxelsBefore = vtkSmartPointer<vtkImageData>::New();
  voxelsBefore->DeepCopy(v->GetImageData());
  vtkImageData* image = v->GetImageData();

  ASSERT_TRUE(v->HardenTransform());
  EXPECT_EQ(v->GetParentTransformNode(), nullptr);
  vtkNew<vtkMatrix4x4> expected;
  vtkMatrix4x4::Multiply4x4(tr->GetMatrix(), before, expected);
  vtkNew<vtkMatrix4x4> after;
  v->GetIJKToRASMatrix(after);
  ExpectSameMatrix(after, expected, 1e-12);
  EXPECT_EQ(v->GetImageData(), image);
  ExpectSameVoxels(v->GetImageData(), voxelsBefore);
}

namespace
{
// A thin-plate spline whose landmarks are all moved by `shift`: the warp is
// that translation, but reaches the node as a non-linear transform.
vtkSmartPointer<vtkThinPlateSplineTransform> TranslatingSpline(const double shift[3])
{
  vtkNew<vtkPoints> source;
  vtkNew<vtkPoints> target;
  for (int c = 0; c < 8; ++c)
  {
    double p[3] = { (c & 1) ? 200.0 : -200.0, (c & 2) ? 200.0 : -200.0, (c & 4) ? 200.0 : -200.0 };
    source->InsertNextPoint(p);
    target->InsertNextPoint(p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]);
  }
  source->InsertNextPoint(0, 0, 0);
  target->InsertNextPoint(shift);
  vtkSmartPointer<vtkThinPlateSplineTransform> tps = vtkSmartPointer<vtkThinPlateSplineTransform>::New();
  tps->SetSourceLandmarks(source);
  tps->SetTargetLandmarks(target);
  tps->SetBasisToR();
  return tps;
}
} // namespace

TEST(VolumeTransform, HardeningANonLinearTransformResamplesOnTheSameGrid)
{
  struct Case
  {
    bool LabelMap;
    int Type;
  };
  for (const Case& c : { Case{ true, VTK_UNSIGNED_CHAR }, Case{ false, VTK_FLOAT } })
  {
    SCOPED_TRACE(c.LabelMap ? "label map, nearest neighbour" : "scalar, trilinear");
    vtkSmartPointer<vtkMRMLScalarVolumeNode> v;
    if (c.LabelMap)
    {
      v = vtkSmartPointer<vtkMRMLLabelMapVolumeNode>::New();
    }
    else
    {
      v = vtkSmartPointer<vtkMRMLScalarVolumeNode>::New();
    }
    vtkSmartPointer<vtkImageData> image = MakeImage(c.Type, 9, 6, 5);
    // Keep values away from the type's extremes so interpolation stays exact.
    for (vtkIdType i = 0; i < image->GetNumberOfPoints(); ++i)
    {
      image->GetPointData()->GetScalars()->SetTuple1(i, static_cast<double>(1 + (i * 13) % 97));
    }
    v->SetAndObserveImageData(image);
    v->SetGeometry(ObliqueGeometry());
    vtkSmartPointer<vtkImageData> old = vtkSmartPointer<vtkImageData>::New();
    old->DeepCopy(image);
    EXPECT_TRUE(v->CanApplyNonLinearTransforms());
    // One voxel along I, in RAS.
    double dirs[3][3];
    v->GetIJKToRASDirections(dirs);
    const double shift[3] = { dirs[0][0] * 0.75, dirs[1][0] * 0.75, dirs[2][0] * 0.75 };
    vtkNew<vtkMatrix4x4> gridBefore;
    v->GetIJKToRASMatrix(gridBefore);
    v->ApplyTransform(TranslatingSpline(shift));
    vtkNew<vtkMatrix4x4> gridAfter;
    v->GetIJKToRASMatrix(gridAfter);
    ExpectSameMatrix(gridAfter, gridBefore, 0); // the grid stays
    EXPECT_EQ(v->GetImageData(), image.GetPointer());
    EXPECT_EQ(v->GetImageData()->GetScalarType(), c.Type);
    int wrong = 0;
    for (int k = 0; k < 5; ++k)
    {
      for (int j = 0; j < 6; ++j)
      {
        for (int i = 0; i < 9; ++i)
        {
          double expected = i == 0 ? 0.0 : old->GetScalarComponentAsDouble(i - 1, j, k, 0);
          double got = v->GetImageData()->GetScalarComponentAsDouble(i, j, k, 0);
          wrong += std::abs(got - expected) > (c.LabelMap ? 0.0 : 1e-3) ? 1 : 0;
        }
      }
    }
    EXPECT_EQ(wrong, 0);
  }
}

// Broken or hostile files: refused with a message naming the file and the
// problem, never a crash or a huge allocation, and the node keeps its data.
TEST(VolumeStorage, BrokenFilesAreRefusedAndTheNodeIsUnchanged)
{
  const std::string raw16(16, '\0');
  struct Case
  {
    const char* Name;
    const char* File;
    std::string Content;
    const char* Phrase;
    bool LabelMap;
  };
  const std::string nrrd = "NRRD0004\n";
  const Case cases[] = {
    { "2D image", "flat.nrrd", nrrd + "type: short\ndimension: 2\nsizes: 4 2\nencoding: raw\nendian: little\n\n" + raw16,
      "expected a 3D image, found 2 dimensions", false },
    { "4D image", "time.nrrd",
      nrrd + "type: unsigned char\ndimension: 4\nsizes: 2 2 2 2\nkinds: domain domain domain domain\nencoding: raw\n\n" + raw16,
      "expected a 3D image, found 4 dimensions", false },
    { "text renamed .nrrd", "notes.nrrd", "These are meeting notes, not an image.\n", "not an image file ITK can read",
      false },
    { "sizes 100000^3", "huge.nrrd", nrrd + "type: unsigned char\ndimension: 3\nsizes: 100000 100000 100000\nencoding: raw\n\n" + raw16,
      "image too large", false },
    { "header larger than the file", "short.nrrd",
      nrrd + "type: unsigned char\ndimension: 3\nsizes: 2000 2000 400\nencoding: raw\n\n" + raw16,
      "more than a file of", false },
    { "truncated voxels", "truncated.nrrd",
      nrrd + "type: short\ndimension: 3\nsizes: 10 10 10\nencoding: raw\nendian: little\n\n" + raw16,
      "cannot read the voxel data", false },
    { "NaN spacing", "nan.nrrd",
      nrrd + "type: short\ndimension: 3\nsizes: 2 2 2\nspacings: nan 1 1\nencoding: raw\nendian: little\n\n" + raw16,
      "spacing must be positive and finite", false },
    { "NaN axis direction", "nandir.nrrd",
      nrrd + "type: short\ndimension: 3\nspace: left-posterior-superior\nsizes: 2 2 2\n"
             "space directions: (NaN,0,0) (0,1,0) (0,0,1)\nencoding: raw\nendian: little\n\n" +
        raw16,
      "axis directions are not finite", false },
    { "overflowing axis direction", "bigdir.nrrd",
      nrrd + "type: short\ndimension: 3\nspace: left-posterior-superior\nsizes: 2 2 2\n"
             "space directions: (1e308,0,0) (0,1,0) (0,0,1)\nencoding: raw\nendian: little\n\n" +
        raw16,
      "axis direction value 1e+308 is out of range", false },
    { "overflowing MetaImage matrix", "bigmatrix.mha",
      "ObjectType = Image\nNDims = 3\nTransformMatrix = 1 0 0 1e308 1 0 0 0 1\nDimSize = 2 2 2\n"
      "ElementType = MET_SHORT\nElementDataFile = LOCAL\n" +
        raw16,
      "is out of range", false },
    { "negative spacing", "negative.nrrd",
      nrrd + "type: short\ndimension: 3\nsizes: 2 2 2\nspacings: -2 1 1\nencoding: raw\nendian: little\n\n" + raw16,
      "spacing must be positive and finite", false },
    { "zero spacing", "zero.mha",
      "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementSpacing = 1 0 1\nElementType = MET_SHORT\n"
      "ElementDataFile = LOCAL\n" +
        raw16,
      "spacing must be positive and finite", false },
    { "infinite origin", "inf.nrrd",
      nrrd + "type: short\ndimension: 3\nspace: left-posterior-superior\nsizes: 2 2 2\n"
             "space directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (0,inf,0)\nencoding: raw\nendian: little\n\n" +
        raw16,
      "origin is not finite", false },
    { "collapsed axis", "flatdir.nrrd",
      nrrd + "type: short\ndimension: 3\nspace: left-posterior-superior\nsizes: 2 2 2\n"
             "space directions: (0,0,0) (0,1,0) (0,0,1)\nencoding: raw\nendian: little\n\n" +
        raw16,
      "spacing must be positive and finite", false },
    { "absurd MetaImage NDims", "ndims.mha",
      "ObjectType = Image\nNDims = 99999999999999999999\nTransformMatrix = 1 0 0 0 1 0 0 0 1\nDimSize = 2 2 2\n"
      "ElementType = MET_SHORT\nElementDataFile = LOCAL\n" +
        raw16,
      "NDims = 99999999999999999999 is not a count between 1 and 8", false },
    { "colour image", "rgb.nrrd",
      nrrd + "type: unsigned char\ndimension: 4\nsizes: 3 2 2 2\nkinds: RGB-color domain domain domain\nencoding: raw\n\n" +
        std::string(24, '\0'),
      "expected a single-component (scalar) image, found 3 components", false },
    { "fractional labels", "half.nrrd",
      nrrd + "type: float\ndimension: 3\nsizes: 1 1 2\nencoding: ascii\n\n0.5 2\n", "label map voxels must be integers",
      true },
  };
  mrmltest::TemporaryDirectory dir;
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Name);
    std::string file = dir.File(c.File);
    mrmltest::WriteFile(file, c.Content);
    vtkSmartPointer<vtkMRMLScalarVolumeNode> v;
    if (c.LabelMap)
    {
      v = vtkSmartPointer<vtkMRMLLabelMapVolumeNode>::New();
    }
    else
    {
      v = vtkSmartPointer<vtkMRMLScalarVolumeNode>::New();
    }
    v->SetAndObserveImageData(MakeImage(VTK_SHORT, 3, 3, 3));
    v->SetGeometry(ObliqueGeometry());
    vtkImageData* image = v->GetImageData();
    vtkSmartPointer<vtkImageData> copy = vtkSmartPointer<vtkImageData>::New();
    copy->DeepCopy(image);
    vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
    storage->SetFileName(file);
    EXPECT_FALSE(storage->ReadData(v));
    EXPECT_NE(storage->GetErrorMessage().find(c.File), std::string::npos) << storage->GetErrorMessage();
    EXPECT_NE(storage->GetErrorMessage().find(c.Phrase), std::string::npos) << storage->GetErrorMessage();
    EXPECT_EQ(v->GetImageData(), image);
    ExpectSameVoxels(v->GetImageData(), copy);
    EXPECT_TRUE(v->GetGeometry() == ObliqueGeometry());
  }

  // Files cut short, and a NaN voxel size in a NIfTI header: ITK alone would
  // return garbage voxels or spacing 1 for these.
  struct Damage
  {
    const char* File;
    int Offset; // of a float to overwrite in the NIfTI-1 header; -1: cut the file
    float Value;
    const char* Phrase;
  };
  const Damage damages[] = {
    { "cut.nii.gz", -1, 0, "the file is truncated" },
    { "cut.nii", -1, 0, "the file is truncated" },
    { "cut.mha", -1, 0, "the file is truncated" },
    { "cut.mhd", -1, 0, "the file is truncated" },
    { "cut.nrrd", -1, 0, "cannot read the voxel data" },
    { "nanpixdim.nii", 80, std::nanf(""), "spacing must be positive and finite" },                 // pixdim[1]
    { "infsform.nii", 280, std::numeric_limits<float>::infinity(), "axis directions are not finite" }, // ITK aborts
    { "nanquatern.nii", 256, std::nanf(""), "axis directions are not finite" },                     // quatern_b
  };
  for (const Damage& d : damages)
  {
    SCOPED_TRACE(d.File);
    vtkSmartPointer<vtkMRMLScalarVolumeNode> good = vtkSmartPointer<vtkMRMLScalarVolumeNode>::New();
    // Noise, so that compressed voxels outweigh the header.
    vtkSmartPointer<vtkImageData> noise = MakeImage(VTK_SHORT, 40, 30, 20);
    unsigned int state = 12345;
    for (vtkIdType i = 0; i < noise->GetNumberOfPoints(); ++i)
    {
      state = state * 1103515245u + 12345u;
      noise->GetPointData()->GetScalars()->SetTuple1(i, static_cast<double>(static_cast<int>(state >> 16) % 30000));
    }
    good->SetAndObserveImageData(noise);
    vtkNew<vtkMRMLVolumeArchetypeStorageNode> writer;
    writer->SetFileName(dir.File(d.File));
    ASSERT_TRUE(writer->WriteData(good)) << writer->GetErrorMessage();
    std::string bytes = mrmltest::ReadFile(dir.File(d.File));
    if (d.Offset >= 0)
    {
      std::memcpy(&bytes[static_cast<size_t>(d.Offset)], &d.Value, sizeof(d.Value));
    }
    else
    {
      bytes.resize(bytes.size() * 2 / 5);
    }
    mrmltest::WriteFile(dir.File(d.File), bytes);
    vtkSmartPointer<vtkMRMLScalarVolumeNode> v = MakeVolume(VTK_SHORT);
    vtkImageData* image = v->GetImageData();
    EXPECT_FALSE(writer->ReadData(v));
    EXPECT_NE(writer->GetErrorMessage().find(d.Phrase), std::string::npos) << writer->GetErrorMessage();
    EXPECT_EQ(v->GetImageData(), image);
  }

  // A missing file.
  vtkNew<vtkMRMLScalarVolumeNode> v;
  vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
  storage->SetFileName(dir.File("missing.nii.gz"));
  EXPECT_FALSE(storage->ReadData(v));
  EXPECT_NE(storage->GetErrorMessage().find("does not exist"), std::string::npos) << storage->GetErrorMessage();

  // Writing nothing is an error too, and leaves no file.
  storage->SetFileName(dir.File("empty.nrrd"));
  EXPECT_FALSE(storage->WriteData(v));
  EXPECT_NE(storage->GetErrorMessage().find("no image data"), std::string::npos) << storage->GetErrorMessage();
  EXPECT_FALSE(std::filesystem::exists(dir.File("empty.nrrd")));
}
