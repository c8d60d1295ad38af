// Dense stereo surface patches from a calibrated stereo laparoscope, as in
// the liver paper (Thompson et al., SPIE Medical Imaging 2015, section 2.3):
// undistortion and rectification (Bouguet's algorithm, OpenCV stereoRectify),
// dense disparity by semi-global matching (Hirschmuller, IEEE PAMI 2008;
// OpenCV StereoSGBM), and triangulation by the midpoint of the two rays'
// closest approach (Hartley and Zisserman, 2nd ed., section 12.2) or by
// OpenCV's reprojection matrix Q. Points are in left-camera coordinates
// (OpenCV axes: x right, y down, z forward), millimetres.
#ifndef lapnav_reconstruction_StereoReconstruction_h
#define lapnav_reconstruction_StereoReconstruction_h

#include "ImageIO.h"

#include "CameraModel.h"

#include <Eigen/Core>

#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace lapnav
{
namespace reconstruction
{
using Points = std::vector<Eigen::Vector3d>;
using Colours = std::vector<std::array<std::uint8_t, 3>>;
using ProgressCallback = std::function<void(double fraction, const std::string& stage)>;

enum class DisparityMethod
{
  SemiGlobal,        ///< cv::StereoSGBM, MODE_SGBM (5 directions)
  SemiGlobalThreeWay, ///< cv::StereoSGBM, MODE_SGBM_3WAY (faster, threaded)
  SemiGlobalFull,    ///< cv::StereoSGBM, MODE_HH (8 directions, more memory)
  BlockMatching      ///< cv::StereoBM (sum of absolute differences)
};

/// OpenCV StereoSGBM's parameters, exposed one for one. P1 and P2 of 0 mean
/// OpenCV's recommended 8 and 32 times BlockSize^2 (grey images).
struct DisparityOptions
{
  /// The 3-way matcher by default: 2-3 times faster than the 5-direction one
  /// (it is threaded) at the same accuracy on the synthetic ground truth.
  DisparityMethod Method = DisparityMethod::SemiGlobalThreeWay;
  int MinDisparity = 0;
  int NumDisparities = 64; ///< a positive multiple of 16
  int BlockSize = 5;       ///< odd, 1 to 51 (5 to 51 for BlockMatching)
  int P1 = 0;
  int P2 = 0;
  int Disp12MaxDiff = 1;
  int PreFilterCap = 63;
  int UniquenessRatio = 10;
  int SpeckleWindowSize = 100;
  int SpeckleRange = 2;
};

enum class TriangulationMethod
{
  Midpoint, ///< midpoint of the rays' closest approach (the liver paper)
  OpenCV    ///< cv::reprojectImageTo3D with stereoRectify's Q
};

struct ReconstructionOptions
{
  DisparityOptions Disparity;
  TriangulationMethod Triangulation = TriangulationMethod::Midpoint;
  /// Points outside [MinimumDepth, MaximumDepth] (left camera z, mm) are dropped.
  double MinimumDepth = 1.0;
  double MaximumDepth = 500.0;
  /// stereoRectify's free scaling: 0 keeps only valid pixels, 1 keeps all,
  /// -1 lets OpenCV choose.
  double RectificationAlpha = 0.0;
  /// Keep every Step-th pixel in x and y (1 keeps all).
  int Step = 1;
  ProgressCallback Progress;
};

/// Rectification maps for one rig and one image size, computed once and used
/// for every frame of a sequence. Immutable after construction.
class StereoRectification
{
public:
  /// Throws std::invalid_argument for an invalid calibration or size, and
  /// "vertical" for a rig whose rectified baseline is not horizontal.
  StereoRectification(const calibration::StereoCalibration& stereo, int width, int height, double alpha = 0.0);
  ~StereoRectification();
  StereoRectification(const StereoRectification&) = delete;
  StereoRectification& operator=(const StereoRectification&) = delete;

  int Width() const;
  int Height() const;
  /// Rectified focal length (pixels), principal point and baseline (mm).
  double Focal() const;
  Eigen::Vector2d PrincipalPoint() const;
  double Baseline() const;
  /// Maps rectified-left coordinates to left-camera coordinates (R1^T).
  Eigen::Matrix3d RectifiedToLeft() const;
  /// The 4x4 disparity-to-depth matrix Q of stereoRectify.
  Eigen::Matrix4d Q() const;

  struct Internal;
  const Internal& Impl() const { return *this->Data; }

private:
  std::unique_ptr<Internal> Data;
};

/// One surface patch: the points, their colours from the left image and
/// what was kept at each stage.
struct StereoPatch
{
  Points PointsInCamera; ///< left camera, mm
  Colours PointColours;  ///< one RGB per point
  std::vector<Eigen::Vector2d> RectifiedPixels; ///< rectified-left (x, y) of each point
  int MaskPixels = 0;       ///< rectified pixels inside the organ mask
  int ValidDisparities = 0; ///< of those, with a valid disparity
  int OutsideDepthLimits = 0;
  /// The disparity map (pixels, NaN where invalid) of the rectified left image.
  std::vector<float> Disparity;
  int RectifiedWidth = 0;
  int RectifiedHeight = 0;
};

/// Reconstructs one stereo pair. `mask` (same size as the images, non-zero =
/// organ) may be empty for none. Throws std::invalid_argument for images of
/// different sizes ("sizes differ"), a size other than the rectification's,
/// a mask that selects nothing ("mask selects no pixel") or bad options, and
/// std::runtime_error "no valid disparity" when nothing could be matched.
StereoPatch ReconstructStereoPair(const StereoRectification& rig, const Image& left, const Image& right,
  const Image& mask, const ReconstructionOptions& options = {});
/// The same, preparing the rectification for this pair's size.
StereoPatch ReconstructStereoPair(const calibration::StereoCalibration& stereo, const Image& left,
  const Image& right, const Image& mask, const ReconstructionOptions& options = {});

/// The dense disparity alone, on already rectified images (for tests and the
/// benchmark): pixels, NaN where invalid.
std::vector<float> ComputeDisparity(const Image& rectifiedLeft, const Image& rectifiedRight,
  const DisparityOptions& options);

struct RayMidpoint
{
  Eigen::Vector3d Point = Eigen::Vector3d::Zero(); ///< midpoint of the closest approach
  double Gap = 0.0;  ///< distance between the rays there, mm
  bool Valid = false; ///< false for parallel rays or a point behind either origin
};
/// Midpoint of the closest approach of rays o1 + s d1 and o2 + t d2 (s, t > 0).
RayMidpoint TriangulateMidpoint(const Eigen::Vector3d& origin1, const Eigen::Vector3d& direction1,
  const Eigen::Vector3d& origin2, const Eigen::Vector3d& direction2);
/// Landmarks picked in both (distorted) images, triangulated by the ray
/// midpoint; left-camera coordinates. Throws std::invalid_argument when the
/// counts differ or a pixel is not finite.
std::vector<RayMidpoint> TriangulateStereoPixels(const calibration::StereoCalibration& stereo,
  const std::vector<Eigen::Vector2d>& leftPixels, const std::vector<Eigen::Vector2d>& rightPixels);

/// Expected depth error (mm) of a rectified rig at `depth` mm for a disparity
/// error of `disparityError` pixels: dz = z^2 dd / (f b), the first-order
/// error of z = f b / d (the liver paper's Fig. 1).
double ExpectedDepthError(double depth, double focalPixels, double baselineMm, double disparityError = 0.5);
} // namespace reconstruction
} // namespace lapnav

#endif
