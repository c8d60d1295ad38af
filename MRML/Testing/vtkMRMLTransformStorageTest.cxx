// Transform storage and B-spline transforms: ITK file conventions (from
// parent, LPS), agreement with itk::BSplineTransform, round trips, inverse
// evaluation, scenes with mixed hierarchies, and refusal of broken files.
#include "MRMLTestUtilities.h"

#include "vtkLapNavBSplineTransform.h"
#include "vtkMRMLBSplineTransformNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLTransformStorageNode.h"

#include <vtkCallbackCommand.h>
#include <vtkGeneralTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkTransform.h>

#include <itkBSplineTransform.h>
#include <itkEuler3DTransform.h>
#include <itkHDF5TransformIOFactory.h>
#include <itkMatrixOffsetTransformBase.h>
#include <itkScaleTransform.h>
#include <itkSimilarity3DTransform.h>
#include <itkTransformFactory.h>
#include <itkTransformFactoryBase.h>
#include <itkTransformFileReader.h>
#include <itkTransformFileWriter.h>
#include <itkTranslationTransform.h>
#include <itkTxtTransformIOFactory.h>
#include <itkVersorRigid3DTransform.h>

#include <hdf5.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <functional>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace
{
using ITKBSpline = itk::BSplineTransform<double, 3, 3>;

void RegisterITKForTests()
{
  static std::once_flag once;
  std::call_once(once, [] {
    itk::TransformFactoryBase::RegisterDefaultTransforms();
    itk::TransformFactory<itk::MatrixOffsetTransformBase<double, 3, 3>>::RegisterTransform();
    itk::HDF5TransformIOFactory::RegisterOneFactory();
    itk::TxtTransformIOFactory::RegisterOneFactory();
  });
}

// Silences the VTK errors a refused operation also reports, and counts them.
struct ErrorCatcher
{
  int Count = 0;
  vtkNew<vtkCallbackCommand> Command;
  ErrorCatcher()
  {
    this->Command->SetClientData(this);
    this->Command->SetCallback(
      [](vtkObject*, unsigned long, void* clientData, void*) { ++static_cast<ErrorCatcher*>(clientData)->Count; });
  }
  void Watch(vtkObject* object) { object->AddObserver(vtkCommand::ErrorEvent, this->Command); }
};

// diag(-1, -1, 1): LPS <-> RAS.
void Flip(const double in[3], double out[3])
{
  out[0] = -in[0];
  out[1] = -in[1];
  out[2] = in[2];
}

void FlipMatrix(vtkMatrix4x4* in, vtkMatrix4x4* out)
{
  const double f[4] = { -1, -1, 1, 1 };
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      out->SetElement(r, c, f[r] * f[c] * in->GetElement(r, c));
    }
  }
}

// A general affine map: rotation, anisotropic scale, shear, translation.
void MakeAffine(vtkMatrix4x4* m)
{
  vtkNew<vtkTransform> t;
  t->Translate(12.5, -40.25, 103.0);
  t->RotateWXYZ(37.0, 0.3, -0.8, 0.5);
  t->Scale(1.1, 0.93, 1.02);
  m->DeepCopy(t->GetMatrix());
  m->SetElement(0, 1, m->GetElement(0, 1) + 0.05); // shear
}

void ExpectMatrixNear(vtkMatrix4x4* a, vtkMatrix4x4* b, double tolerance)
{
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      EXPECT_NEAR(a->GetElement(r, c), b->GetElement(r, c), tolerance) << "element " << r << "," << c;
    }
  }
}

// An oblique grid: origin, spacing, a rotation as direction.
struct Grid
{
  double Origin[3];
  double Spacing[3];
  double Direction[3][3];
  int Size[3];
};

Grid MakeGrid(double ox, double oy, double oz, int nx, int ny, int nz, double angle)
{
  Grid g;
  g.Origin[0] = ox;
  g.Origin[1] = oy;
  g.Origin[2] = oz;
  g.Spacing[0] = 9.5;
  g.Spacing[1] = 11.0;
  g.Spacing[2] = 12.25;
  g.Size[0] = nx;
  g.Size[1] = ny;
  g.Size[2] = nz;
  vtkNew<vtkTransform> r;
  r->RotateWXYZ(angle, 0.2, 0.4, 0.9);
  for (int a = 0; a < 3; ++a)
  {
    for (int b = 0; b < 3; ++b)
    {
      g.Direction[a][b] = r->GetMatrix()->GetElement(a, b);
    }
  }
  return g;
}

std::vector<double> RandomCoefficients(const Grid& g, double amplitude, unsigned seed)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  std::vector<double> c(static_cast<size_t>(3 * g.Size[0] * g.Size[1] * g.Size[2]));
  for (double& v : c)
  {
    v = u(rng);
  }
  return c;
}

ITKBSpline::Pointer MakeITKBSpline(const Grid& g, const std::vector<double>& coefficients)
{
  auto t = ITKBSpline::New();
  ITKBSpline::FixedParametersType fixed(18);
  for (unsigned int a = 0; a < 3; ++a)
  {
    fixed[a] = g.Size[a];
    fixed[3 + a] = g.Origin[a];
    fixed[6 + a] = g.Spacing[a];
    for (unsigned int b = 0; b < 3; ++b)
    {
      fixed[9 + 3 * a + b] = g.Direction[a][b];
    }
  }
  t->SetFixedParameters(fixed);
  ITKBSpline::ParametersType p(static_cast<unsigned int>(coefficients.size()));
  std::copy(coefficients.begin(), coefficients.end(), p.begin());
  t->SetParametersByValue(p);
  return t;
}

// Points at continuous grid indices in [-1.5, size + 0.5]: inside and outside the support.
std::vector<std::array<double, 3>> SamplePoints(const Grid& g, int count, unsigned seed)
{
  std::mt19937 rng(seed);
  std::vector<std::array<double, 3>> points;
  for (int n = 0; n < count; ++n)
  {
    double c[3];
    for (int a = 0; a < 3; ++a)
    {
      std::uniform_real_distribution<double> u(-1.5, g.Size[a] + 0.5);
      c[a] = u(rng) * g.Spacing[a];
    }
    std::array<double, 3> p;
    for (int r = 0; r < 3; ++r)
    {
      p[r] = g.Origin[r] + g.Direction[r][0] * c[0] + g.Direction[r][1] * c[1] + g.Direction[r][2] * c[2];
    }
    points.push_back(p);
  }
  return points;
}

bool ReadInto(vtkMRMLNode* node, const std::string& path, std::string* error = nullptr,
  vtkMRMLTransformStorageNode* storage = nullptr)
{
  vtkNew<vtkMRMLTransformStorageNode> own;
  vtkMRMLTransformStorageNode* s = storage ? storage : own.GetPointer();
  s->SetFileName(path);
  bool ok = s->ReadData(node);
  if (error)
  {
    *error = s->GetErrorMessage();
  }
  return ok;
}

bool WriteFrom(vtkMRMLNode* node, const std::string& path, vtkMRMLTransformStorageNode* storage = nullptr)
{
  vtkNew<vtkMRMLTransformStorageNode> own;
  vtkMRMLTransformStorageNode* s = storage ? storage : own.GetPointer();
  s->SetFileName(path);
  bool ok = s->WriteData(node);
  EXPECT_TRUE(ok) << s->GetErrorMessage();
  return ok;
}

