#include "StereoReconstruction.h"

#include "OpenCVImage.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace lapnav
{
namespace reconstruction
{
struct StereoRectification::Internal
{
  int Width = 0;
  int Height = 0;
  cv::Mat LeftMap1, LeftMap2, RightMap1, RightMap2;
  cv::Mat Q;
  double Focal = 0.0;
  double Cx = 0.0;
  double Cy = 0.0;
  double CxRight = 0.0;
  /// Right camera centre in rectified-left coordinates is (-Tx, 0, 0).
  double Tx = 0.0;
  Eigen::Matrix3d RectifiedToLeft = Eigen::Matrix3d::Identity();
};

namespace
{
cv::Mat IntrinsicsMat(const calibration::CameraModel& camera)
{
  cv::Mat k(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      k.at<double>(r, c) = camera.Intrinsics(r, c);
    }
  }
  return k;
}

cv::Mat DistortionMat(const calibration::CameraModel& camera)
{
  if (camera.Distortion.empty())
  {
    return cv::Mat::zeros(1, 5, CV_64F);
  }
  cv::Mat d(1, static_cast<int>(camera.Distortion.size()), CV_64F);
  for (std::size_t i = 0; i < camera.Distortion.size(); ++i)
  {
    d.at<double>(0, static_cast<int>(i)) = camera.Distortion[i];
  }
  return d;
}

void RequireCalibrationSize(const calibration::CameraModel& camera, int width, int height, const std::string& which)
{
  if (camera.Width > 0 && camera.Height > 0 && (camera.Width != width || camera.Height != height))
  {
    throw std::invalid_argument("the " + which + " camera is calibrated for " + std::to_string(camera.Width) + "x" +
      std::to_string(camera.Height) + " images, not " + std::to_string(width) + "x" + std::to_string(height));
  }
}

void RequireOptions(const ReconstructionOptions& o)
{
  const DisparityOptions& d = o.Disparity;
  if (d.NumDisparities <= 0 || d.NumDisparities % 16 != 0 || d.NumDisparities > 1024)
  {
    throw std::invalid_argument("option NumDisparities must be a positive multiple of 16 up to 1024, not " +
      std::to_string(d.NumDisparities));
  }
  const int minBlock = d.Method == DisparityMethod::BlockMatching ? 5 : 1;
  if (d.BlockSize < minBlock || d.BlockSize > 51 || d.BlockSize % 2 == 0)
  {
    throw std::invalid_argument("option BlockSize must be odd, " + std::to_string(minBlock) + " to 51, not " +
      std::to_string(d.BlockSize));
  }
  if (d.P1 < 0 || d.P2 < 0 || (d.P2 > 0 && d.P2 <= d.P1))
  {
    throw std::invalid_argument("options P1, P2 must be >= 0 with P2 > P1 (got " + std::to_string(d.P1) + ", " +
      std::to_string(d.P2) + ")");
  }
  if (!(o.MinimumDepth >= 0.0) || !(o.MaximumDepth > o.MinimumDepth) || !std::isfinite(o.MaximumDepth))
  {
    throw std::invalid_argument("depth limits must satisfy 0 <= minimum < maximum < inf (got " +
      std::to_string(o.MinimumDepth) + ", " + std::to_string(o.MaximumDepth) + ")");
  }
  if (o.Step < 1 || o.Step > 64)
  {
    throw std::invalid_argument("option Step must be 1 to 64, not " + std::to_string(o.Step));
  }
  if (!(o.RectificationAlpha == -1.0 || (o.RectificationAlpha >= 0.0 && o.RectificationAlpha <= 1.0)))
  {
    throw std::invalid_argument("option RectificationAlpha must be -1 or in [0, 1], not " +
      std::to_string(o.RectificationAlpha));
  }
}

bool SameMatcherOptions(const DisparityOptions& a, const DisparityOptions& b)
{
  return a.Method == b.Method && a.MinDisparity == b.MinDisparity && a.NumDisparities == b.NumDisparities &&
    a.BlockSize == b.BlockSize && a.P1 == b.P1 && a.P2 == b.P2 && a.Disp12MaxDiff == b.Disp12MaxDiff &&
    a.PreFilterCap == b.PreFilterCap && a.UniquenessRatio == b.UniquenessRatio &&
    a.SpeckleWindowSize == b.SpeckleWindowSize && a.SpeckleRange == b.SpeckleRange;
}

cv::Ptr<cv::StereoMatcher> CreateMatcher(const DisparityOptions& d)
{
  if (d.Method == DisparityMethod::BlockMatching)
  {
    cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(d.NumDisparities, d.BlockSize);
    bm->setMinDisparity(d.MinDisparity);
    bm->setDisp12MaxDiff(d.Disp12MaxDiff);
    bm->setPreFilterCap(std::min(std::max(d.PreFilterCap, 1), 63));
    bm->setUniquenessRatio(d.UniquenessRatio);
    bm->setSpeckleWindowSize(d.SpeckleWindowSize);
    bm->setSpeckleRange(d.SpeckleRange);
    return bm;
  }
  const int area = d.BlockSize * d.BlockSize;
  const int mode = d.Method == DisparityMethod::SemiGlobalThreeWay ? cv::StereoSGBM::MODE_SGBM_3WAY
    : d.Method == DisparityMethod::SemiGlobalFull                  ? cv::StereoSGBM::MODE_HH
                                                                   : cv::StereoSGBM::MODE_SGBM;
  return cv::StereoSGBM::create(d.MinDisparity, d.NumDisparities, d.BlockSize, d.P1 > 0 ? d.P1 : 8 * area,
    d.P2 > 0 ? d.P2 : 32 * area, d.Disp12MaxDiff, d.PreFilterCap, d.UniquenessRatio, d.SpeckleWindowSize,
    d.SpeckleRange, mode);
}

/// The disparity in pixels (NaN where invalid), written into `into` when
/// given (rows x cols floats).
cv::Mat DisparityMat(const cv::Mat& greyLeft, const cv::Mat& greyRight, const DisparityOptions& d,
  float* into = nullptr)
{
  // The matcher of the last call on this thread is kept with its work
  // buffers: StereoSGBM allocates (and the system maps) several megabytes per
  // object, a tenth of a 720x576 pair's time when made anew for every frame
  // of a sequence. It holds no result: the disparity depends only on the
  // images and the options.
  thread_local DisparityOptions cachedOptions;
  thread_local cv::Ptr<cv::StereoMatcher> cachedMatcher;
  if (!cachedMatcher || !SameMatcherOptions(cachedOptions, d))
  {
    cachedMatcher = CreateMatcher(d);
    cachedOptions = d;
  }
  // SGBM 3-way asserts, the others match nothing, when no column can have
  // its whole disparity range inside the image.
  if (greyLeft.cols <= d.MinDisparity + d.NumDisparities)
  {
    throw std::runtime_error("no valid disparity possible: the images are " + std::to_string(greyLeft.cols) +
      " pixels wide, not wider than MinDisparity + NumDisparities = " +
      std::to_string(d.MinDisparity + d.NumDisparities));
  }
  cv::Mat fixedPoint;
  try
  {
    cachedMatcher->compute(greyLeft, greyRight, fixedPoint);
  }
  catch (const cv::Exception& e)
  {
    throw std::runtime_error(std::string("the disparity matcher failed: ") + e.what());
  }
  // Fixed point with 4 fractional bits; values below MinDisparity mark no match.
  cv::Mat disparity = into ? cv::Mat(fixedPoint.size(), CV_32F, into) : cv::Mat(fixedPoint.size(), CV_32F);
  const float invalid = std::numeric_limits<float>::quiet_NaN();
  for (int y = 0; y < fixedPoint.rows; ++y)
  {
    const short* in = fixedPoint.ptr<short>(y);
    float* out = disparity.ptr<float>(y);
    for (int x = 0; x < fixedPoint.cols; ++x)
    {
      out[x] = in[x] < d.MinDisparity * 16 ? invalid : static_cast<float>(in[x]) / 16.0f;
    }
  }
  return disparity;
}

/// A grey copy (never a view of a temporary).
cv::Mat GreyMat(const Image& image)
{
  if (image.Channels == 1)
  {
    return detail::ToMat(image).clone();
  }
  const Image grey = ToGrey(image);
  return detail::ToMat(grey).clone();
}
} // namespace

StereoRectification::StereoRectification(
  const calibration::StereoCalibration& stereo, int width, int height, double alpha)
  : Data(std::make_unique<Internal>())
{
  stereo.Validate();
  if (width <= 0 || height <= 0 || width > 20000 || height > 20000)
  {
    throw std::invalid_argument("stereo image size " + std::to_string(width) + "x" + std::to_string(height) +
      " is out of range");
  }
  RequireCalibrationSize(stereo.Left, width, height, "left");
  RequireCalibrationSize(stereo.Right, width, height, "right");
  if (stereo.Baseline() <= 1e-6)
  {
    throw std::invalid_argument("the stereo baseline is zero: LeftToRight has no translation");
  }
  cv::Mat r(3, 3, CV_64F);
  cv::Mat t(3, 1, CV_64F);
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      r.at<double>(i, j) = stereo.LeftToRight(i, j);
    }
    t.at<double>(i, 0) = stereo.LeftToRight(i, 3);
  }
  const cv::Mat k1 = IntrinsicsMat(stereo.Left);
  const cv::Mat k2 = IntrinsicsMat(stereo.Right);
  const cv::Mat d1 = DistortionMat(stereo.Left);
  const cv::Mat d2 = DistortionMat(stereo.Right);
  cv::Mat r1, r2, p1, p2, q;
  const cv::Size size(width, height);
  cv::stereoRectify(k1, d1, k2, d2, size, r, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, alpha, size);
  if (std::abs(p2.at<double>(1, 3)) > std::abs(p2.at<double>(0, 3)))
  {
    throw std::invalid_argument("the stereo rig is vertical (the right camera is above or below the left): "
                                "only horizontal rigs are supported");
  }
  cv::initUndistortRectifyMap(k1, d1, r1, p1, size, CV_16SC2, this->Data->LeftMap1, this->Data->LeftMap2);
  cv::initUndistortRectifyMap(k2, d2, r2, p2, size, CV_16SC2, this->Data->RightMap1, this->Data->RightMap2);
  this->Data->Width = width;
  this->Data->Height = height;
  this->Data->Q = q;
  this->Data->Focal = p1.at<double>(0, 0);
  this->Data->Cx = p1.at<double>(0, 2);
  this->Data->Cy = p1.at<double>(1, 2);
  this->Data->CxRight = p2.at<double>(0, 2);
  this->Data->Tx = p2.at<double>(0, 3) / p2.at<double>(0, 0);
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      this->Data->RectifiedToLeft(i, j) = r1.at<double>(j, i);
    }
  }
}

