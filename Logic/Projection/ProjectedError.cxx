#include "ProjectedError.h"

#include "PairedPointRegistration.h"
#include "Statistics.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace lapnav
{
namespace projection
{
ProjectedErrorResult ComputeProjectedError(const calibration::CameraModel& camera,
  const std::vector<Eigen::Vector3d>& modelPointsInCamera, const std::vector<Eigen::Vector2d>& pickedPixels)
{
  camera.Validate();
  if (modelPointsInCamera.size() != pickedPixels.size())
  {
    throw std::invalid_argument("projected error: landmark counts differ (" +
      std::to_string(modelPointsInCamera.size()) + " model points, " + std::to_string(pickedPixels.size()) +
      " picked pixels)");
  }
  if (modelPointsInCamera.empty())
  {
    throw std::invalid_argument("projected error: no landmark given");
  }
  for (std::size_t i = 0; i < pickedPixels.size(); ++i)
  {
    if (!modelPointsInCamera[i].allFinite() || !pickedPixels[i].allFinite())
    {
      throw std::invalid_argument("projected error: landmark " + std::to_string(i) + " is NaN or infinite");
    }
    if (!(modelPointsInCamera[i].z() > 0.0))
    {
      throw std::invalid_argument("projected error: model landmark " + std::to_string(i) +
        " is behind the camera (z = " + std::to_string(modelPointsInCamera[i].z()) + " mm)");
    }
  }
  const calibration::Pixels projected = camera.Project(modelPointsInCamera);
  const calibration::Pixels normalised = camera.Normalize(pickedPixels);
  ProjectedErrorResult result;
  std::vector<double> pixels;
  std::vector<double> millimetres;
  for (std::size_t i = 0; i < pickedPixels.size(); ++i)
  {
    LandmarkError e;
    e.ProjectedPixel = projected[i];
    e.Pixels = (projected[i] - pickedPixels[i]).norm();
    // The picked pixel's ray meets the plane z = z_model at z * (x_n, y_n, 1).
    const double z = modelPointsInCamera[i].z();
    const Eigen::Vector3d onPlane(normalised[i].x() * z, normalised[i].y() * z, z);
    e.Millimetres = (onPlane - modelPointsInCamera[i]).norm();
    pixels.push_back(e.Pixels);
    millimetres.push_back(e.Millimetres);
    result.Landmarks.push_back(e);
  }
  result.RmsPixels = metrics::RootMeanSquare(pixels);
  result.RmsMillimetres = metrics::RootMeanSquare(millimetres);
  result.MaximumPixels = *std::max_element(pixels.begin(), pixels.end());
  result.MaximumMillimetres = *std::max_element(millimetres.begin(), millimetres.end());
  return result;
}

BestCaseResult BestCaseProjectedError(const calibration::CameraModel& camera,
  const std::vector<Eigen::Vector3d>& modelPoints, const std::vector<Eigen::Vector3d>& triangulatedInCamera,
  const std::vector<Eigen::Vector2d>& pickedPixels)
{
  if (modelPoints.size() != pickedPixels.size())
  {
    throw std::invalid_argument("best-case projected error: landmark counts differ (" +
      std::to_string(modelPoints.size()) + " model points, " + std::to_string(pickedPixels.size()) + " picked pixels)");
  }
  const registration::PairedPointResult fit = registration::RegisterPairedPoints(triangulatedInCamera, modelPoints);
  BestCaseResult result;
  result.ModelToCamera = fit.transform;
  result.FiducialRegistrationError = fit.fre;
  result.Error = ComputeProjectedError(camera, registration::TransformPoints(fit.transform, modelPoints), pickedPixels);
  return result;
}
} // namespace projection
} // namespace lapnav