void SetNodeGrid(vtkMRMLBSplineTransformNode* node, const Grid& g, const std::vector<double>& c, bool fromParent)
{
  node->SetGrid(g.Origin, g.Spacing, g.Direction, g.Size);
  node->SetCoefficients(c);
  node->SetGridIsTransformFromParent(fromParent);
}

// A small HDF5 transform file written directly, for contents ITK would not write.
void WriteHDF5Transform(const std::string& path, const std::string& type, const std::vector<double>& fixed,
  hsize_t declaredParameters, const std::vector<double>* parameters)
{
  hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  hid_t group = H5Gcreate2(file, "/TransformGroup", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t group0 = H5Gcreate2(file, "/TransformGroup/0", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t stringType = H5Tcopy(H5T_C_S1);
  H5Tset_size(stringType, H5T_VARIABLE);
  hsize_t one = 1;
  hid_t stringSpace = H5Screate_simple(1, &one, nullptr);
  hid_t typeSet = H5Dcreate2(
    file, "/TransformGroup/0/TransformType", stringType, stringSpace, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const char* text = type.c_str();
  H5Dwrite(typeSet, stringType, H5S_ALL, H5S_ALL, H5P_DEFAULT, &text);
  hsize_t nFixed = fixed.size();
  hid_t fixedSpace = H5Screate_simple(1, &nFixed, nullptr);
  hid_t fixedSet = H5Dcreate2(file, "/TransformGroup/0/TransformFixedParameters", H5T_IEEE_F64LE, fixedSpace,
    H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (nFixed)
  {
    H5Dwrite(fixedSet, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, fixed.data());
  }
  // Chunked and never written: a huge declared size costs no disk space.
  hid_t create = H5Pcreate(H5P_DATASET_CREATE);
  hsize_t chunk = std::min<hsize_t>(1024, std::max<hsize_t>(1, declaredParameters));
  H5Pset_chunk(create, 1, &chunk);
  hid_t parameterSpace = H5Screate_simple(1, &declaredParameters, nullptr);
  hid_t parameterSet = H5Dcreate2(file, "/TransformGroup/0/TransformParameters", H5T_IEEE_F64LE, parameterSpace,
    H5P_DEFAULT, create, H5P_DEFAULT);
  if (parameters)
  {
    H5Dwrite(parameterSet, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, parameters->data());
  }
  H5Dclose(parameterSet);
  H5Sclose(parameterSpace);
  H5Pclose(create);
  H5Dclose(fixedSet);
  H5Sclose(fixedSpace);
  H5Dclose(typeSet);
  H5Sclose(stringSpace);
  H5Tclose(stringType);
  H5Gclose(group0);
  H5Gclose(group);
  H5Fclose(file);
}
} // namespace

// --- linear transforms ---

TEST(TransformStorage, LinearRoundTripIsExact)
{
  struct Case
  {
    const char* File;
    bool PlainText;
  };
  const Case cases[] = { { "t.h5", false }, { "t.tfm", false }, { "t.txt", false }, { "t.4x4", false },
    { "plain.txt", true } };
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMatrix4x4> m;
  MakeAffine(m);
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.File);
    vtkNew<vtkMRMLLinearTransformNode> out;
    out->SetMatrixTransformToParent(m);
    vtkNew<vtkMRMLTransformStorageNode> writer;
    writer->SetPlainMatrixText(c.PlainText);
    ASSERT_TRUE(WriteFrom(out, dir.File(c.File), writer));

    vtkNew<vtkMRMLLinearTransformNode> in;
    vtkNew<vtkMRMLTransformStorageNode> reader;
    std::string error;
    ASSERT_TRUE(ReadInto(in, dir.File(c.File), &error, reader)) << error;
    ExpectMatrixNear(in->GetMatrixTransformToParent(), m, 1e-12);
    // A plain ".txt" matrix is saved again as one.
    EXPECT_EQ(reader->GetPlainMatrixText(), c.PlainText);
  }
  // The ITK text file starts with ITK's header, the plain one with a number.
  EXPECT_EQ(mrmltest::ReadFile(dir.File("t.txt")).rfind("#Insight Transform File", 0), 0u);
  EXPECT_EQ(mrmltest::ReadFile(dir.File("plain.txt")).find("Insight"), std::string::npos);
}

TEST(TransformStorage, ITKFileHoldsTheFromParentTransformInLPS)
{
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMatrix4x4> m;
  MakeAffine(m);
  vtkNew<vtkMRMLLinearTransformNode> node;
  node->SetMatrixTransformToParent(m);
  for (const char* name : { "convention.tfm", "convention.h5" })
  {
    SCOPED_TRACE(name);
    ASSERT_TRUE(WriteFrom(node, dir.File(name)));

    RegisterITKForTests();
    auto reader = itk::TransformFileReaderTemplate<double>::New();
    reader->SetFileName(dir.File(name));
    ASSERT_NO_THROW(reader->Update());
    ASSERT_EQ(reader->GetTransformList()->size(), 1u);
    auto* itkTransform = reader->GetTransformList()->front().GetPointer();
    EXPECT_EQ(itkTransform->GetTransformTypeAsString(), "AffineTransform_double_3_3");
    auto* affine = dynamic_cast<itk::MatrixOffsetTransformBase<double, 3, 3>*>(itkTransform);
    ASSERT_NE(affine, nullptr);

    // Expected: F * M^-1 * F.
    vtkNew<vtkMatrix4x4> inverse;
    vtkMatrix4x4::Invert(m, inverse);
    vtkNew<vtkMatrix4x4> expected;
    FlipMatrix(inverse, expected);
    for (unsigned int r = 0; r < 3; ++r)
    {
      for (unsigned int c = 0; c < 3; ++c)
      {
        EXPECT_NEAR(affine->GetMatrix()[r][c], expected->GetElement(static_cast<int>(r), static_cast<int>(c)), 1e-12);
      }
      EXPECT_NEAR(affine->GetOffset()[r], expected->GetElement(static_cast<int>(r), 3), 1e-12);
    }
    // The same with a point: ITK maps a parent (LPS) point to the child frame.
    const double childRAS[3] = { 10, -20, 30 };
    double parentRAS[3];
    node->GetTransformToParent()->TransformPoint(childRAS, parentRAS);
    double parentLPS[3];
    Flip(parentRAS, parentLPS);
    itk::Point<double, 3> p;
    p[0] = parentLPS[0];
    p[1] = parentLPS[1];
    p[2] = parentLPS[2];
    auto q = affine->TransformPoint(p);
    double childLPS[3];
    Flip(childRAS, childLPS);
    for (int a = 0; a < 3; ++a)
    {
      EXPECT_NEAR(q[a], childLPS[a], 1e-9);
    }
  }
}

TEST(TransformStorage, PlainMatrixIsTheTransformToParent)
{
  mrmltest::TemporaryDirectory dir;
  // numpy.savetxt("m.txt", m) with a header, as SciKit-Surgery writes it.
  mrmltest::WriteFile(dir.File("model2camera.txt"),
    "# model to camera\n"
    "0.000000000000000000e+00 -1.000000000000000000e+00 0.000000000000000000e+00 1.250000000000000000e+01\n"
    "1.000000000000000000e+00 0.000000000000000000e+00 0.000000000000000000e+00 -3.000000000000000000e+00\n"
    "0.000000000000000000e+00 0.000000000000000000e+00 1.000000000000000000e+00 7.500000000000000000e+01\n"
    "0.000000000000000000e+00 0.000000000000000000e+00 0.000000000000000000e+00 1.000000000000000000e+00\n");
  const double expected[16] = { 0, -1, 0, 12.5, 1, 0, 0, -3, 0, 0, 1, 75, 0, 0, 0, 1 };
  vtkNew<vtkMRMLLinearTransformNode> node;
  std::string error;
  ASSERT_TRUE(ReadInto(node, dir.File("model2camera.txt"), &error)) << error;
  for (int i = 0; i < 16; ++i)
  {
    EXPECT_EQ(node->GetMatrixTransformToParent()->GetElement(i / 4, i % 4), expected[i]);
  }
  // Told that the matrix is LPS, the node gets F M F.
  vtkNew<vtkMRMLTransformStorageNode> lps;
  lps->SetPlainMatrixCoordinateSystem(vtkMRMLTransformStorageNode::CoordinateSystemLPS);
  vtkNew<vtkMRMLLinearTransformNode> lpsNode;
  ASSERT_TRUE(ReadInto(lpsNode, dir.File("model2camera.txt"), &error, lps)) << error;
  vtkNew<vtkMatrix4x4> m;
  m->DeepCopy(expected);
  vtkNew<vtkMatrix4x4> flipped;
  FlipMatrix(m, flipped);
  ExpectMatrixNear(lpsNode->GetMatrixTransformToParent(), flipped, 0);
}

TEST(TransformStorage, ReadsITKRigidAndSimilarityTypes)
{
  RegisterITKForTests();
  mrmltest::TemporaryDirectory dir;
  itk::Point<double, 3> center;
  center[0] = 5;
  center[1] = -7;
  center[2] = 11;
  itk::Vector<double, 3> translation;
  translation[0] = 3;
  translation[1] = -4;
  translation[2] = 25;

  auto euler = itk::Euler3DTransform<double>::New();
  euler->SetRotation(0.2, -0.4, 0.7);
  euler->SetCenter(center);
  euler->SetTranslation(translation);
  auto versor = itk::VersorRigid3DTransform<double>::New();
  itk::Versor<double> v;
  itk::Vector<double, 3> axis;
  axis[0] = 0.3;
  axis[1] = 0.5;
  axis[2] = -0.8;
  v.Set(axis, 0.9);
  versor->SetRotation(v);
  versor->SetCenter(center);
  versor->SetTranslation(translation);
  auto similarity = itk::Similarity3DTransform<double>::New();
  similarity->SetRotation(v);
  similarity->SetScale(1.3);
  similarity->SetCenter(center);
  similarity->SetTranslation(translation);
  auto shift = itk::TranslationTransform<double, 3>::New();
  shift->SetOffset(translation);
  auto scale = itk::ScaleTransform<double, 3>::New();
  itk::FixedArray<double, 3> factors;
  factors[0] = 1.5;
  factors[1] = 0.5;
  factors[2] = 2.0;
  scale->SetScale(factors);

  const std::vector<std::pair<std::string, itk::TransformBaseTemplate<double>*>> cases = { { "euler", euler },
    { "versor", versor }, { "similarity", similarity }, { "translation", shift }, { "scale", scale } };
  for (const auto& c : cases)
  {
    for (const char* ext : { ".tfm", ".h5" })
    {
      const std::string path = dir.File(c.first + ext);
      SCOPED_TRACE(path);
      auto writer = itk::TransformFileWriterTemplate<double>::New();
      writer->SetInput(c.second);
      writer->SetFileName(path);
      ASSERT_NO_THROW(writer->Update());
      vtkNew<vtkMRMLLinearTransformNode> node;
      std::string error;
      ASSERT_TRUE(ReadInto(node, path, &error)) << error;
      auto* itkTransform = dynamic_cast<itk::Transform<double, 3, 3>*>(c.second);
      ASSERT_NE(itkTransform, nullptr);
      // ITK(p_LPS) = F * FromParent_RAS(F p_LPS)
      for (const auto& pl : { std::array<double, 3>{ 0, 0, 0 }, std::array<double, 3>{ 40, -10, 7 },
             std::array<double, 3>{ -25, 60, -90 } })
      {
        itk::Point<double, 3> p;
        p[0] = pl[0];
        p[1] = pl[1];
        p[2] = pl[2];
        auto q = itkTransform->TransformPoint(p);
        double ras[3], mapped[3], back[3];
        Flip(pl.data(), ras);
        node->GetTransformFromParent()->TransformPoint(ras, mapped);
        Flip(mapped, back);
        for (int a = 0; a < 3; ++a)
        {
          EXPECT_NEAR(back[a], q[a], 1e-9);
        }
      }
    }
  }
}

TEST(TransformStorage, ReadsEveryDocumentedLinearType)
{
  RegisterITKForTests();
  mrmltest::TemporaryDirectory dir;
  const char* classes[] = { "AffineTransform", "MatrixOffsetTransformBase", "Euler3DTransform",
    "CenteredEuler3DTransform", "Rigid3DTransform", "VersorTransform", "VersorRigid3DTransform",
    "QuaternionRigidTransform", "Similarity3DTransform", "ScaleVersor3DTransform", "ScaleSkewVersor3DTransform",
    "ScaleTransform", "ScaleLogarithmicTransform", "CenteredAffineTransform", "TranslationTransform",
    "IdentityTransform" };
  for (const char* className : classes)
  {
    const std::string type = std::string(className) + "_double_3_3";
    SCOPED_TRACE(type);
    itk::LightObject::Pointer object = itk::ObjectFactoryBase::CreateInstance(type.c_str());
    if (object)
    {
      object->UnRegister(); // the factory's extra reference
    }
    auto* transform = dynamic_cast<itk::Transform<double, 3, 3>*>(object.GetPointer());
    if (!transform)
    {
      ADD_FAILURE() << "ITK cannot create " << type;
      continue;
    }
    // Near the identity, away from it in every parameter (only the translation
    // for Rigid3DTransform, whose matrix parameters must stay orthogonal).
    const auto identity = transform->GetParameters();
    auto parameters = identity;
    for (unsigned int i = 0; i < parameters.Size(); ++i)
    {
      parameters[i] += 0.01 * (i + 1);
    }
    try
    {
      transform->SetParameters(parameters);
    }
    catch (const itk::ExceptionObject&)
    {
      parameters = identity;
      for (unsigned int i = parameters.Size() - 3; i < parameters.Size(); ++i)
      {
        parameters[i] += 0.5 * (i + 1);
      }
      transform->SetParameters(parameters);
    }
    auto fixed = transform->GetFixedParameters();
    for (unsigned int i = 0; i < fixed.Size(); ++i)
    {
      fixed[i] = 3.0 * (i + 1);
    }
    transform->SetFixedParameters(fixed);
    const std::string path = dir.File(std::string(className) + ".tfm");
    auto writer = itk::TransformFileWriterTemplate<double>::New();
    writer->SetInput(transform);
    writer->SetFileName(path);
    ASSERT_NO_THROW(writer->Update());
    vtkNew<vtkMRMLLinearTransformNode> node;
    std::string error;
    ASSERT_TRUE(ReadInto(node, path, &error)) << error;
    for (const auto& pl : { std::array<double, 3>{ 0, 0, 0 }, std::array<double, 3>{ 40, -10, 7 },
           std::array<double, 3>{ -25, 60, -90 } })
    {
      itk::Point<double, 3> p;
      p[0] = pl[0];
      p[1] = pl[1];
      p[2] = pl[2];
      auto q = transform->TransformPoint(p);
      double ras[3], mapped[3], back[3];
      Flip(pl.data(), ras);
      node->GetTransformFromParent()->TransformPoint(ras, mapped);
      Flip(mapped, back);
      for (int a = 0; a < 3; ++a)
      {
        EXPECT_NEAR(back[a], q[a], 1e-9);
      }
    }
  }
}

// --- B-spline evaluation ---

TEST(BSplineTransform, AgreesWithITKInsideAndOutsideTheGrid)
{
  RegisterITKForTests();
  const Grid g = MakeGrid(-42.0, 17.5, -60.0, 7, 8, 6, 33.0);
  const std::vector<double> c = RandomCoefficients(g, 6.0, 1);
  auto itkGrid = MakeITKBSpline(g, c);
  vtkNew<vtkLapNavBSplineTransform> ours;
  ASSERT_TRUE(ours->SetGrid(g.Origin, g.Spacing, g.Direction, g.Size));
  ASSERT_TRUE(ours->SetCoefficients(c));

  int inside = 0;
  int outside = 0;
  for (const auto& p : SamplePoints(g, 3000, 2))
  {
    itk::Point<double, 3> ip;
    ip[0] = p[0];
    ip[1] = p[1];
    ip[2] = p[2];
    auto expected = itkGrid->TransformPoint(ip);
    double got[3];
    ours->TransformPoint(p.data(), got);
    const bool moved = std::fabs(expected[0] - p[0]) + std::fabs(expected[1] - p[1]) + std::fabs(expected[2] - p[2]) > 0;
    (moved ? inside : outside)++;
    for (int a = 0; a < 3; ++a)
    {
      ASSERT_NEAR(got[a], expected[a], 1e-9) << "point " << p[0] << " " << p[1] << " " << p[2];
    }
  }
  // Both kinds of points were tried.
  EXPECT_GT(inside, 150);
  EXPECT_GT(outside, 1500);
}

TEST(BSplineTransform, DerivativeMatchesFiniteDifferences)
{
  const Grid g = MakeGrid(0, 0, 0, 6, 6, 6, 20.0);
  vtkNew<vtkLapNavBSplineTransform> t;
  ASSERT_TRUE(t->SetGrid(g.Origin, g.Spacing, g.Direction, g.Size));
  ASSERT_TRUE(t->SetCoefficients(RandomCoefficients(g, 3.0, 3)));
  int checked = 0;
  for (const auto& p : SamplePoints(g, 200, 4))
  {
    double out[3], derivative[3][3];
    t->InternalTransformDerivative(p.data(), out, derivative);
    const double h = 1e-5;
    bool nearBorder = false;
    double numeric[3][3];
    for (int c = 0; c < 3; ++c)
    {
      double plus[3] = { p[0], p[1], p[2] };
      double minus[3] = { p[0], p[1], p[2] };
      plus[c] += h;
      minus[c] -= h;
      double qp[3], qm[3], jp[3][3], jm[3][3];
      t->InternalTransformDerivative(plus, qp, jp);
      t->InternalTransformDerivative(minus, qm, jm);
      for (int r = 0; r < 3; ++r)
      {
        numeric[r][c] = (qp[r] - qm[r]) / (2 * h);
        // The field drops to zero at the support border: skip points beside it.
        nearBorder = nearBorder || std::fabs(jp[r][c] - jm[r][c]) > 1e-3;
      }
    }
    if (nearBorder)
    {
      continue;
    }
    ++checked;
    for (int r = 0; r < 3; ++r)
    {
      for (int c = 0; c < 3; ++c)
      {
        EXPECT_NEAR(derivative[r][c], numeric[r][c], 1e-6);
      }
    }
  }
  EXPECT_GT(checked, 150);
}

TEST(BSplineTransform, ConjugationIsATransformOfTheField)
{
  const Grid g = MakeGrid(-30, -30, -30, 7, 7, 7, 10.0);
  const std::vector<double> c = RandomCoefficients(g, 4.0, 5);
  vtkNew<vtkLapNavBSplineTransform> original;
  ASSERT_TRUE(original->SetGrid(g.Origin, g.Spacing, g.Direction, g.Size));
  ASSERT_TRUE(original->SetCoefficients(c));

  // The LPS/RAS flip and a general affine map (non-orthogonal linear part).
  vtkNew<vtkMatrix4x4> flip;
  flip->SetElement(0, 0, -1);
  flip->SetElement(1, 1, -1);
  vtkNew<vtkMatrix4x4> affine;
  MakeAffine(affine);
  for (vtkMatrix4x4* a : { flip.GetPointer(), affine.GetPointer() })
  {
    vtkNew<vtkLapNavBSplineTransform> conjugated;
    conjugated->DeepCopy(original);
    ASSERT_TRUE(conjugated->Conjugate(a));
    vtkNew<vtkMatrix4x4> inverse;
    vtkMatrix4x4::Invert(a, inverse);
    // T'(q) = A T(A^-1 q) at points around the moved grid.
    for (const auto& p : SamplePoints(g, 500, 6))
    {
      double q4[4] = { p[0], p[1], p[2], 1 };
      double aq[4];
      a->MultiplyPoint(q4, aq); // q = A p, so A^-1 q = p
      double expected4[4], tp[3];
      original->TransformPoint(p.data(), tp);
      const double tp4[4] = { tp[0], tp[1], tp[2], 1 };
      a->MultiplyPoint(tp4, expected4);
      double got[3];
      conjugated->TransformPoint(aq, got);
      for (int r = 0; r < 3; ++r)
      {
        ASSERT_NEAR(got[r], expected4[r], 1e-9);
      }
    }
  }
  // For the flip the grid parameters follow the rule o -> F o, D -> F D, d -> F d, exactly.
  vtkNew<vtkLapNavBSplineTransform> ras;
  ras->DeepCopy(original);
  ASSERT_TRUE(ras->Conjugate(flip));
  double o[3], d[3][3], disp[3];
  ras->GetGridOrigin(o);
  ras->GetGridDirection(d);
  EXPECT_EQ(o[0], -g.Origin[0]);
  EXPECT_EQ(o[1], -g.Origin[1]);
  EXPECT_EQ(o[2], g.Origin[2]);
  for (int b = 0; b < 3; ++b)
  {
    EXPECT_EQ(d[0][b], -g.Direction[0][b]);
    EXPECT_EQ(d[1][b], -g.Direction[1][b]);
    EXPECT_EQ(d[2][b], g.Direction[2][b]);
  }
  ASSERT_TRUE(ras->GetDisplacementAt(2, 3, 4, disp));
  const size_t n = 7 * 7 * 7;
  const size_t index = 2 + 7 * (3 + 7 * 4);
  EXPECT_EQ(disp[0], -c[index]);
  EXPECT_EQ(disp[1], -c[n + index]);
  EXPECT_EQ(disp[2], c[2 * n + index]);
}

TEST(BSplineTransform, LPSFileReadAsRASAgreesWithITK)
{
  RegisterITKForTests();
  mrmltest::TemporaryDirectory dir;
  const Grid g = MakeGrid(-50.0, -35.0, 20.0, 8, 7, 9, -48.0);
  const std::vector<double> c = RandomCoefficients(g, 5.0, 7);
  auto itkGrid = MakeITKBSpline(g, c);
  auto writer = itk::TransformFileWriterTemplate<double>::New();
  writer->SetInput(itkGrid);
  writer->SetFileName(dir.File("registration.tfm"));
  ASSERT_NO_THROW(writer->Update());

  vtkNew<vtkMRMLBSplineTransformNode> node;
  std::string error;
  ASSERT_TRUE(ReadInto(node, dir.File("registration.tfm"), &error)) << error;
  // An ITK registration result is a resampling transform: from parent.
  EXPECT_TRUE(node->GetGridIsTransformFromParent());
  int moved = 0;
  for (const auto& p : SamplePoints(g, 2000, 8))
  {
    itk::Point<double, 3> ip;
    ip[0] = p[0];
    ip[1] = p[1];
    ip[2] = p[2];
    auto expected = itkGrid->TransformPoint(ip);
    double ras[3], mapped[3], lps[3];
    Flip(p.data(), ras);
    node->GetTransformFromParent()->TransformPoint(ras, mapped);
    Flip(mapped, lps);
    moved += (std::fabs(expected[0] - p[0]) > 1e-3) ? 1 : 0;
    for (int a = 0; a < 3; ++a)
    {
      ASSERT_NEAR(lps[a], expected[a], 1e-9);
    }
  }
  EXPECT_GT(moved, 150);
}

TEST(BSplineTransform, RoundTripThroughH5AndTfm)
{
  mrmltest::TemporaryDirectory dir;
  const Grid g = MakeGrid(-20.5, 3.25, -70.0, 6, 9, 7, 71.0);
  const std::vector<double> c = RandomCoefficients(g, 4.0, 9);
  for (bool fromParent : { false, true })
  {
    for (const char* ext : { ".h5", ".tfm" })
    {
      const std::string path = dir.File(std::string(fromParent ? "from" : "to") + ext);
      SCOPED_TRACE(path);
      vtkNew<vtkMRMLBSplineTransformNode> out;
      SetNodeGrid(out, g, c, fromParent);
      ASSERT_TRUE(WriteFrom(out, path));
      vtkNew<vtkMRMLBSplineTransformNode> in;
      std::string error;
      ASSERT_TRUE(ReadInto(in, path, &error)) << error;
      EXPECT_EQ(in->GetGridIsTransformFromParent(), fromParent);
      double o[3], s[3], d[3][3];
      int n[3];
      in->GetGridOrigin(o);
      in->GetGridSpacing(s);
      in->GetGridDirection(d);
      in->GetGridSize(n);
      for (int a = 0; a < 3; ++a)
      {
        EXPECT_EQ(o[a], g.Origin[a]);
        EXPECT_EQ(s[a], g.Spacing[a]);
        EXPECT_EQ(n[a], g.Size[a]);
        for (int b = 0; b < 3; ++b)
        {
          EXPECT_EQ(d[a][b], g.Direction[a][b]);
        }
      }
      EXPECT_EQ(in->GetCoefficients(), c);
    }
  }
  // Slicer's class names tell the sense of the stored grid.
  const std::string toText = mrmltest::ReadFile(dir.File("to.tfm"));
  const std::string fromText = mrmltest::ReadFile(dir.File("from.tfm"));
  EXPECT_NE(toText.find("Transform: InverseBSplineTransform_double_3_3"), std::string::npos);
  EXPECT_NE(fromText.find("Transform: BSplineTransform_double_3_3"), std::string::npos);
  EXPECT_EQ(fromText.find("Inverse"), std::string::npos);
}

TEST(BSplineTransform, InverseOfAFromParentGridUndoesIt)
{
  const Grid g = MakeGrid(-60, -60, -60, 9, 9, 9, 15.0);
  vtkNew<vtkMRMLBSplineTransformNode> node;
  // Small displacements keep the field invertible.
  SetNodeGrid(node, g, RandomCoefficients(g, 1.5, 11), true);
  vtkAbstractTransform* toParent = node->GetTransformToParent();
  vtkAbstractTransform* fromParent = node->GetTransformFromParent();
  ASSERT_NE(toParent, fromParent);
  ErrorCatcher errors;
  errors.Watch(toParent);
  std::mt19937 rng(12);
  int moved = 0;
  for (int i = 0; i < 500; ++i)
  {
    // Points well inside the support.
    double c[3];
    for (int a = 0; a < 3; ++a)
    {
      std::uniform_real_distribution<double> u(2.0, g.Size[a] - 3.0);
      c[a] = u(rng) * g.Spacing[a];
    }
    double p[3];
    for (int r = 0; r < 3; ++r)
    {
      p[r] = g.Origin[r] + g.Direction[r][0] * c[0] + g.Direction[r][1] * c[1] + g.Direction[r][2] * c[2];
    }
    double q[3], back[3];
    toParent->TransformPoint(p, q);
    fromParent->TransformPoint(q, back);
    moved += (std::fabs(q[0] - p[0]) + std::fabs(q[1] - p[1]) + std::fabs(q[2] - p[2]) > 1e-2) ? 1 : 0;
    for (int a = 0; a < 3; ++a)
    {
      ASSERT_NEAR(back[a], p[a], 1e-6);
    }
    // Float points go through double, so they meet the same tolerance in float.
    float pf[3] = { static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]) };
    float qf[3];
    toParent->TransformPoint(pf, qf);
    for (int a = 0; a < 3; ++a)
    {
      EXPECT_NEAR(qf[a], q[a], 1e-4);
    }
  }
  EXPECT_GT(moved, 400);
  EXPECT_EQ(errors.Count, 0); // Newton's method always converged
}

