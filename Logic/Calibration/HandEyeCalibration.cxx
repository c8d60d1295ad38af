#include "HandEyeCalibration.h"

#include "PivotCalibration.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

namespace lapnav
{
namespace calibration
{
namespace
{
struct MethodName
{
  HandEyeMethod Method;
  const char* Name;
  cv::HandEyeCalibrationMethod Cv;
};

const MethodName Methods[] = {
  { HandEyeMethod::Tsai, "tsai", cv::CALIB_HAND_EYE_TSAI },
  { HandEyeMethod::Park, "park", cv::CALIB_HAND_EYE_PARK },
  { HandEyeMethod::Horaud, "horaud", cv::CALIB_HAND_EYE_HORAUD },
  { HandEyeMethod::Andreff, "andreff", cv::CALIB_HAND_EYE_ANDREFF },
  { HandEyeMethod::Daniilidis, "daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS },
};

cv::Mat Rotation(const Eigen::Matrix4d& m)
{
  cv::Mat r(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      r.at<double>(i, j) = m(i, j);
    }
  }
  return r;
}

cv::Mat Translation(const Eigen::Matrix4d& m)
{
  return (cv::Mat_<double>(3, 1) << m(0, 3), m(1, 3), m(2, 3));
}

Eigen::Vector3d Apply(const Eigen::Matrix4d& m, const Eigen::Vector3d& p)
{
  return m.topLeftCorner<3, 3>() * p + m.topRightCorner<3, 1>();
}
} // namespace

HandEyeMethod HandEyeMethodFromString(const std::string& name)
{
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const MethodName& m : Methods)
  {
    if (lower == m.Name)
    {
      return m.Method;
    }
  }
  throw std::invalid_argument("unknown hand-eye method '" + name + "' (expected tsai, park, horaud, andreff or daniilidis)");
}

std::string HandEyeMethodToString(HandEyeMethod method)
{
  for (const MethodName& m : Methods)
  {
    if (m.Method == method)
    {
      return m.Name;
    }
  }
  return "tsai";
}

std::vector<std::string> HandEyeMethodNames()
{
  std::vector<std::string> names;
  for (const MethodName& m : Methods)
  {
    names.push_back(m.Name);
  }
  return names;
}

Eigen::Matrix4d InvertRigid(const Eigen::Matrix4d& m)
{
  Eigen::Matrix4d inverse = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  inverse.topLeftCorner<3, 3>() = r.transpose();
  inverse.topRightCorner<3, 1>() = -r.transpose() * m.topRightCorner<3, 1>();
  return inverse;
}

Eigen::Matrix4d AverageRigid(const std::vector<Eigen::Matrix4d>& transforms)
{
  if (transforms.empty())
  {
    throw std::invalid_argument("cannot average an empty set of transforms");
  }
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  for (const Eigen::Matrix4d& t : transforms)
  {
    sum += t.topLeftCorner<3, 3>();
    translation += t.topRightCorner<3, 1>();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  Eigen::Matrix4d mean = Eigen::Matrix4d::Identity();
  mean.topLeftCorner<3, 3>() = svd.matrixU() * d * svd.matrixV().transpose();
  mean.topRightCorner<3, 1>() = translation / static_cast<double>(transforms.size());
  return mean;
}

HandEyeResult CalibrateHandEye(const std::vector<Eigen::Matrix4d>& markerToReference,
  const std::vector<Eigen::Matrix4d>& boardToCamera, const Points3& boardPoints, const HandEyeOptions& options)
{
  const std::size_t n = markerToReference.size();
  if (n != boardToCamera.size())
  {
    throw std::invalid_argument(std::to_string(n) + " tracked marker poses but " + std::to_string(boardToCamera.size()) +
      " board poses: hand-eye calibration pairs them one to one");
  }
  if (n < 3)
  {
    throw std::invalid_argument("hand-eye calibration needs at least 3 views, got " + std::to_string(n));
  }
  for (std::size_t i = 0; i < n; ++i)
  {
    CheckRigid(markerToReference[i], "marker pose " + std::to_string(i));
    CheckRigid(boardToCamera[i], "board pose " + std::to_string(i));
  }
  const double range = RotationRangeDegrees(markerToReference);
  if (range < options.MinimumRotationDegrees)
  {
    throw std::invalid_argument("the marker rotates by only " + std::to_string(range) + " degrees between views; " +
      "hand-eye calibration needs at least " + std::to_string(options.MinimumRotationDegrees) +
      " degrees about two different axes");
  }
  std::vector<cv::Mat> rGripper, tGripper, rTarget, tTarget;
  for (std::size_t i = 0; i < n; ++i)
  {
    rGripper.push_back(Rotation(markerToReference[i]));
    tGripper.push_back(Translation(markerToReference[i]));
    rTarget.push_back(Rotation(boardToCamera[i]));
    tTarget.push_back(Translation(boardToCamera[i]));
  }
  cv::HandEyeCalibrationMethod method = cv::CALIB_HAND_EYE_TSAI;
  for (const MethodName& m : Methods)
  {
    if (m.Method == options.Method)
    {
      method = m.Cv;
    }
  }
  cv::Mat r, t;
  try
  {
    cv::calibrateHandEye(rGripper, tGripper, rTarget, tTarget, r, t, method);
  }
  catch (const cv::Exception& e)
  {
    throw std::runtime_error("hand-eye calibration (" + HandEyeMethodToString(options.Method) + ") failed: " + e.msg);
  }
  HandEyeResult result;
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      result.CameraToMarker(i, j) = r.at<double>(i, j);
    }
    result.CameraToMarker(i, 3) = t.at<double>(i);
  }
  if (!result.CameraToMarker.allFinite())
  {
    throw std::runtime_error("hand-eye calibration (" + HandEyeMethodToString(options.Method) +
      ") gave no finite solution: are the poses paired correctly?");
  }
  std::vector<Eigen::Matrix4d> boards;
  for (std::size_t i = 0; i < n; ++i)
  {
    boards.push_back(markerToReference[i] * result.CameraToMarker * boardToCamera[i]);
  }
  result.BoardToReference = AverageRigid(boards);

