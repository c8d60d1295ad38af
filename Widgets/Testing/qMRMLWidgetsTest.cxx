#include "TrackedToolSource.h"
#include "qMRMLDataTreeWidget.h"
#include "qMRMLNodeComboBox.h"
#include "qMRMLThreeDView.h"
#include "qMRMLTransformSliders.h"
#include "qMRMLWidgetsTestEnvironment.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"

#include <QComboBox>
#include <QPushButton>
#include <QSignalSpy>
#include <QTest>
#include <QSlider>
#include <QTreeWidget>
#include <QTreeWidgetItem>

#include <vtkCamera.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPolyData.h>
#include <vtkRenderer.h>
#include <vtkSphereSource.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <map>

namespace
{
vtkMRMLModelNode* AddSphereModel(vtkMRMLScene* scene, const char* name, double radius = 10.0)
{
  vtkNew<vtkSphereSource> sphere;
  sphere->SetRadius(radius);
  sphere->Update();
  auto* model = vtkMRMLModelNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLModelNode", name));
  model->SetAndObservePolyData(sphere->GetOutput());
  model->CreateDefaultDisplayNodes();
  return model;
}

void Apply(vtkMatrix4x4* m, const double in[3], double out[3])
{
  double p[4] = { in[0], in[1], in[2], 1.0 }, q[4];
  m->MultiplyPoint(p, q);
  out[0] = q[0];
  out[1] = q[1];
  out[2] = q[2];
}

void ExpectPoint(vtkMatrix4x4* m, const double in[3], double x, double y, double z, const char* what)
{
  double out[3];
  Apply(m, in, out);
  EXPECT_NEAR(out[0], x, 1e-9) << what;
  EXPECT_NEAR(out[1], y, 1e-9) << what;
  EXPECT_NEAR(out[2], z, 1e-9) << what;
}
/// A tracker whose poses the test sets.
class FakeTracker : public lapnav::tracking::TrackedToolSource
{
public:
  std::map<std::string, lapnav::tracking::ToolPose> Poses;
  void Set(const std::string& name, const Eigen::Isometry3d& pose, bool valid = true)
  {
    lapnav::tracking::ToolPose p;
    p.Name = name;
    p.Matrix = pose.matrix();
    p.Valid = valid;
    this->Poses[name] = p;
  }
  std::string Description() const override { return "fake"; }
  std::optional<lapnav::tracking::ToolPose> LatestPose(const std::string& name) const override
  {
    auto found = this->Poses.find(name);
    if (found == this->Poses.end())
    {
      return std::nullopt;
    }
    return found->second;
  }
  std::vector<std::string> TransformNames() const override
  {
    std::vector<std::string> names;
    for (const auto& entry : this->Poses)
    {
      names.push_back(entry.first);
    }
    return names;
  }
  bool IsConnected() const override { return true; }
};

Eigen::Isometry3d Pose(double angleDegrees, const Eigen::Vector3d& axis, const Eigen::Vector3d& translation)
{
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(angleDegrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  pose.translation() = translation;
  return pose;
}
} // namespace

TEST(NodeComboBox, FollowsTheSceneAndRenames)
{
  vtkNew<vtkMRMLScene> scene;
  qMRMLNodeComboBox combo;
  combo.setNodeTypes({ "vtkMRMLModelNode" });
  combo.setMRMLScene(scene);
  EXPECT_EQ(combo.count(), 0);
  EXPECT_EQ(combo.currentNode(), nullptr);

  QSignalSpy changed(&combo, &qMRMLNodeComboBox::currentNodeChanged);
  vtkMRMLModelNode* kidney = AddSphereModel(scene, "Kidney");
  vtkMRMLModelNode* tumour = AddSphereModel(scene, "Tumour", 3.0);
  scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "ModelToTracker");
  EXPECT_EQ(combo.count(), 2); // the transform is not a model
  EXPECT_EQ(combo.currentNode(), kidney);
  EXPECT_GE(changed.count(), 1);

  combo.setCurrentNode(tumour);
  EXPECT_EQ(combo.currentNode(), tumour);
  EXPECT_EQ(combo.currentNodeID(), QString(tumour->GetID()));

  combo.setNoneEnabled(true);
  EXPECT_EQ(combo.count(), 3);
  EXPECT_EQ(combo.nodeAt(0), nullptr);
  EXPECT_EQ(combo.currentNode(), tumour); // the selection survives the rebuild