// --- the node ---

TEST(BSplineTransformNode, RefusesBadGridsAndFiresModified)
{
  vtkNew<vtkMRMLBSplineTransformNode> node;
  EXPECT_FALSE(node->HasDataToStore());
  const Grid g = MakeGrid(0, 0, 0, 5, 5, 5, 0);
  int small[3] = { 5, 3, 5 };
  try
  {
    node->SetGrid(g.Origin, g.Spacing, g.Direction, small);
    FAIL() << "a 5x3x5 grid was accepted";
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("at least 4 control points"), std::string::npos) << e.what();
  }
  int huge[3] = { 1000, 1000, 1000 };
  EXPECT_THROW(node->SetGrid(g.Origin, g.Spacing, g.Direction, huge), std::invalid_argument);
  EXPECT_FALSE(node->HasDataToStore());

  node->SetGrid(g.Origin, g.Spacing, g.Direction, g.Size);
  EXPECT_TRUE(node->HasDataToStore());
  EXPECT_EQ(node->GetNumberOfControlPoints(), 125);
  EXPECT_EQ(node->GetCoefficients().size(), 375u);
  EXPECT_THROW(node->SetCoefficients(std::vector<double>(374, 0.0)), std::invalid_argument);
  EXPECT_THROW(node->SetDisplacementAt(5, 0, 0, 1, 2, 3), std::invalid_argument);
  EXPECT_THROW(node->SetDisplacementAt(1, 1, 1, NAN, 0, 0), std::invalid_argument);

  int modified = 0;
  vtkNew<vtkCallbackCommand> cb;
  cb->SetClientData(&modified);
  cb->SetCallback([](vtkObject*, unsigned long, void* clientData, void*) { ++*static_cast<int*>(clientData); });
  node->AddObserver(vtkCommand::ModifiedEvent, cb);
  node->SetDisplacementAt(2, 2, 2, 1.0, -2.0, 0.5);
  EXPECT_EQ(modified, 1);
  double d[3];
  ASSERT_TRUE(node->GetDisplacementAt(2, 2, 2, d));
  EXPECT_EQ(d[0], 1.0);
  EXPECT_EQ(d[1], -2.0);
  EXPECT_EQ(d[2], 0.5);
  // x block, then y, then z, i fastest.
  const size_t index = 2 + 5 * (2 + 5 * 2);
  EXPECT_EQ(node->GetCoefficients()[index], 1.0);
  EXPECT_EQ(node->GetCoefficients()[125 + index], -2.0);
  EXPECT_EQ(node->GetCoefficients()[250 + index], 0.5);
  node->SetGridIsTransformFromParent(true);
  EXPECT_EQ(modified, 2);
  node->SetGridIsTransformFromParent(true);
  EXPECT_EQ(modified, 2);

  // Copy is deep.
  vtkNew<vtkMRMLBSplineTransformNode> copy;
  copy->Copy(node);
  node->SetDisplacementAt(2, 2, 2, 0, 0, 0);
  ASSERT_TRUE(copy->GetDisplacementAt(2, 2, 2, d));
  EXPECT_EQ(d[0], 1.0);
  EXPECT_TRUE(copy->GetGridIsTransformFromParent());
}

