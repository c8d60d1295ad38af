#include "qSlicerRegistrationModuleWidget.h"

#include "qMRMLNodeComboBox.h"
#include "qMRMLWidgetsTestEnvironment.h"
#include "vtkSlicerRegistrationLogic.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLScene.h"

#include <QPushButton>
#include <QTableWidget>
#include <QTest>

#include <vtkMatrix4x4.h>
#include <vtkNew.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

namespace
{
// Five model landmarks and their patient positions: a 30 degree turn about S
// and a shift, with one point (the third) displaced by 3 mm.
void AddLandmarkPair(vtkMRMLScene* scene)
{
  auto* model = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Plan"));
  auto* patient =
    vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Acquired"));
  const double points[5][3] = { { 0, 0, 0 }, { 40, 0, 0 }, { 0, 50, 0 }, { 0, 0, 30 }, { 20, 20, 20 } };
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  for (int i = 0; i < 5; ++i)
  {
    const double* p = points[i];
    double q[3] = { c * p[0] - s * p[1] + 10, s * p[0] + c * p[1] - 5, p[2] + 2 };
    if (i == 2)
    {
      q[2] += 3.0;
    }
    const std::string label = "L" + std::to_string(i + 1);
    model->AddControlPoint(p, label);
    patient->AddControlPoint(q, label);
  }
}
} // namespace

TEST(RegistrationPanel, RunShowsTheLogicsFreAndFlagsTheWorstPair)
{
  vtkNew<vtkMRMLScene> scene;
  AddLandmarkPair(scene);
  qSlicerRegistrationModuleWidget panel;
  panel.setMRMLScene(scene);
  panel.movingSelector()->setCurrentNode(scene->GetFirstNodeByName("Plan"));
  panel.fixedSelector()->setCurrentNode(scene->GetFirstNodeByName("Acquired"));
  EXPECT_EQ(panel.outputSelector()->currentNode(), nullptr); // None: a new transform is made
  // Press Register as a user does.
  QPushButton* run = nullptr;
  for (QPushButton* b : panel.findChildren<QPushButton*>())
  {
    if (b->text() == "Register")
    {
      run = b;
    }
  }
  ASSERT_NE(run, nullptr);
  QTest::mouseClick(run, Qt::LeftButton);

  // The same registration through the logic directly gives the FRE shown.
  vtkNew<vtkSlicerRegistrationLogic> reference;
  reference->SetMRMLScene(scene);
  vtkNew<vtkMRMLLinearTransformNode> scratch;
  scene->AddNode(scratch);
  const auto expected = reference->RegisterPairedPoints(vtkMRMLMarkupsNode::SafeDownCast(scene->GetFirstNodeByName("Plan")),
    vtkMRMLMarkupsNode::SafeDownCast(scene->GetFirstNodeByName("Acquired")), scratch);
  ASSERT_TRUE(expected.Success) << expected.ErrorMessage;
  EXPECT_NEAR(panel.lastFre(), expected.Fre, 1e-12);
  EXPECT_GT(panel.lastFre(), 0.5);
  EXPECT_TRUE(panel.resultText().contains(QString::number(expected.Fre, 'f', 2))) << panel.resultText().toStdString();
  ASSERT_EQ(panel.residualTable()->rowCount(), 5);
  for (int i = 0; i < 5; ++i)
  {
    EXPECT_NEAR(panel.residualTable()->item(i, qSlicerRegistrationModuleWidget::ResidualColumn)->data(Qt::UserRole).toDouble(),
      expected.Residuals[i], 1e-12);
  }
  EXPECT_EQ(panel.flaggedRow(), 2); // the displaced point
  EXPECT_EQ(panel.residualTable()->item(2, 0)->text(), QString("L3"));
  if (const char* dir = std::getenv("LAPNAV_SCREENSHOT_DIR"))
  {
    // The picture of the panel in the user guide, at the width of the window's module column.
    panel.resize(460, 520);
    panel.show();
    QTest::qWait(50);
    EXPECT_TRUE(panel.grab().save(QString::fromUtf8(dir) + "/gui-registration.png", "PNG"));
  }

  // The new output transform is selected and holds the result.
  auto* output = vtkMRMLLinearTransformNode::SafeDownCast(panel.outputSelector()->currentNode());
  ASSERT_NE(output, nullptr);
  EXPECT_NEAR(output->GetMatrixTransformToParent()->GetElement(0, 3), expected.Transform(0, 3), 1e-9);
  const double firstX = output->GetMatrixTransformToParent()->GetElement(0, 3);

  // Re-acquire the displaced point and run again into the same transform: the
  // FRE drops to 0; Undo brings back the first run's matrix.
  auto* acquired = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->GetFirstNodeByName("Acquired"));
  double p[3];
  acquired->GetNthControlPointPosition(2, p);
  acquired->SetNthControlPointPosition(2, p[0], p[1], p[2] - 3.0);
  ASSERT_TRUE(panel.registerPairedPoints());
  EXPECT_NEAR(panel.lastFre(), 0.0, 1e-9);
  EXPECT_NE(output->GetMatrixTransformToParent()->GetElement(0, 3), firstX);
  EXPECT_TRUE(panel.undo());
  EXPECT_NEAR(output->GetMatrixTransformToParent()->GetElement(0, 3), firstX, 1e-12);
}

TEST(RegistrationPanel, RefusalIsShownAndNothingChanges)
{
  vtkNew<vtkMRMLScene> scene;
  auto* a = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "A"));
  auto* b = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "B"));
  // Three collinear points cannot fix a rotation.
  for (double x : { 0.0, 10.0, 20.0 })
  {
    const double p[3] = { x, 0, 0 };
    a->AddControlPoint(p);
    b->AddControlPoint(p);
  }
  auto* output = scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "Out");
  qSlicerRegistrationModuleWidget panel;
  panel.setMRMLScene(scene);
  panel.movingSelector()->setCurrentNode(a);
  panel.fixedSelector()->setCurrentNode(b);
  panel.outputSelector()->setCurrentNode(output);
  EXPECT_FALSE(panel.registerPairedPoints());
  EXPECT_TRUE(panel.resultText().startsWith("Not registered:")) << panel.resultText().toStdString();
  EXPECT_TRUE(panel.resultText().contains("collinear")) << panel.resultText().toStdString();
  EXPECT_EQ(panel.residualTable()->rowCount(), 0);
  EXPECT_TRUE(std::isnan(panel.lastFre()));
}
