#include "OffScreenPicture.h"

#include <vtkActor.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSphereSource.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace
{
std::filesystem::path TemporaryPng(const char* name)
{
  return std::filesystem::temp_directory_path() / (std::string("lapnav-") + name + "-" +
    std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + ".png");
}
} // namespace

// A red sphere in the middle of a white picture: the centre pixel is red, a
// corner pixel white, and the file has the size asked for.
TEST(OffScreenPicture, RendersAndWritesPng)
{
  std::string why;
  if (!lapnav::pictures::OffScreenRenderingAvailable(&why))
  {
    EXPECT_NE(why.find("xvfb-run"), std::string::npos) << why;
    EXPECT_THROW(lapnav::pictures::NewOffScreenWindow(64, 64), std::runtime_error);
    GTEST_SKIP() << why;
  }
  auto window = lapnav::pictures::NewOffScreenWindow(120, 80);
  vtkNew<vtkSphereSource> sphere;
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(sphere->GetOutputPort());
  vtkNew<vtkActor> actor;
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(1, 0, 0);
  actor->GetProperty()->SetLighting(false);
  vtkRenderer* renderer = lapnav::pictures::FirstRenderer(window);
  ASSERT_NE(renderer, nullptr);
  renderer->AddActor(actor);
  renderer->ResetCamera();
  const auto path = TemporaryPng("sphere");
  lapnav::pictures::WritePng(window, path.string());

  vtkNew<vtkPNGReader> reader;
  reader->SetFileName(path.string().c_str());
  reader->Update();
  vtkImageData* image = reader->GetOutput();
  int dims[3];
  image->GetDimensions(dims);
  EXPECT_EQ(dims[0], 120);
  EXPECT_EQ(dims[1], 80);
  auto pixel = [&](int x, int y, int c) { return image->GetScalarComponentAsDouble(x, y, 0, c); };
  EXPECT_GT(pixel(60, 40, 0), 200);
  EXPECT_LT(pixel(60, 40, 1), 60);
  EXPECT_GT(pixel(2, 2, 1), 240);
  std::filesystem::remove(path);
}

TEST(OffScreenPicture, RefusesAbsurdSizesAndMissingFolders)
{
  if (!lapnav::pictures::OffScreenRenderingAvailable())
  {
    GTEST_SKIP() << "no display";
  }
  EXPECT_THROW(lapnav::pictures::NewOffScreenWindow(100000, 10), std::runtime_error);
  auto window = lapnav::pictures::NewOffScreenWindow(32, 32);
  try
  {
    lapnav::pictures::WritePng(window, "/nonexistent-folder-for-lapnav/p.png");
    FAIL() << "expected a refusal";
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("cannot write the picture"), std::string::npos) << e.what();
  }
}

TEST(OffScreenPicture, NoDisplayIsAClearRefusal)
{
  const char* saved = std::getenv("DISPLAY");
  std::string keep = saved ? saved : "";
  ::unsetenv("DISPLAY");
  std::string why;
  // The first check of the process may already have been cached as reachable;
  // an unset DISPLAY is refused before the cache is consulted.
  EXPECT_FALSE(lapnav::pictures::OffScreenRenderingAvailable(&why));
  EXPECT_NE(why.find("DISPLAY is not set"), std::string::npos) << why;
  if (saved)
  {
    ::setenv("DISPLAY", keep.c_str(), 1);
  }
}