TEST(BSplineTransformNode, HardensOnlyUnderTheIdentity)
{
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLLinearTransformNode> parent;
  scene->AddNode(parent);
  vtkNew<vtkMRMLBSplineTransformNode> grid;
  scene->AddNode(grid);
  const Grid g = MakeGrid(-20, -20, -20, 6, 6, 6, 0);
  SetNodeGrid(grid, g, RandomCoefficients(g, 2.0, 13), false);
  const std::vector<double> before = grid->GetCoefficients();
  ASSERT_TRUE(grid->SetAndObserveTransformNodeID(parent->GetID()));

  vtkNew<vtkMatrix4x4> shift;
  shift->SetElement(0, 3, 5.0);
  parent->SetMatrixTransformToParent(shift);
  ErrorCatcher errors;
  errors.Watch(grid);
  EXPECT_FALSE(grid->HardenTransform());
  EXPECT_EQ(errors.Count, 1);
  EXPECT_EQ(grid->GetParentTransformNode(), parent.GetPointer());
  EXPECT_EQ(grid->GetCoefficients(), before);

  vtkNew<vtkTransform> rotation;
  rotation->RotateZ(10);
  grid->ApplyTransform(rotation);
  EXPECT_EQ(errors.Count, 2);
  EXPECT_EQ(grid->GetCoefficients(), before);

  vtkNew<vtkMatrix4x4> identity;
  parent->SetMatrixTransformToParent(identity);
  EXPECT_TRUE(grid->HardenTransform());
  EXPECT_EQ(grid->GetParentTransformNode(), nullptr);
  EXPECT_EQ(grid->GetCoefficients(), before);
}