  tumour->SetName("Tumour (renamed)");
  auto* box = combo.findChild<QComboBox*>();
  ASSERT_NE(box, nullptr);
  EXPECT_EQ(box->itemText(box->currentIndex()), QString("Tumour (renamed)"));

  changed.clear();
  scene->RemoveNode(tumour);
  EXPECT_EQ(combo.count(), 2);
  EXPECT_NE(combo.currentNode(), tumour);
  EXPECT_EQ(changed.count(), 1);
}

TEST(TransformSliders, RasSlidersTranslateRotateAndUndo)
{
  vtkNew<vtkMRMLScene> scene;
  auto* transform =
    vtkMRMLLinearTransformNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "T"));
  qMRMLTransformSliders sliders;
  EXPECT_FALSE(sliders.isEnabled());
  sliders.setMRMLTransformNode(transform);
  EXPECT_TRUE(sliders.isEnabled());
  sliders.setCenterOfRotation(10, 0, 0);

  // Dragging the LR slider through the real widget: tenths of a millimetre.
  auto* lr = sliders.findChild<QSlider*>("slider0");
  ASSERT_NE(lr, nullptr);
  QSignalSpy moved(&sliders, &qMRMLTransformSliders::transformChanged);
  lr->setValue(100);
  EXPECT_GE(moved.count(), 1);
  const double origin[3] = { 0, 0, 0 };
  ExpectPoint(transform->GetMatrixTransformToParent(), origin, 10, 0, 0, "after LR +10 mm");
  sliders.commit();
  EXPECT_EQ(lr->value(), 0); // the slider returns to 0 after the gesture
  EXPECT_TRUE(sliders.canUndo());

  // 90 degrees about IS through the centre (10, 0, 0): the origin, now at the
  // centre, stays; a point 5 mm right of it turns to 5 mm anterior.
  sliders.setSliderValue(5, 90.0);
  sliders.commit();
  ExpectPoint(transform->GetMatrixTransformToParent(), origin, 10, 0, 0, "centre stays");
  const double right[3] = { 5, 0, 0 };
  ExpectPoint(transform->GetMatrixTransformToParent(), right, 10, 5, 0, "turned about IS");

  sliders.undo();
  ExpectPoint(transform->GetMatrixTransformToParent(), right, 15, 0, 0, "undo the rotation");
  sliders.undo();
  ExpectPoint(transform->GetMatrixTransformToParent(), right, 5, 0, 0, "undo the translation");
  EXPECT_FALSE(sliders.canUndo());
  sliders.redo();
  ExpectPoint(transform->GetMatrixTransformToParent(), right, 15, 0, 0, "redo the translation");
  sliders.reset();
  ExpectPoint(transform->GetMatrixTransformToParent(), right, 5, 0, 0, "reset to the original");
  sliders.undo();
  ExpectPoint(transform->GetMatrixTransformToParent(), right, 15, 0, 0, "reset is undoable");
}