StereoRectification::~StereoRectification() = default;
int StereoRectification::Width() const
{
  return this->Data->Width;
}
int StereoRectification::Height() const
{
  return this->Data->Height;
}
double StereoRectification::Focal() const
{
  return this->Data->Focal;
}
Eigen::Vector2d StereoRectification::PrincipalPoint() const
{
  return { this->Data->Cx, this->Data->Cy };
}
double StereoRectification::Baseline() const
{
  return std::abs(this->Data->Tx);
}
Eigen::Matrix3d StereoRectification::RectifiedToLeft() const
{
  return this->Data->RectifiedToLeft;
}
Eigen::Matrix4d StereoRectification::Q() const
{
  Eigen::Matrix4d q;
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      q(i, j) = this->Data->Q.at<double>(i, j);
    }
  }
  return q;
}

std::vector<float> ComputeDisparity(const Image& rectifiedLeft, const Image& rectifiedRight,
  const DisparityOptions& options)
{
  RequireValidImage(rectifiedLeft, "left image");
  RequireValidImage(rectifiedRight, "right image");
  if (rectifiedLeft.Width != rectifiedRight.Width || rectifiedLeft.Height != rectifiedRight.Height)
  {
    throw std::invalid_argument("stereo image sizes differ");
  }
  ReconstructionOptions all;
  all.Disparity = options;
  RequireOptions(all);
  cv::Mat d = DisparityMat(GreyMat(rectifiedLeft), GreyMat(rectifiedRight), options);
  return std::vector<float>(d.begin<float>(), d.end<float>());
}