// --- scenes ---

TEST(TransformStorage, SceneWithABSplineBetweenLinearTransformsRoundTrips)
{
  for (bool fromParent : { false, true })
  {
    SCOPED_TRACE(fromParent ? "grid from parent" : "grid to parent");
    mrmltest::TemporaryDirectory dir;
    std::vector<std::array<double, 3>> points;
    std::vector<std::array<double, 3>> worldBefore;
    {
      vtkNew<vtkMRMLScene> scene;
      vtkNew<vtkMRMLLinearTransformNode> top;
      top->SetName("PatientToRAS");
      vtkNew<vtkTransform> t;
      t->Translate(10, -5, 3);
      t->RotateY(25);
      top->SetMatrixTransformToParent(t->GetMatrix());
      scene->AddNode(top);
      vtkNew<vtkMRMLBSplineTransformNode> warp;
      warp->SetName("Deformation");
      const Grid g = MakeGrid(-70, -70, -70, 9, 9, 9, 12.0);
      SetNodeGrid(warp, g, RandomCoefficients(g, 2.0, 14), fromParent);
      scene->AddNode(warp);
      ASSERT_TRUE(warp->SetAndObserveTransformNodeID(top->GetID()));
      vtkNew<vtkMRMLLinearTransformNode> bottom;
      bottom->SetName("ModelToPatient");
      vtkNew<vtkTransform> b;
      b->Translate(2, 4, -6);
      b->RotateX(-15);
      bottom->SetMatrixTransformToParent(b->GetMatrix());
      scene->AddNode(bottom);
      ASSERT_TRUE(bottom->SetAndObserveTransformNodeID(warp->GetID()));

      vtkNew<vtkGeneralTransform> toWorld;
      bottom->GetTransformToWorld(toWorld);
      vtkNew<vtkMatrix4x4> linearOnly;
      vtkMatrix4x4::Multiply4x4(t->GetMatrix(), b->GetMatrix(), linearOnly);
      std::mt19937 rng(15);
      std::uniform_real_distribution<double> u(-30, 30);
      double largest = 0;
      for (int i = 0; i < 200; ++i)
      {
        std::array<double, 3> p = { u(rng), u(rng), u(rng) };
        std::array<double, 3> w;
        toWorld->TransformPoint(p.data(), w.data());
        double p4[4] = { p[0], p[1], p[2], 1 }, l4[4];
        linearOnly->MultiplyPoint(p4, l4);
        largest = std::max(largest, std::fabs(w[0] - l4[0]) + std::fabs(w[1] - l4[1]) + std::fabs(w[2] - l4[2]));
        points.push_back(p);
        worldBefore.push_back(w);
      }
      EXPECT_GT(largest, 0.5); // the grid does deform these points
      ASSERT_TRUE(scene->Commit(dir.File("scene.mrml"))) << scene->GetErrorMessage();
    }
    const std::string xml = mrmltest::ReadFile(dir.File("scene.mrml"));
    EXPECT_NE(xml.find("<BSplineTransform"), std::string::npos);
    EXPECT_NE(xml.find("<TransformStorage"), std::string::npos);
    EXPECT_TRUE(std::filesystem::exists(dir.File("Deformation.h5")));

    vtkNew<vtkMRMLScene> loaded;
    ASSERT_TRUE(loaded->Connect(dir.File("scene.mrml"))) << loaded->GetErrorMessage();
    auto* warp = vtkMRMLBSplineTransformNode::SafeDownCast(loaded->GetFirstNodeByName("Deformation"));
    auto* bottom = vtkMRMLLinearTransformNode::SafeDownCast(loaded->GetFirstNodeByName("ModelToPatient"));
    ASSERT_NE(warp, nullptr);
    ASSERT_NE(bottom, nullptr);
    EXPECT_EQ(warp->GetGridIsTransformFromParent(), fromParent);
    EXPECT_EQ(bottom->GetParentTransformNode(), warp);
    vtkNew<vtkGeneralTransform> toWorld;
    bottom->GetTransformToWorld(toWorld);
    for (size_t i = 0; i < points.size(); ++i)
    {
      double w[3];
      toWorld->TransformPoint(points[i].data(), w);
      for (int a = 0; a < 3; ++a)
      {
        ASSERT_NEAR(w[a], worldBefore[i][a], 1e-6);
      }
    }
  }
}

