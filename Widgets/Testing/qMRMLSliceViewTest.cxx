#include "qMRMLSliceView.h"
#include "qMRMLWidgetsTestEnvironment.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLSegmentationNode.h"

#include <QSignalSpy>
#include <QTest>

#include <vtkImageData.h>
#include <vtkNew.h>

#include <gtest/gtest.h>

#include <cmath>

namespace
{
// A 20 x 30 x 40 volume, spacing 1 x 2 x 3 mm, origin (5, -10, 100), identity
// directions: voxel (i, j, k) holds 10 k, so an axial slice shows one value.
vtkMRMLScalarVolumeNode* AddRampVolume(vtkMRMLScene* scene)
{
  vtkNew<vtkImageData> image;
  image->SetDimensions(20, 30, 40);
  image->AllocateScalars(VTK_SHORT, 1);
  for (int k = 0; k < 40; ++k)
  {
    for (int j = 0; j < 30; ++j)
    {
      for (int i = 0; i < 20; ++i)
      {
        image->SetScalarComponentFromDouble(i, j, k, 0, 10.0 * k);
      }
    }
  }
  auto* volume = vtkMRMLScalarVolumeNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLScalarVolumeNode", "Ramp"));
  volume->SetAndObserveImageData(image);
  volume->SetSpacing(1, 2, 3);
  volume->SetOrigin(5, -10, 100);
  volume->CreateDefaultDisplayNodes();
  auto* display = vtkMRMLScalarVolumeDisplayNode::SafeDownCast(volume->GetDisplayNode());
  display->SetWindow(400);
  display->SetLevel(200); // 0 HU .. 400 HU maps to black .. white
  return volume;
}
} // namespace

TEST(SliceView, AxialSliceShowsTheVoxelsAtItsOffset)
{
  vtkNew<vtkMRMLScene> scene;
  vtkMRMLScalarVolumeNode* volume = AddRampVolume(scene);
  qMRMLSliceView view;
  view.setVolumeNode(volume);
  double low, high;
  view.sliceOffsetRange(low, high);
  EXPECT_NEAR(low, 100 - 1.5, 1e-9); // voxel corners: origin - half a voxel
  EXPECT_NEAR(high, 100 + 39 * 3 + 1.5, 1e-9);

  // The slice through voxel k = 20 (S = 160 mm) holds 200: grey 255 * 200/400.
  view.setSliceOffset(160.0);
  QImage slice = view.sliceImage();
  ASSERT_FALSE(slice.isNull());
  EXPECT_EQ(slice.width(), 20);  // R extent 20 mm at 1 mm pixels
  EXPECT_EQ(slice.height(), 60); // A extent 60 mm
  EXPECT_NEAR(qGray(slice.pixel(10, 30)), 128, 1);
  view.setSliceOffset(100.0 + 30 * 3);
  EXPECT_NEAR(qGray(view.sliceImage().pixel(10, 30)), 191, 1); // 300 of 400

  // Radiological convention: screen x runs towards patient left (-R), up is anterior.
  const auto left = view.pixelToRas(0, 0);
  const auto right = view.pixelToRas(19, 0);
  EXPECT_GT(left[0], right[0]);
  EXPECT_GT(view.pixelToRas(0, 0)[1], view.pixelToRas(0, 59)[1]);
  const auto back = view.rasToPixel(view.pixelToRas(3.25, 7.5));
  EXPECT_NEAR(back[0], 3.25, 1e-9);
  EXPECT_NEAR(back[1], 7.5, 1e-9);
  EXPECT_NEAR(view.pixelToRas(3, 7)[2], 190.0, 1e-9);
}

