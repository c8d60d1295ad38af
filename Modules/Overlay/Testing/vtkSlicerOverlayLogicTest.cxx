// The Overlay module logic on a small scene: a sphere "organ" under a linear
// transform, targets behind and in front of it, fiducials, and bad input.
#include "vtkSlicerOverlayLogic.h"

#include "OffScreenPicture.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"

#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkSphereSource.h>

#include <gtest/gtest.h>

#include <cstdlib>

namespace
{
class OverlayLogic : public ::testing::Test
{
protected:
  void SetUp() override
  {
    std::string why;
    if (!lapnav::pictures::OffScreenRenderingAvailable(&why))
    {
      GTEST_SKIP() << why;
    }
    // The organ is a sphere at the origin moved to (0, 0, 100) by a transform.
    vtkNew<vtkSphereSource> sphere;
    sphere->SetRadius(10.0);
    sphere->SetThetaResolution(40);
    sphere->SetPhiResolution(40);
    sphere->Update();
    auto* model = vtkMRMLModelNode::SafeDownCast(this->Scene->AddNewNodeByClass("vtkMRMLModelNode", "Kidney"));
    model->SetAndObservePolyData(sphere->GetOutput());
    model->CreateDefaultDisplayNodes();
    model->GetDisplayNode()->SetColor(0.9, 0.5, 0.4);
    model->GetDisplayNode()->SetOpacity(0.4);
    auto* transform = vtkMRMLLinearTransformNode::SafeDownCast(
      this->Scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "ModelToWorld"));
    vtkNew<vtkMatrix4x4> m;
    m->SetElement(2, 3, 100.0);
    transform->SetMatrixTransformToParent(m);
    model->SetAndObserveTransformNodeID(transform->GetID());
    auto* targets =
      vtkMRMLMarkupsFiducialNode::SafeDownCast(this->Scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Targets"));
    const double behind[3] = { 4.0, 0.0, 105.0 };
    const double front[3] = { -4.0, 0.0, 85.0 };
    targets->AddControlPoint(behind, "tumour");
    targets->AddControlPoint(front, "front");
    auto* fiducials = vtkMRMLMarkupsFiducialNode::SafeDownCast(
      this->Scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Artificial fiducials"));
    const double beside[3] = { 20.0, 8.0, 100.0 };
    fiducials->AddControlPoint(beside, "F1");
    this->Options.Overlay.Camera.Intrinsics << 800, 0, 320, 0, 800, 240, 0, 0, 1;
  }

  vtkNew<vtkMRMLScene> Scene;
  vtkNew<vtkSlicerOverlayLogic> Logic;
  vtkSlicerOverlayLogic::Options Options;
};
} // namespace

TEST_F(OverlayLogic, DrawsModelsAndMarksHiddenTargets)
{
  const auto frame = lapnav::reconstruction::MakeImage(640, 480, 3, 30);
  const vtkSlicerOverlayLogic::Result r =
    this->Logic->RenderOverlay(this->Scene, frame, Eigen::Matrix4d::Identity(), this->Options);
  if (const char* folder = std::getenv("LAPNAV_TEST_PICTURES"))
  {
    lapnav::reconstruction::WriteImage(r.Overlay.Picture, std::string(folder) + "/overlay_hidden_targets.png");
  }
  ASSERT_EQ(r.ModelNames.size(), 1u);
  EXPECT_EQ(r.ModelNames[0], "Kidney");
  ASSERT_EQ(r.Markers.size(), 3u);
  EXPECT_EQ(r.Markers[0].Label, "tumour");
  EXPECT_FALSE(r.Markers[0].State.Visible);
  EXPECT_TRUE(r.Markers[1].State.Visible);
  EXPECT_TRUE(r.Markers[2].Fiducial);
  EXPECT_FALSE(r.Markers[0].Fiducial);
  // The fiducial at x = 20 mm, 100 mm deep: pixel 320 + 800 * 0.2 = 480.
  EXPECT_NEAR(r.Markers[2].State.Pixel.x(), 480.0, 1e-9);
  // A sphere of radius 10 at 100 mm covers about pi (80 px)^2 pixels.
  EXPECT_NEAR(r.Overlay.CoveredPixels[0], M_PI * 80.0 * 80.0, 0.05 * M_PI * 80.0 * 80.0);
  // Moving the camera 50 mm back shrinks the disc by (100/150)^2.
  Eigen::Matrix4d back = Eigen::Matrix4d::Identity();
  back(2, 3) = -50.0;
  const vtkSlicerOverlayLogic::Result far = this->Logic->RenderOverlay(this->Scene, frame, back, this->Options);
  EXPECT_NEAR(static_cast<double>(far.Overlay.CoveredPixels[0]) / r.Overlay.CoveredPixels[0], 4.0 / 9.0, 0.03);
}

TEST_F(OverlayLogic, RefusesBadInput)
{
  const auto frame = lapnav::reconstruction::MakeImage(640, 480, 3, 30);
  Eigen::Matrix4d scaled = 2.0 * Eigen::Matrix4d::Identity();
  scaled(3, 3) = 1.0;
  try
  {
    this->Logic->RenderOverlay(this->Scene, frame, scaled, this->Options);
    ADD_FAILURE() << "no exception for a scaled camera pose";
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("not a rigid"), std::string::npos) << e.what();
  }
  this->Options.NodeIDs = { "vtkMRMLModelNode999" };
  try
  {
    this->Logic->RenderOverlay(this->Scene, frame, Eigen::Matrix4d::Identity(), this->Options);
    ADD_FAILURE() << "no exception for an unknown node";
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("no node 'vtkMRMLModelNode999'"), std::string::npos) << e.what();
  }
  vtkNew<vtkMRMLScene> empty;
  this->Options.NodeIDs.clear();
  try
  {
    this->Logic->RenderOverlay(empty, frame, Eigen::Matrix4d::Identity(), this->Options);
    ADD_FAILURE() << "no exception for an empty scene";
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("nothing to draw"), std::string::npos) << e.what();
  }
}