// --- broken files ---

TEST(TransformStorage, RefusesBrokenFilesAndKeepsTheNode)
{
  const std::string affine12 = "Parameters: 1 0 0 0 1 0 0 0 1 5 6 7\nFixedParameters: 0 0 0\n";
  const std::string header = "#Insight Transform File V1.0\n#Transform 0\n";
  auto bspline = [](const std::string& fixed, int count, const std::string& extra) {
    std::string params = "Parameters:";
    for (int i = 0; i < count; ++i)
    {
      params += " 0.5";
    }
    return "#Insight Transform File V1.0\nTransform: BSplineTransform_double_3_3\n" + params + extra +
      "\nFixedParameters: " + fixed + "\n";
  };
  const std::string grid4 = "4 4 4 0 0 0 10 10 10 1 0 0 0 1 0 0 0 1";
  struct Case
  {
    const char* File;
    std::string Content; // "" with Create false: no file at all
    bool IntoBSpline;
    const char* Phrase;
    bool Create;
  };
  const std::vector<Case> cases = {
    { "missing.h5", "", false, "does not exist", false },
    { "empty.tfm", "", false, "no 'Transform:' line", true },
    { "garbage.tfm", "hello world\n", false, "expected 'Name: value'", true },
    { "unsupported.tfm", header + "Transform: DisplacementFieldTransform_double_3_3\n" + affine12, false,
      "unsupported transform type 'DisplacementFieldTransform_double_3_3'", true },
    { "twod.tfm", header + "Transform: AffineTransform_double_2_2\nParameters: 1 0 0 1 0 0\nFixedParameters: 0 0\n",
      false, "only 3-D transforms", true },
    { "nan.tfm", header + "Transform: AffineTransform_double_3_3\nParameters: 1 0 0 0 nan 0 0 0 1 5 6 7\nFixedParameters: 0 0 0\n",
      false, "not a finite number", true },
    { "overflow.tfm",
      header + "Transform: AffineTransform_double_3_3\nParameters: 1 0 0 0 1e999 0 0 0 1 5 6 7\nFixedParameters: 0 0 0\n",
      false, "not a finite number", true },
    { "tiny.tfm", header + "Transform: AffineTransform_double_3_3\nParameters: 1 0 0 0 1 1e-320 0 0 1 5 6 7\nFixedParameters: 0 0 0\n",
      false, "too small for ITK's text reader", true },
    { "underflow.tfm", header + "Transform: AffineTransform_double_3_3\nParameters: 1 0 0 0 1 0 0 0 1 5 6 7\nFixedParameters: 0 3e-400 0\n",
      false, "too small for ITK's text reader", true },
    { "UPPER.TFM", header + "Transform: AffineTransform_double_3_3\n" + affine12, false,
      "need a lower-case extension", true },
    { "word.tfm", header + "Transform: AffineTransform_double_3_3\nParameters: 1 0 0 0 one 0 0 0 1 5 6 7\nFixedParameters: 0 0 0\n",
      false, "is not a number", true },
    { "singular.tfm", header + "Transform: AffineTransform_double_3_3\nParameters: 1 2 3 2 4 6 0 0 1 5 6 7\nFixedParameters: 0 0 0\n",
      false, "singular", true },
    { "count.tfm", header + "Transform: AffineTransform_double_3_3\nParameters: 1 0 0 0 1 0 0 0 1 5 6\nFixedParameters: 0 0 0\n",
      false, "has 12 parameters and 3 fixed parameters; the file gives 11 and 3", true },
    { "nofixed.tfm", header + "Transform: AffineTransform_double_3_3\nParameters: 1 0 0 0 1 0 0 0 1 5 6 7\n", false,
      "has no FixedParameters", true },
    { "two.tfm", header + "Transform: AffineTransform_double_3_3\n" + affine12 + "Transform: AffineTransform_double_3_3\n" + affine12,
      false, "holds 2 transforms", true },
    { "component.tfm", header + "Transform: CompositeTransform_double_3_3\nComponentTransformFile: other.tfm\n", false,
      "ComponentTransformFile", true },
    { "huge.tfm", bspline("100000 100000 100000 0 0 0 1 1 1 1 0 0 0 1 0 0 0 1", 3, ""), true, "too large", true },
    { "bsplinecount.tfm", bspline(grid4, 100, ""), true, "needs 192 parameters; the file gives 100", true },
    { "bsplinesmall.tfm", bspline("4 3 4 0 0 0 10 10 10 1 0 0 0 1 0 0 0 1", 144, ""), true, "at least 4 control points",
      true },
    { "bsplinespacing.tfm", bspline("4 4 4 0 0 0 10 0 10 1 0 0 0 1 0 0 0 1", 192, ""), true, "not a positive number",
      true },
    { "bsplinedirection.tfm", bspline("4 4 4 0 0 0 10 10 10 1 0 0 1 0 0 0 0 1", 192, ""), true, "singular", true },
    { "bsplinenan.tfm", bspline(grid4, 191, " nan"), true, "not a finite number", true },
    { "bspline-into-linear.tfm", bspline(grid4, 192, ""), false, "cannot be read into a linear transform node", true },
    { "linear-into-bspline.tfm", header + "Transform: AffineTransform_double_3_3\n" + affine12, true,
      "cannot be read into a B-spline transform node", true },
    { "text.h5", "#Insight Transform File V1.0\n", false, "not an HDF5 file", true },
    { "fiverows.4x4", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n0 0 0 1\n", false, "expected 4 rows of 4 numbers", true },
    { "threecols.txt", "1 0 0\n0 1 0\n0 0 1\n", false, "expected 4 rows of 4 numbers", true },
    { "threerows.4x4", "1 0 0 0\n0 1 0 0\n0 0 0 1\n", false, "expected 4 rows of 4 numbers", true },
    { "plainnan.4x4", "1 0 0 0\n0 1 0 nan\n0 0 1 0\n0 0 0 1\n", false, "not a finite number", true },
    { "plainrow.4x4", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n", false, "last row must be 0 0 0 1", true },
    { "plainsingular.4x4", "1 0 0 0\n0 0 0 0\n0 0 1 0\n0 0 0 1\n", false, "singular", true },
    { "plaininbspline.4x4", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", true, "cannot be read into a B-spline transform node",
      true },
  };
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMatrix4x4> initial;
  MakeAffine(initial);
  const Grid g = MakeGrid(0, 0, 0, 5, 5, 5, 10);
  const std::vector<double> initialCoefficients = RandomCoefficients(g, 1.0, 16);
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.File);
    const std::string path = dir.File(c.File);
    if (c.Create)
    {
      mrmltest::WriteFile(path, c.Content);
    }
    vtkNew<vtkMRMLLinearTransformNode> linear;
    linear->SetMatrixTransformToParent(initial);
    vtkNew<vtkMRMLBSplineTransformNode> grid;
    SetNodeGrid(grid, g, initialCoefficients, false);
    std::string error;
    EXPECT_FALSE(ReadInto(c.IntoBSpline ? static_cast<vtkMRMLNode*>(grid) : linear, path, &error));
    EXPECT_NE(error.find(c.Phrase), std::string::npos) << "message: " << error;
    EXPECT_NE(error.find(c.File), std::string::npos) << "message: " << error;
    ExpectMatrixNear(linear->GetMatrixTransformToParent(), initial, 0);
    EXPECT_EQ(grid->GetCoefficients(), initialCoefficients);
    EXPECT_FALSE(grid->GetGridIsTransformFromParent());
  }
}