TEST(SliceView, SegmentOutlinesAreDrawnInTheSegmentColour)
{
  vtkNew<vtkMRMLScene> scene;
  vtkMRMLScalarVolumeNode* volume = AddRampVolume(scene);
  // A label box over i 5..14, j 10..19, k 10..29, on the volume's grid.
  vtkNew<vtkImageData> labels;
  labels->SetDimensions(20, 30, 40);
  labels->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  for (int k = 0; k < 40; ++k)
  {
    for (int j = 0; j < 30; ++j)
    {
      for (int i = 0; i < 20; ++i)
      {
        const bool inside = i >= 5 && i <= 14 && j >= 10 && j <= 19 && k >= 10 && k <= 29;
        labels->SetScalarComponentFromDouble(i, j, k, 0, inside ? 2 : 0);
      }
    }
  }
  auto* segmentation =
    vtkMRMLSegmentationNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLSegmentationNode", "Seg"));
  segmentation->SetGeometry(volume->GetGeometry());
  ASSERT_TRUE(segmentation->SetAndObserveLabelMap(labels));
  const double green[3] = { 0, 1, 0 };
  ASSERT_FALSE(segmentation->AddSegmentFromLabel(2, "kidney", green).empty());

  qMRMLSliceView view;
  view.setVolumeNode(volume);
  view.setSegmentationNode(segmentation);
  view.setSliceThrough(0, 0, 100 + 20 * 3); // inside the box's k range
  const QImage slice = view.sliceImage();
  // Box edge and interior along the row through the box's middle (j = 15, A = 20 mm).
  const auto edge = view.rasToPixel({ 5.0 + 5, -10.0 + 2 * 15, 160.0 });
  const auto middle = view.rasToPixel({ 5.0 + 10, -10.0 + 2 * 15, 160.0 });
  const auto outside = view.rasToPixel({ 5.0 + 2, -10.0 + 2 * 15, 160.0 });
  auto at = [&](const std::array<double, 2>& p) {
    return slice.pixel(static_cast<int>(std::lround(p[0])), static_cast<int>(std::lround(p[1])));
  };
  EXPECT_EQ(at(edge), qRgb(0, 255, 0));
  EXPECT_NE(at(middle), qRgb(0, 255, 0));
  EXPECT_NE(at(outside), qRgb(0, 255, 0));
  // Outside the box's k range there is no outline at all.
  view.setSliceThrough(0, 0, 100 + 35 * 3);
  EXPECT_NE(view.sliceImage().pixel(static_cast<int>(std::lround(edge[0])), static_cast<int>(std::lround(edge[1]))),
    qRgb(0, 255, 0));
}

TEST(SliceView, ClickReportsTheRasPosition)
{
  vtkNew<vtkMRMLScene> scene;
  vtkMRMLScalarVolumeNode* volume = AddRampVolume(scene);
  qMRMLSliceView view;
  view.resize(200, 600); // 10 widget pixels per slice pixel
  view.setVolumeNode(volume);
  view.setSliceOffset(160.0);
  view.show();
  qmrmltest::ProcessEvents();
  view.repaint();
  QSignalSpy clicked(&view, &qMRMLSliceView::positionClicked);
  const QPoint point(55, 125); // slice pixel (5, 12) centre
  QTest::mouseClick(&view, Qt::LeftButton, Qt::NoModifier, point);
  ASSERT_EQ(clicked.count(), 1);
  const auto expected = view.pixelToRas(5.0, 12.0);
  EXPECT_NEAR(clicked[0][0].toDouble(), expected[0], 1e-6);
  EXPECT_NEAR(clicked[0][1].toDouble(), expected[1], 1e-6);
  EXPECT_NEAR(clicked[0][2].toDouble(), 160.0, 1e-6);
  // And back: the RAS point lands on the clicked widget point; a point off the
  // slice plane lands where it projects.
  const QPointF back = view.rasToWidget(expected);
  EXPECT_NEAR(back.x(), 55.0, 1e-9);
  EXPECT_NEAR(back.y(), 125.0, 1e-9);
  const QPointF projected = view.rasToWidget({ expected[0], expected[1], expected[2] + 30.0 });
  EXPECT_NEAR(projected.x(), 55.0, 1e-9);
  EXPECT_NEAR(projected.y(), 125.0, 1e-9);
  // Sagittal: the normal is R, screen x posterior, up superior.
  view.setOrientation(qMRMLSliceView::Sagittal);
  view.setSliceThrough(12, 0, 0);
  EXPECT_NEAR(view.sliceOffset(), 12.0, 1e-9);
  EXPECT_NEAR(view.pixelToRas(0, 0)[0], 12.0, 1e-9);
  EXPECT_GT(view.pixelToRas(0, 0)[1], view.pixelToRas(10, 0)[1]);
  EXPECT_GT(view.pixelToRas(0, 0)[2], view.pixelToRas(0, 10)[2]);
}