TEST(TransformSliders, PickUpFollowsTheTrackedBodyAndUndoesAsOneStep)
{
  vtkNew<vtkMRMLScene> scene;
  auto* transform =
    vtkMRMLLinearTransformNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "T"));
  // The model starts 20 mm right of the origin, the body somewhere else.
  vtkNew<vtkMatrix4x4> initial;
  initial->SetElement(0, 3, 20.0);
  transform->SetMatrixTransformToParent(initial);
  qMRMLTransformSliders sliders;
  sliders.setMRMLTransformNode(transform);

  // No tracker: refused, with the reason shown.
  EXPECT_FALSE(sliders.pickUp());
  EXPECT_TRUE(sliders.pickUpStatus().contains("No tracker")) << sliders.pickUpStatus().toStdString();
  FakeTracker tracker;
  sliders.setTrackedToolSource(&tracker, "PointerToTracker");
  // The body not seen yet: refused.
  EXPECT_FALSE(sliders.pickUp());
  EXPECT_TRUE(sliders.pickUpStatus().contains("not visible")) << sliders.pickUpStatus().toStdString();

  const Eigen::Isometry3d bodyStart = Pose(30.0, Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(-50, 10, 5));
  tracker.Set("PointerToTracker", bodyStart);
  auto* button = sliders.findChild<QPushButton*>("pickUp");
  ASSERT_NE(button, nullptr);
  button->click(); // through the real button
  ASSERT_TRUE(sliders.isPickedUp()) << sliders.pickUpStatus().toStdString();

  // The body turns 90 degrees about IS through its own origin and moves 5 mm
  // anterior: the model, held rigidly, moves with it.
  const Eigen::Isometry3d motion = Pose(90.0, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 5, 0));
  const Eigen::Isometry3d bodyMoved = bodyStart * motion;
  tracker.Set("PointerToTracker", bodyMoved);
  sliders.updatePickUp();
  Eigen::Isometry3d modelStart = Eigen::Isometry3d::Identity();
  modelStart.translation() = Eigen::Vector3d(20, 0, 0);
  const Eigen::Matrix4d expected = (bodyMoved * bodyStart.inverse() * modelStart).matrix();
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      EXPECT_NEAR(transform->GetMatrixTransformToParent()->GetElement(i, j), expected(i, j), 1e-9) << i << "," << j;
    }
  }
  // The model keeps its pose relative to the body.
  const Eigen::Vector3d inBody = bodyStart.inverse() * Eigen::Vector3d(20, 0, 0);
  const double origin[3] = { 0, 0, 0 };
  const Eigen::Vector3d held = bodyMoved * inBody;
  ExpectPoint(transform->GetMatrixTransformToParent(), origin, held.x(), held.y(), held.z(), "held by the body");

  // Out of view: the model stays where it was.
  tracker.Set("PointerToTracker", Eigen::Isometry3d::Identity(), false);
  sliders.updatePickUp();
  ExpectPoint(transform->GetMatrixTransformToParent(), origin, held.x(), held.y(), held.z(), "body not visible");
  EXPECT_TRUE(sliders.pickUpStatus().contains("not visible"));

  // The timer drives the updates while picked up.
  tracker.Set("PointerToTracker", bodyStart);
  sliders.setPickUpRate(200.0);
  QTest::qWait(100);
  ExpectPoint(transform->GetMatrixTransformToParent(), origin, 20, 0, 0, "timer update back to the start");
  tracker.Set("PointerToTracker", bodyMoved);
  QTest::qWait(100);

  button->click();
  EXPECT_FALSE(sliders.isPickedUp());
  ExpectPoint(transform->GetMatrixTransformToParent(), origin, held.x(), held.y(), held.z(), "released");
  // Released: further body motion does nothing, and one undo restores the start.
  tracker.Set("PointerToTracker", bodyStart);
  QTest::qWait(50);
  ExpectPoint(transform->GetMatrixTransformToParent(), origin, held.x(), held.y(), held.z(), "after release");
  ASSERT_TRUE(sliders.canUndo());
  sliders.undo();
  ExpectPoint(transform->GetMatrixTransformToParent(), origin, 20, 0, 0, "undo the whole pick-up");
  EXPECT_FALSE(sliders.canUndo());
}

TEST(TransformSliders, ViewFrameFollowsTheCamera)
{
  vtkNew<vtkMRMLScene> scene;
  auto* transform =
    vtkMRMLLinearTransformNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "T"));
  // Looking from posterior towards anterior with superior up: screen right is
  // the patient's right (+x in RAS), up is +z, towards the viewer is -y.
  vtkNew<vtkCamera> camera;
  camera->SetPosition(0, -100, 0);
  camera->SetFocalPoint(0, 0, 0);
  camera->SetViewUp(0, 0, 1);
  qMRMLTransformSliders sliders;
  sliders.setMRMLTransformNode(transform);
  sliders.setViewCamera(camera);
  sliders.setCoordinateFrame(qMRMLTransformSliders::ViewFrame);
  const double origin[3] = { 0, 0, 0 };
  sliders.setSliderValue(0, 3.0); // right
  sliders.setSliderValue(1, 5.0); // up
  sliders.setSliderValue(2, 7.0); // towards the viewer
  ExpectPoint(transform->GetMatrixTransformToParent(), origin, 3, -7, 5, "view-frame translation");
  sliders.commit();
  // Roll about the view axis (towards the viewer, -y) by 90 degrees: +x turns to +z.
  sliders.setCenterOfRotation(3, -7, 5);
  sliders.setSliderValue(5, 90.0);
  const double offset[3] = { 1, 0, 0 };
  ExpectPoint(transform->GetMatrixTransformToParent(), offset, 3, -7, 6, "roll about the view axis");
}