  Points3 points = boardPoints;
  if (points.empty())
  {
    points = { { 0, 0, 0 }, { 100, 0, 0 }, { 100, 100, 0 }, { 0, 100, 0 } };
  }
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i)
  {
    double viewSum = 0.0;
    for (const Eigen::Vector3d& p : points)
    {
      viewSum += (Apply(boards[i], p) - Apply(result.BoardToReference, p)).squaredNorm();
    }
    sum += viewSum;
    result.ViewReconstructionErrors.push_back(std::sqrt(viewSum / static_cast<double>(points.size())));
  }
  result.RmsReconstructionError = std::sqrt(sum / static_cast<double>(n * points.size()));
  return result;
}

void AddProjectionErrors(HandEyeResult& result, const CameraModel& camera,
  const std::vector<Eigen::Matrix4d>& markerToReference, const std::vector<Points3>& objectPoints,
  const std::vector<Pixels>& imagePoints)
{
  const std::size_t n = markerToReference.size();
  if (objectPoints.size() != n || imagePoints.size() != n)
  {
    throw std::invalid_argument("projection error: " + std::to_string(n) + " marker poses, " +
      std::to_string(objectPoints.size()) + " object point sets and " + std::to_string(imagePoints.size()) +
      " image point sets");
  }
  result.ViewProjectionErrors.clear();
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < n; ++i)
  {
    if (objectPoints[i].size() != imagePoints[i].size() || objectPoints[i].empty())
    {
      throw std::invalid_argument("projection error: view " + std::to_string(i) + " has " +
        std::to_string(objectPoints[i].size()) + " object points and " + std::to_string(imagePoints[i].size()) +
        " image points");
    }
    const Eigen::Matrix4d boardToCamera =
      InvertRigid(markerToReference[i] * result.CameraToMarker) * result.BoardToReference;
    const Pixels projected = camera.Project(objectPoints[i], boardToCamera);
    double viewSum = 0.0;
    for (std::size_t k = 0; k < projected.size(); ++k)
    {
      viewSum += (projected[k] - imagePoints[i][k]).squaredNorm();
    }
    sum += viewSum;
    count += projected.size();
    result.ViewProjectionErrors.push_back(std::sqrt(viewSum / static_cast<double>(projected.size())));
  }
  result.RmsProjectionError = std::sqrt(sum / static_cast<double>(count));
}
} // namespace calibration
} // namespace lapnav