TEST(TransformStorage, RefusesHostileHDF5Files)
{
  mrmltest::TemporaryDirectory dir;
  const std::vector<double> affine = { 1, 0, 0, 0, 1, 0, 0, 0, 1, 5, 6, 7 };
  std::vector<double> nanAffine = affine;
  nanAffine[4] = NAN;
  const std::vector<double> zero3 = { 0, 0, 0 };
  const std::vector<double> grid4 = { 4, 4, 4, 0, 0, 0, 10, 10, 10, 1, 0, 0, 0, 1, 0, 0, 0, 1 };
  const std::vector<double> gridHuge = { 5000, 5000, 5000, 0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1 };
  struct Case
  {
    const char* File;
    const char* Type;
    std::vector<double> Fixed;
    hsize_t Declared;
    const std::vector<double>* Values;
    bool IntoBSpline;
    const char* Phrase;
  };
  const std::vector<Case> cases = {
    // 10^10 parameters declared in a file of a few kilobytes: refused before any allocation.
    { "declared.h5", "AffineTransform_double_3_3", zero3, 10000000000ull, nullptr, false,
      "declares 10000000000 parameters" },
    { "hugegrid.h5", "BSplineTransform_double_3_3", gridHuge, 3, nullptr, true, "too large" },
    { "gridcount.h5", "BSplineTransform_double_3_3", grid4, 191, nullptr, true, "needs 192 parameters" },
    { "nan.h5", "AffineTransform_double_3_3", zero3, 12, &nanAffine, false, "not a finite number" },
    { "type.h5", "ThinPlateSplineKernelTransform_double_3_3", zero3, 12, &affine, false,
      "unsupported transform type 'ThinPlateSplineKernelTransform_double_3_3'" },
  };
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.File);
    const std::string path = dir.File(c.File);
    WriteHDF5Transform(path, c.Type, c.Fixed, c.Declared, c.Values);
    EXPECT_LT(std::filesystem::file_size(path), 100000u);
    vtkNew<vtkMRMLLinearTransformNode> linear;
    vtkNew<vtkMRMLBSplineTransformNode> grid;
    std::string error;
    EXPECT_FALSE(ReadInto(c.IntoBSpline ? static_cast<vtkMRMLNode*>(grid) : linear, path, &error));
    EXPECT_NE(error.find(c.Phrase), std::string::npos) << "message: " << error;
    EXPECT_FALSE(grid->GetGridTransform()->HasGrid());
  }
  // The helper itself writes files the reader takes.
  WriteHDF5Transform(dir.File("good.h5"), "AffineTransform_double_3_3", zero3, 12, &affine);
  vtkNew<vtkMRMLLinearTransformNode> node;
  std::string error;
  ASSERT_TRUE(ReadInto(node, dir.File("good.h5"), &error)) << error;
  // From parent x -> x + (5,6,7) in LPS is to parent x -> x - (-5,-6,7) in RAS.
  EXPECT_NEAR(node->GetMatrixTransformToParent()->GetElement(0, 3), 5, 1e-12);
  EXPECT_NEAR(node->GetMatrixTransformToParent()->GetElement(1, 3), 6, 1e-12);
  EXPECT_NEAR(node->GetMatrixTransformToParent()->GetElement(2, 3), -7, 1e-12);
}