StereoPatch ReconstructStereoPair(const StereoRectification& rig, const Image& left, const Image& right,
  const Image& mask, const ReconstructionOptions& options)
{
  RequireValidImage(left, "left image");
  RequireValidImage(right, "right image");
  if (left.Width != right.Width || left.Height != right.Height)
  {
    throw std::invalid_argument("stereo image sizes differ: left " + std::to_string(left.Width) + "x" +
      std::to_string(left.Height) + ", right " + std::to_string(right.Width) + "x" + std::to_string(right.Height));
  }
  if (left.Width != rig.Width() || left.Height != rig.Height())
  {
    throw std::invalid_argument("stereo images are " + std::to_string(left.Width) + "x" +
      std::to_string(left.Height) + " but the rectification was prepared for " + std::to_string(rig.Width()) +
      "x" + std::to_string(rig.Height()));
  }
  if (!mask.Empty())
  {
    RequireValidImage(mask, "mask");
    if (mask.Width != left.Width || mask.Height != left.Height)
    {
      throw std::invalid_argument("mask size " + std::to_string(mask.Width) + "x" + std::to_string(mask.Height) +
        " differs from the image size " + std::to_string(left.Width) + "x" + std::to_string(left.Height));
    }
  }
  RequireOptions(options);
  const auto progress = [&](double f, const std::string& stage) {
    if (options.Progress)
    {
      options.Progress(f, stage);
    }
  };
  const StereoRectification::Internal& r = rig.Impl();

  progress(0.0, "rectification");
  cv::Mat leftRect, rightRect;
  cv::remap(detail::ToMat(left), leftRect, r.LeftMap1, r.LeftMap2, cv::INTER_LINEAR);
  cv::remap(detail::ToMat(right), rightRect, r.RightMap1, r.RightMap2, cv::INTER_LINEAR);
  cv::Mat maskRect;
  if (!mask.Empty())
  {
    const cv::Mat maskGrey = GreyMat(mask);
    if (cv::countNonZero(maskGrey) == 0)
    {
      throw std::invalid_argument("the organ mask selects no pixel (it is all zero)");
    }
    cv::remap(maskGrey, maskRect, r.LeftMap1, r.LeftMap2, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  }
  cv::Mat leftGrey, rightGrey;
  if (left.Channels == 3)
  {
    cv::cvtColor(leftRect, leftGrey, cv::COLOR_RGB2GRAY);
    cv::cvtColor(rightRect, rightGrey, cv::COLOR_RGB2GRAY);
  }
  else
  {
    leftGrey = leftRect;
    rightGrey = rightRect;
  }

  progress(0.2, "disparity");
  StereoPatch patch;
  patch.Disparity.resize(static_cast<std::size_t>(leftGrey.rows) * static_cast<std::size_t>(leftGrey.cols));
  const cv::Mat disparity = DisparityMat(leftGrey, rightGrey, options.Disparity, patch.Disparity.data());

  progress(0.8, "triangulation");
  patch.RectifiedWidth = disparity.cols;
  patch.RectifiedHeight = disparity.rows;
  cv::Mat cloud;
  if (options.Triangulation == TriangulationMethod::OpenCV)
  {
    cv::reprojectImageTo3D(disparity, cloud, r.Q, false, CV_32F);
  }
  const Eigen::Vector3d rightOrigin(-r.Tx, 0.0, 0.0);
  const double f = r.Focal;
  const std::size_t most = static_cast<std::size_t>((disparity.rows + options.Step - 1) / options.Step) *
    static_cast<std::size_t>((disparity.cols + options.Step - 1) / options.Step);
  patch.PointsInCamera.reserve(most);
  patch.PointColours.reserve(most);
  patch.RectifiedPixels.reserve(most);
  for (int y = 0; y < disparity.rows; y += options.Step)
  {
    const float* d = disparity.ptr<float>(y);
    const std::uint8_t* m = maskRect.empty() ? nullptr : maskRect.ptr<std::uint8_t>(y);
    const std::uint8_t* c = leftRect.ptr<std::uint8_t>(y);
    for (int x = 0; x < disparity.cols; x += options.Step)
    {
      if (m && m[x] == 0)
      {
        continue;
      }
      ++patch.MaskPixels;
      if (!(d[x] > 0.0f))
      {
        continue;
      }
      ++patch.ValidDisparities;
      Eigen::Vector3d rectified;
      if (options.Triangulation == TriangulationMethod::OpenCV)
      {
        const cv::Vec3f p = cloud.at<cv::Vec3f>(y, x);
        rectified = Eigen::Vector3d(p[0], p[1], p[2]);
      }
      else
      {
        const Eigen::Vector3d leftRay((x - r.Cx) / f, (y - r.Cy) / f, 1.0);
        const Eigen::Vector3d rightRay((x - d[x] - r.CxRight) / f, (y - r.Cy) / f, 1.0);
        const RayMidpoint mid = TriangulateMidpoint(Eigen::Vector3d::Zero(), leftRay, rightOrigin, rightRay);
        if (!mid.Valid)
        {
          ++patch.OutsideDepthLimits;
          continue;
        }
        rectified = mid.Point;
      }
      const Eigen::Vector3d p = r.RectifiedToLeft * rectified;
      if (!p.allFinite() || p.z() < options.MinimumDepth || p.z() > options.MaximumDepth)
      {
        ++patch.OutsideDepthLimits;
        continue;
      }
      patch.PointsInCamera.push_back(p);
      patch.RectifiedPixels.emplace_back(x, y);
      if (left.Channels == 3)
      {
        patch.PointColours.push_back({ c[3 * x], c[3 * x + 1], c[3 * x + 2] });
      }
      else
      {
        patch.PointColours.push_back({ c[x], c[x], c[x] });
      }
    }
  }
  if (patch.ValidDisparities == 0)
  {
    throw std::runtime_error("no valid disparity: the matcher found no correspondence in " +
      std::to_string(patch.MaskPixels) + " candidate pixels (check the images, the calibration and NumDisparities " +
      std::to_string(options.Disparity.NumDisparities) + ")");
  }
  progress(1.0, "done");
  return patch;
}

StereoPatch ReconstructStereoPair(const calibration::StereoCalibration& stereo, const Image& left,
  const Image& right, const Image& mask, const ReconstructionOptions& options)
{
  RequireValidImage(left, "left image");
  RequireValidImage(right, "right image");
  if (left.Width != right.Width || left.Height != right.Height)
  {
    throw std::invalid_argument("stereo image sizes differ: left " + std::to_string(left.Width) + "x" +
      std::to_string(left.Height) + ", right " + std::to_string(right.Width) + "x" + std::to_string(right.Height));
  }
  RequireOptions(options);
  const StereoRectification rig(stereo, left.Width, left.Height, options.RectificationAlpha);
  return ReconstructStereoPair(rig, left, right, mask, options);
}

RayMidpoint TriangulateMidpoint(const Eigen::Vector3d& o1, const Eigen::Vector3d& d1, const Eigen::Vector3d& o2,
  const Eigen::Vector3d& d2)
{
  // Minimise |o1 + s d1 - o2 - t d2|^2: the 2x2 normal equations.
  RayMidpoint result;
  const Eigen::Vector3d w = o1 - o2;
  const double a = d1.dot(d1);
  const double b = d1.dot(d2);
  const double c = d2.dot(d2);
  const double d = d1.dot(w);
  const double e = d2.dot(w);
  const double denominator = a * c - b * b;
  if (!(denominator > 1e-12 * a * c))
  {
    return result;
  }
  const double s = (b * e - c * d) / denominator;
  const double t = (a * e - b * d) / denominator;
  const Eigen::Vector3d p1 = o1 + s * d1;
  const Eigen::Vector3d p2 = o2 + t * d2;
  result.Point = 0.5 * (p1 + p2);
  result.Gap = (p1 - p2).norm();
  result.Valid = s > 0.0 && t > 0.0 && result.Point.allFinite();
  return result;
}

std::vector<RayMidpoint> TriangulateStereoPixels(const calibration::StereoCalibration& stereo,
  const std::vector<Eigen::Vector2d>& leftPixels, const std::vector<Eigen::Vector2d>& rightPixels)
{
  stereo.Validate();
  if (leftPixels.size() != rightPixels.size())
  {
    throw std::invalid_argument("landmark counts differ: " + std::to_string(leftPixels.size()) + " left, " +
      std::to_string(rightPixels.size()) + " right");
  }
  for (std::size_t i = 0; i < leftPixels.size(); ++i)
  {
    if (!leftPixels[i].allFinite() || !rightPixels[i].allFinite())
    {
      throw std::invalid_argument("landmark pixel " + std::to_string(i) + " is NaN or infinite");
    }
  }
  const calibration::Pixels leftNormal = stereo.Left.Normalize(leftPixels);
  const calibration::Pixels rightNormal = stereo.Right.Normalize(rightPixels);
  const Eigen::Matrix4d rightToLeft = stereo.RightToLeft();
  const Eigen::Vector3d rightOrigin = rightToLeft.topRightCorner<3, 1>();
  std::vector<RayMidpoint> result;
  for (std::size_t i = 0; i < leftPixels.size(); ++i)
  {
    const Eigen::Vector3d leftRay(leftNormal[i].x(), leftNormal[i].y(), 1.0);
    const Eigen::Vector3d rightRay =
      rightToLeft.topLeftCorner<3, 3>() * Eigen::Vector3d(rightNormal[i].x(), rightNormal[i].y(), 1.0);
    result.push_back(TriangulateMidpoint(Eigen::Vector3d::Zero(), leftRay, rightOrigin, rightRay));
  }
  return result;
}

double ExpectedDepthError(double depth, double focalPixels, double baselineMm, double disparityError)
{
  if (!(focalPixels > 0.0) || !(baselineMm > 0.0) || !(depth > 0.0) || !(disparityError >= 0.0))
  {
    throw std::invalid_argument("ExpectedDepthError needs depth, focal length and baseline > 0 (got depth " +
      std::to_string(depth) + ", focal " + std::to_string(focalPixels) + ", baseline " + std::to_string(baselineMm) +
      ")");
  }
  return depth * depth * disparityError / (focalPixels * baselineMm);
}
} // namespace reconstruction
} // namespace lapnav