TEST(DataTree, ShowsTheHierarchyAndEditsDisplay)
{
  vtkNew<vtkMRMLScene> scene;
  auto* transform = scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "ModelToTracker");
  vtkMRMLModelNode* kidney = AddSphereModel(scene, "Kidney");
  kidney->SetAndObserveTransformNodeID(transform->GetID());
  vtkMRMLModelNode* loose = AddSphereModel(scene, "Loose");
  qMRMLDataTreeWidget tree;
  tree.setMRMLScene(scene);
  QTreeWidgetItem* transformItem = tree.itemForNode(transform);
  QTreeWidgetItem* kidneyItem = tree.itemForNode(kidney);
  ASSERT_NE(transformItem, nullptr);
  ASSERT_NE(kidneyItem, nullptr);
  EXPECT_EQ(kidneyItem->parent(), transformItem);
  EXPECT_EQ(tree.itemForNode(loose)->parent(), nullptr);
  EXPECT_EQ(kidneyItem->text(qMRMLDataTreeWidget::TypeColumn), QString("Model"));
  // Display and storage nodes are not listed.
  EXPECT_EQ(tree.itemForNode(kidney->GetDisplayNode()), nullptr);

  kidneyItem->setCheckState(qMRMLDataTreeWidget::VisibleColumn, Qt::Unchecked);
  EXPECT_FALSE(kidney->GetDisplayNode()->GetVisibility());
  tree.setNodeOpacity(kidney, 0.4);
  EXPECT_DOUBLE_EQ(kidney->GetDisplayNode()->GetOpacity(), 0.4);

  // A change made elsewhere shows after the next event-loop turn.
  loose->GetDisplayNode()->SetColor(1, 0, 0);
  qmrmltest::ProcessEvents();
  const QColor shown = tree.itemForNode(loose)->background(qMRMLDataTreeWidget::ColorColumn).color();
  EXPECT_EQ(shown, QColor::fromRgbF(1, 0, 0));
  scene->RemoveNode(loose);
  qmrmltest::ProcessEvents();
  EXPECT_EQ(tree.itemForNode(loose), nullptr);
}

TEST(ThreeDView, ActorsFollowNodesDisplayAndTransforms)
{
  if (!qmrmltest::HasDisplay())
  {
    GTEST_SKIP() << "no X display for OpenGL: run under xvfb-run";
  }
  vtkNew<vtkMRMLScene> scene;
  qMRMLThreeDView view;
  view.resize(300, 300);
  view.show();
  view.setMRMLScene(scene);
  EXPECT_EQ(view.visibleActorCount(), 0);
  vtkMRMLModelNode* kidney = AddSphereModel(scene, "Kidney");
  EXPECT_TRUE(view.isUpdatePending());
  qmrmltest::ProcessEvents();
  EXPECT_EQ(view.visibleActorCount(), 1);

  double before[6], after[6];
  view.renderer()->ComputeVisiblePropBounds(before);
  auto* transform =
    vtkMRMLLinearTransformNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "Shift"));
  vtkNew<vtkMatrix4x4> shift;
  shift->SetElement(0, 3, 25.0);
  transform->SetMatrixTransformToParent(shift);
  kidney->SetAndObserveTransformNodeID(transform->GetID());
  qmrmltest::ProcessEvents();
  view.renderer()->ComputeVisiblePropBounds(after);
  EXPECT_NEAR(after[0] - before[0], 25.0, 1e-6);
  EXPECT_NEAR(after[1] - before[1], 25.0, 1e-6);

  // Moving the transform moves the actor, without re-adding the node.
  shift->SetElement(0, 3, -5.0);
  transform->SetMatrixTransformToParent(shift);
  qmrmltest::ProcessEvents();
  view.renderer()->ComputeVisiblePropBounds(after);
  EXPECT_NEAR(after[0] - before[0], -5.0, 1e-6);

  kidney->GetDisplayNode()->SetVisibility(false);
  qmrmltest::ProcessEvents();
  EXPECT_EQ(view.visibleActorCount(), 0);
  scene->RemoveNode(kidney);
  qmrmltest::ProcessEvents();
  EXPECT_EQ(view.visibleActorCount(), 0);
}
