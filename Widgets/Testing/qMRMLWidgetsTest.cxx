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
#include <QSignalSpy>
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

#include <cmath>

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