TEST(TransformStorage, RefusesTruncatedFiles)
{
  mrmltest::TemporaryDirectory dir;
  const Grid g = MakeGrid(-20, -20, -20, 8, 8, 8, 30);
  vtkNew<vtkMRMLBSplineTransformNode> node;
  SetNodeGrid(node, g, RandomCoefficients(g, 2.0, 17), false);
  for (const char* name : { "cut.tfm", "cut.h5" })
  {
    SCOPED_TRACE(name);
    ASSERT_TRUE(WriteFrom(node, dir.File(name)));
    const std::string full = mrmltest::ReadFile(dir.File(name));
    mrmltest::WriteFile(dir.File(name), full.substr(0, full.size() / 2));
    vtkNew<vtkMRMLBSplineTransformNode> in;
    std::string error;
    EXPECT_FALSE(ReadInto(in, dir.File(name), &error));
    EXPECT_FALSE(error.empty());
    EXPECT_FALSE(in->GetGridTransform()->HasGrid()) << error;
  }
  // The text file lost the end of its Parameters line and its FixedParameters.
  std::string error;
  vtkNew<vtkMRMLBSplineTransformNode> in;
  ReadInto(in, dir.File("cut.tfm"), &error);
  EXPECT_NE(error.find("has no FixedParameters"), std::string::npos) << error;
}

TEST(TransformStorage, StorageNodeAttributes)
{
  vtkNew<vtkMRMLTransformStorageNode> storage;
  EXPECT_STREQ(storage->GetNodeTagName(), "TransformStorage");
  EXPECT_EQ(storage->GetDefaultWriteFileExtension(), ".h5");
  const char* atts[] = { "fileName", "a.txt", "plainMatrixCoordinateSystem", "LPS", "plainMatrixText", "true", nullptr,
    nullptr };
  storage->ReadXMLAttributes(atts);
  EXPECT_EQ(storage->GetPlainMatrixCoordinateSystem(), vtkMRMLTransformStorageNode::CoordinateSystemLPS);
  EXPECT_TRUE(storage->GetPlainMatrixText());
  std::ostringstream xml;
  storage->WriteXML(xml, 0);
  EXPECT_NE(xml.str().find("plainMatrixCoordinateSystem=\"LPS\""), std::string::npos);
  vtkNew<vtkMRMLTransformStorageNode> copy;
  copy->Copy(storage);
  EXPECT_EQ(copy->GetPlainMatrixCoordinateSystem(), vtkMRMLTransformStorageNode::CoordinateSystemLPS);
  const char* bad[] = { "plainMatrixCoordinateSystem", "XYZ", nullptr, nullptr };
  try
  {
    storage->ReadXMLAttributes(bad);
    FAIL() << "XYZ was accepted";
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("expected RAS or LPS"), std::string::npos);
  }
  EXPECT_EQ(vtkMRMLScene::GetClassNameByTag("BSplineTransform"), "vtkMRMLBSplineTransformNode");
  EXPECT_EQ(vtkMRMLScene::GetClassNameByTag("TransformStorage"), "vtkMRMLTransformStorageNode");
}
