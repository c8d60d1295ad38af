// The thesis's method on the ROI: a fast-marching front from the seeds
// (Sethian 1996) through an edge-stopping speed image gives the initial level
// set; a geodesic active contour (Caselles, Kimmel, Sapiro 1997) refines it.
#include "SeededSegmentationInternal.h"

#include <itkFastMarchingImageFilter.h>
#include <itkGeodesicActiveContourLevelSetImageFilter.h>
#include <itkGradientMagnitudeImageFilter.h>
#include <itkImage.h>
#include <itkImageRegionIterator.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lapnav::segmentation::internal
{
namespace
{
using FloatImage = itk::Image<float, 3>;

FloatImage::Pointer NewImage(const RoiProblem& p)
{
  auto image = FloatImage::New();
  FloatImage::SizeType size;
  FloatImage::SpacingType spacing;
  for (int a = 0; a < 3; ++a)
  {
    size[a] = static_cast<FloatImage::SizeValueType>(p.Size[a]);
    spacing[a] = p.Spacing[a];
  }
  image->SetRegions(FloatImage::RegionType(size));
  image->SetSpacing(spacing);
  image->Allocate();
  return image;
}
} // namespace

std::vector<bool> SolveLevelSet(const RoiProblem& p, const SeededSegmentationOptions& options, int& iterations,
  double& rmsChange)
{
  // ITK's image buffer is I fastest, like the ROI block.
  auto smoothed = NewImage(p);
  std::copy(p.Smoothed.begin(), p.Smoothed.end(), smoothed->GetBufferPointer());

  auto gradient = itk::GradientMagnitudeImageFilter<FloatImage, FloatImage>::New();
  gradient->SetInput(smoothed);
  gradient->SetUseImageSpacingOn();
  gradient->Update();

  // Speed: high inside homogeneous tissue, low at edges (|grad| in HU/mm against
  // LevelSetEdgeScaleHu per voxel step), zero where the HU rules say background.
  auto speed = NewImage(p);
  const float* g = gradient->GetOutput()->GetBufferPointer();
  float* s = speed->GetBufferPointer();
  const double step = std::min({ p.Spacing[0], p.Spacing[1], p.Spacing[2] });
  for (long long v = 0; v < p.Count(); ++v)
  {
    const double r = g[v] * step / options.LevelSetEdgeScaleHu;
    s[v] = p.Seeds[v] == Background ? 0.0f : static_cast<float>(1.0 / (1.0 + r * r));
  }

  using FastMarching = itk::FastMarchingImageFilter<FloatImage, FloatImage>;
  auto marching = FastMarching::New();
  auto trial = FastMarching::NodeContainer::New();
  trial->Initialize();
  unsigned int count = 0;
  for (int k = 0; k < p.Size[2]; ++k)
    for (int j = 0; j < p.Size[1]; ++j)
      for (int i = 0; i < p.Size[0]; ++i)
        if (p.Seeds[p.Index(i, j, k)] == Foreground)
        {
          FastMarching::NodeType node;
          FloatImage::IndexType index = { { i, j, k } };
          node.SetIndex(index);
          node.SetValue(0.0);
          trial->InsertElement(count++, node);
        }
  if (count == 0)
    throw std::runtime_error("level set: no foreground seed voxel inside the HU window");
  marching->SetInput(speed);
  marching->SetTrialPoints(trial);
  marching->SetStoppingValue(options.InitialFrontTime * 4.0);
  marching->SetOutputRegion(speed->GetBufferedRegion());
  marching->SetOutputSpacing(speed->GetSpacing());
  marching->SetOutputOrigin(speed->GetOrigin());
  marching->SetOutputDirection(speed->GetDirection());
  marching->Update();

  auto initial = NewImage(p);
  const float* arrival = marching->GetOutput()->GetBufferPointer();
  float* phi = initial->GetBufferPointer();
  const float cap = static_cast<float>(options.InitialFrontTime * 3.0);
  for (long long v = 0; v < p.Count(); ++v)
    phi[v] = std::min(arrival[v], static_cast<float>(options.InitialFrontTime) + cap) - static_cast<float>(options.InitialFrontTime);

  using Contour = itk::GeodesicActiveContourLevelSetImageFilter<FloatImage, FloatImage>;
  auto contour = Contour::New();
  contour->SetInput(initial);
  contour->SetFeatureImage(speed);
  contour->SetPropagationScaling(options.PropagationScaling);
  contour->SetCurvatureScaling(options.CurvatureScaling);
  contour->SetAdvectionScaling(options.AdvectionScaling);
  contour->SetMaximumRMSError(0.002);
  contour->SetNumberOfIterations(static_cast<unsigned int>(std::max(0, options.LevelSetIterations)));
  contour->Update();
  iterations = static_cast<int>(contour->GetElapsedIterations());
  rmsChange = contour->GetRMSChange();

  std::vector<bool> inside(p.Count(), false);
  const float* result = contour->GetOutput()->GetBufferPointer();
  for (long long v = 0; v < p.Count(); ++v)
    inside[v] = (result[v] <= 0.0f && p.Seeds[v] != Background) || p.Seeds[v] == Foreground;
  return inside;
}

} // namespace lapnav::segmentation::internal
