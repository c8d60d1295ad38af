#include "CameraCalibration.h"

#include "CalibrationFileUtilities.h"
#include "PivotCalibration.h"

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

namespace lapnav
{
namespace calibration
{
namespace
{
const std::map<std::string, int>& Dictionaries()
{
  static const std::map<std::string, int> names = {
    { "DICT_4X4_50", cv::aruco::DICT_4X4_50 }, { "DICT_4X4_100", cv::aruco::DICT_4X4_100 },
    { "DICT_4X4_250", cv::aruco::DICT_4X4_250 }, { "DICT_4X4_1000", cv::aruco::DICT_4X4_1000 },
    { "DICT_5X5_50", cv::aruco::DICT_5X5_50 }, { "DICT_5X5_100", cv::aruco::DICT_5X5_100 },
    { "DICT_5X5_250", cv::aruco::DICT_5X5_250 }, { "DICT_5X5_1000", cv::aruco::DICT_5X5_1000 },
    { "DICT_6X6_50", cv::aruco::DICT_6X6_50 }, { "DICT_6X6_100", cv::aruco::DICT_6X6_100 },
    { "DICT_6X6_250", cv::aruco::DICT_6X6_250 }, { "DICT_6X6_1000", cv::aruco::DICT_6X6_1000 },
    { "DICT_7X7_50", cv::aruco::DICT_7X7_50 }, { "DICT_7X7_100", cv::aruco::DICT_7X7_100 },
    { "DICT_7X7_250", cv::aruco::DICT_7X7_250 }, { "DICT_7X7_1000", cv::aruco::DICT_7X7_1000 },
    { "DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL },
  };
  return names;
}

cv::Ptr<cv::aruco::CharucoBoard> MakeCharucoBoard(const BoardSpec& board)
{
  cv::Ptr<cv::aruco::Dictionary> dictionary = cv::aruco::getPredefinedDictionary(Dictionaries().at(board.Dictionary));
  return cv::aruco::CharucoBoard::create(board.Columns, board.Rows, static_cast<float>(board.SquareSize),
    static_cast<float>(board.MarkerSize), dictionary);
}

cv::Mat ToCv(const Eigen::Matrix3d& k)
{
  cv::Mat m(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      m.at<double>(r, c) = k(r, c);
    }
  }
  return m;
}

Eigen::Matrix3d Matrix3FromCv(const cv::Mat& m)
{
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      e(r, c) = m.at<double>(r, c);
    }
  }
  return e;
}

cv::Mat DistortionToCv(const std::vector<double>& d)
{
  cv::Mat m = cv::Mat::zeros(1, std::max<int>(5, static_cast<int>(d.size())), CV_64F);
  for (std::size_t i = 0; i < d.size(); ++i)
  {
    m.at<double>(0, static_cast<int>(i)) = d[i];
  }
  return m;
}

std::vector<double> DistortionFromCv(const cv::Mat& m, int count)
{
  std::vector<double> d;
  for (int i = 0; i < count && i < static_cast<int>(m.total()); ++i)
  {
    d.push_back(m.at<double>(i));
  }
  return d;
}

Eigen::Matrix4d PoseFromCv(const cv::Mat& rvec, const cv::Mat& tvec)
{
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = Matrix3FromCv(r);
  for (int i = 0; i < 3; ++i)
  {
    pose(i, 3) = tvec.at<double>(i);
  }
  return pose;
}

void CheckView(const BoardView& view, int minimumCorners, const std::string& label)
{
  if (view.ObjectPoints.size() != view.ImagePoints.size() || (!view.Ids.empty() && view.Ids.size() != view.ImagePoints.size()))
  {
    throw std::invalid_argument(label + " '" + view.Name + "' has " + std::to_string(view.ObjectPoints.size()) +
      " object points, " + std::to_string(view.ImagePoints.size()) + " image points and " +
      std::to_string(view.Ids.size()) + " ids: the counts must match");
  }
  if (static_cast<int>(view.ImagePoints.size()) < minimumCorners)
  {
    throw std::invalid_argument(label + " '" + view.Name + "' has " + std::to_string(view.ImagePoints.size()) +
      " corners, at least " + std::to_string(minimumCorners) + " are needed");
  }
  for (std::size_t i = 0; i < view.ImagePoints.size(); ++i)
  {
    if (!view.ObjectPoints[i].allFinite() || !view.ImagePoints[i].allFinite())
    {
      throw std::invalid_argument(label + " '" + view.Name + "' has a NaN or infinite point");
    }
  }
}

void CheckSize(int width, int height)
{
  if (width <= 0 || height <= 0 || width > 100000 || height > 100000)
  {
    throw std::invalid_argument("image size " + std::to_string(width) + "x" + std::to_string(height) +
      " is out of range");
  }
}

std::vector<cv::Point3f> ObjectCv(const BoardView& v)
{
  std::vector<cv::Point3f> p;
  for (const Eigen::Vector3d& x : v.ObjectPoints)
  {
    p.emplace_back(static_cast<float>(x.x()), static_cast<float>(x.y()), static_cast<float>(x.z()));
  }
  return p;
}

std::vector<cv::Point2f> ImageCv(const BoardView& v)
{
  std::vector<cv::Point2f> p;
  for (const Eigen::Vector2d& x : v.ImagePoints)
  {
    p.emplace_back(static_cast<float>(x.x()), static_cast<float>(x.y()));
  }
  return p;
}

int CalibrationFlags(const CameraCalibrationOptions& options)
{
  int flags = 0;
  switch (options.DistortionCoefficients)
  {
    case 4:
      flags |= cv::CALIB_FIX_K3;
      break;
    case 5:
      break;
    case 8:
      flags |= cv::CALIB_RATIONAL_MODEL;
      break;
    default:
      throw std::invalid_argument("distortion model of " + std::to_string(options.DistortionCoefficients) +
        " coefficients is not offered (4, 5 or 8)");
  }
  if (options.FixAspectRatio)
  {
    flags |= cv::CALIB_FIX_ASPECT_RATIO;
  }
  if (options.ZeroTangentDistortion)
  {
    flags |= cv::CALIB_ZERO_TANGENT_DIST;
  }
  if (options.FixPrincipalPoint)
  {
    flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
  }
  return flags;
}

double ViewRms(const CameraModel& camera, const BoardView& view, const Eigen::Matrix4d& pose)
{
  const Pixels projected = camera.Project(view.ObjectPoints, pose);
  double sum = 0.0;
  for (std::size_t i = 0; i < projected.size(); ++i)
  {
    sum += (projected[i] - view.ImagePoints[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(std::max<std::size_t>(1, projected.size())));
}
} // namespace

void BoardSpec::Validate() const
{
  const int minimum = this->Type == BoardType::Chessboard ? 2 : 3;
  if (this->Columns < minimum || this->Rows < minimum || this->Columns > 200 || this->Rows > 200)
  {
    throw std::invalid_argument("board of " + std::to_string(this->Columns) + "x" + std::to_string(this->Rows) +
      (this->Type == BoardType::Chessboard ? " inner corners" : " squares") + " is out of range (" +
      std::to_string(minimum) + " to 200 each way)");
  }
  if (!(this->SquareSize > 0.0) || !std::isfinite(this->SquareSize))
  {
    throw std::invalid_argument("board square size must be a positive number of mm");
  }
  if (this->Type == BoardType::ChArUco)
  {
    if (!(this->MarkerSize > 0.0 && this->MarkerSize < this->SquareSize))
    {
      throw std::invalid_argument("ChArUco marker size must be positive and smaller than the square size");
    }
    if (!Dictionaries().count(this->Dictionary))
    {
      throw std::invalid_argument("unknown ArUco dictionary '" + this->Dictionary + "' (e.g. DICT_4X4_50)");
    }
    const int markers = (this->Columns * this->Rows) / 2;
    const std::string& d = this->Dictionary;
    const int available = std::stoi(d.substr(d.rfind('_') + 1) == "ORIGINAL" ? "1024" : d.substr(d.rfind('_') + 1));
    if (markers > available)
    {
      throw std::invalid_argument("a ChArUco board of " + std::to_string(this->Columns) + "x" +
        std::to_string(this->Rows) + " squares needs " + std::to_string(markers) + " markers; " + d + " has " +
        std::to_string(available));
    }
  }
}

int BoardSpec::CornerCount() const
{
  return this->Type == BoardType::Chessboard ? this->Columns * this->Rows : (this->Columns - 1) * (this->Rows - 1);
}

Eigen::Vector3d BoardSpec::CornerPosition(int id) const
{
  if (id < 0 || id >= this->CornerCount())
  {
    throw std::invalid_argument("corner id " + std::to_string(id) + " is outside the board");
  }
  if (this->Type == BoardType::Chessboard)
  {
    return Eigen::Vector3d((id % this->Columns) * this->SquareSize, (id / this->Columns) * this->SquareSize, 0.0);
  }
  // OpenCV's ChArUco corners: the inner corners, id along x first, from the
  // first square's far corner.
  const int columns = this->Columns - 1;
  return Eigen::Vector3d((id % columns + 1) * this->SquareSize, (id / columns + 1) * this->SquareSize, 0.0);
}

BoardType BoardTypeFromString(const std::string& name)
{
  if (name == "chessboard")
  {
    return BoardType::Chessboard;
  }
  if (name == "charuco")
  {
    return BoardType::ChArUco;
  }
  throw std::invalid_argument("unknown board '" + name + "' (expected chessboard or charuco)");
}

void ParseBoardSize(const std::string& text, int& columns, int& rows)
{
  const std::size_t x = text.find_first_of("xX");
  bool ok = x != std::string::npos && x > 0 && x + 1 < text.size();
  if (ok)
  {
    const std::string a = text.substr(0, x);
    const std::string b = text.substr(x + 1);
    ok = std::all_of(a.begin(), a.end(), ::isdigit) && std::all_of(b.begin(), b.end(), ::isdigit) && a.size() < 5 &&
      b.size() < 5;
    if (ok)
    {
      columns = std::stoi(a);
      rows = std::stoi(b);
    }
  }
  if (!ok)
  {
    throw std::invalid_argument("board size '" + text + "' is not COLUMNSxROWS (e.g. 9x6)");
  }
}

DetectionResult DetectBoard(const std::string& imagePath, const BoardSpec& board, const DetectionOptions& options)
{
  board.Validate();
  if (options.SubpixelWindow < 0 || options.SubpixelWindow > 50)
  {
    throw std::invalid_argument("sub-pixel window " + std::to_string(options.SubpixelWindow) + " is out of range (0 to 50)");
  }
  cv::Mat image;
  try
  {
    image = cv::imread(imagePath, cv::IMREAD_GRAYSCALE);
  }
  catch (const cv::Exception&)
  {
    image.release();
  }
  if (image.empty())
  {
    throw std::runtime_error("'" + imagePath + "' is not a readable image");
  }
  DetectionResult result;
  result.Width = image.cols;
  result.Height = image.rows;
  result.View.Name = imagePath;
  if (board.Type == BoardType::Chessboard)
  {
    std::vector<cv::Point2f> corners;
    const bool found = cv::findChessboardCorners(image, cv::Size(board.Columns, board.Rows), corners,
      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (!found || static_cast<int>(corners.size()) != board.CornerCount())
    {
      return result;
    }
    // The refinement window must stay inside one square of the view, or a
    // neighbouring corner pulls the estimate: half of the smallest spacing
    // between adjacent corners, at most OpenCV's customary 11.
    double spacing = std::numeric_limits<double>::infinity();
    for (int y = 0; y < board.Rows; ++y)
    {
      for (int x = 0; x < board.Columns; ++x)
      {
        const cv::Point2f& c = corners[static_cast<std::size_t>(y * board.Columns + x)];
        if (x + 1 < board.Columns)
        {
          spacing = std::min(spacing, cv::norm(c - corners[static_cast<std::size_t>(y * board.Columns + x + 1)]));
        }
        if (y + 1 < board.Rows)
        {
          spacing = std::min(spacing, cv::norm(c - corners[static_cast<std::size_t>((y + 1) * board.Columns + x)]));
        }
      }
    }
    const int half = options.SubpixelWindow > 0 ? options.SubpixelWindow
                                                : std::max(2, std::min(11, static_cast<int>(spacing / 2.0) - 1));
    cv::cornerSubPix(image, corners, cv::Size(half, half), cv::Size(-1, -1),
      cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
    for (int i = 0; i < board.CornerCount(); ++i)
    {
      result.View.Ids.push_back(i);
      result.View.ObjectPoints.push_back(board.CornerPosition(i));
      result.View.ImagePoints.emplace_back(corners[static_cast<std::size_t>(i)].x, corners[static_cast<std::size_t>(i)].y);
    }
    result.Found = true;
    return result;
  }
  cv::Ptr<cv::aruco::CharucoBoard> charuco = MakeCharucoBoard(board);
  std::vector<std::vector<cv::Point2f>> markerCorners;
  std::vector<int> markerIds;
  cv::aruco::detectMarkers(image, charuco->dictionary, markerCorners, markerIds);
  if (markerIds.empty())
  {
    return result;
  }
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(markerCorners, markerIds, image, charuco, corners, ids);
  if (ids.size() < 6)
  {
    return result;
  }
  for (std::size_t i = 0; i < ids.size(); ++i)
  {
    const cv::Point3f& p = charuco->chessboardCorners[static_cast<std::size_t>(ids[i])];
    result.View.Ids.push_back(ids[i]);
    result.View.ObjectPoints.emplace_back(p.x, p.y, p.z);
    result.View.ImagePoints.emplace_back(corners[i].x, corners[i].y);
  }
  result.Found = true;
  return result;
}

void WriteCharucoBoardImage(const BoardSpec& board, int width, int height, int marginPixels, const std::string& path)
{
  board.Validate();
  if (board.Type != BoardType::ChArUco)
  {
    throw std::invalid_argument("only ChArUco boards are drawn");
  }
  CheckSize(width, height);
  cv::Mat image;
  MakeCharucoBoard(board)->draw(cv::Size(width, height), image, marginPixels, 1);
  detail::WriteAtomically(path, [&](const std::string& temporary) {
    if (!cv::imwrite(temporary, image))
    {
      throw std::runtime_error("cannot write the image '" + path + "'");
    }
  });
}

CameraCalibrationResult CalibrateCamera(const std::vector<BoardView>& views, int width, int height,
  const CameraCalibrationOptions& options)
{
  CheckSize(width, height);
  const int flags = CalibrationFlags(options);
  if (static_cast<int>(views.size()) < std::max(options.MinimumViews, 1))
  {
    throw std::invalid_argument("camera calibration needs at least " + std::to_string(std::max(options.MinimumViews, 1)) +
      " views with the board found, got " + std::to_string(views.size()));
  }
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  for (const BoardView& v : views)
  {
    CheckView(v, std::max(options.MinimumCornersPerView, 4), "view");
    object.push_back(ObjectCv(v));
    image.push_back(ImageCv(v));
  }
  cv::Mat k = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat d;
  std::vector<cv::Mat> rvecs, tvecs;
  double rms = 0.0;
  try
  {
    rms = cv::calibrateCamera(object, image, cv::Size(width, height), k, d, rvecs, tvecs, flags,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  }
  catch (const cv::Exception& e)
  {
    throw std::runtime_error("camera calibration failed: " + e.msg);
  }
  CameraCalibrationResult result;
  result.RmsReprojectionError = rms;
  result.Camera.Intrinsics = Matrix3FromCv(k);
  result.Camera.Distortion = DistortionFromCv(d, options.DistortionCoefficients);
  result.Camera.Width = width;
  result.Camera.Height = height;
  if (!std::isfinite(rms) || !result.Camera.Intrinsics.allFinite())
  {
    throw std::runtime_error("camera calibration diverged (RMS " + std::to_string(rms) + " px)");
  }
  for (std::size_t i = 0; i < views.size(); ++i)
  {
    result.BoardToCamera.push_back(PoseFromCv(rvecs[i], tvecs[i]));
    result.ViewNames.push_back(views[i].Name);
    result.ViewRmsErrors.push_back(ViewRms(result.Camera, views[i], result.BoardToCamera.back()));
  }
  return result;
}

std::vector<double> ReprojectionErrors(const CameraModel& camera, const std::vector<BoardView>& views,
  const std::vector<Eigen::Matrix4d>& boardToCamera)
{
  if (views.size() != boardToCamera.size())
  {
    throw std::invalid_argument(std::to_string(views.size()) + " views but " + std::to_string(boardToCamera.size()) +
      " board poses");
  }
  std::vector<double> errors;
  for (std::size_t i = 0; i < views.size(); ++i)
  {
    CheckView(views[i], 1, "view");
    errors.push_back(ViewRms(camera, views[i], boardToCamera[i]));
  }
  return errors;
}

Eigen::Matrix4d EstimateBoardPose(const CameraModel& camera, const BoardView& view)
{
  camera.Validate();
  CheckView(view, 4, "view");
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(ObjectCv(view), ImageCv(view), ToCv(camera.Intrinsics), DistortionToCv(camera.Distortion), rvec,
        tvec, false, cv::SOLVEPNP_ITERATIVE))
  {
    throw std::runtime_error("the board pose of '" + view.Name + "' could not be estimated");
  }
  return PoseFromCv(rvec, tvec);
}

StereoCalibrationResult CalibrateStereo(const std::vector<BoardView>& left, const std::vector<BoardView>& right,
  int width, int height, const StereoCalibrationOptions& options)
{
  if (left.size() != right.size())
  {
    throw std::invalid_argument(std::to_string(left.size()) + " left views but " + std::to_string(right.size()) +
      " right views: stereo calibration pairs them one to one");
  }
  CheckSize(width, height);
  const int flags = CalibrationFlags(options.Mono);
  StereoCalibrationResult result;
  result.Left = CalibrateCamera(left, width, height, options.Mono);
  result.Right = CalibrateCamera(right, width, height, options.Mono);

  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> imageLeft, imageRight;
  for (std::size_t i = 0; i < left.size(); ++i)
  {
    const BoardView& l = left[i];
    const BoardView& r = right[i];
    // Corners pair by id (chessboards: by position in the detection order).
    std::map<int, std::size_t> rightById;
    for (std::size_t k = 0; k < r.ImagePoints.size(); ++k)
    {
      rightById[r.Ids.empty() ? static_cast<int>(k) : r.Ids[k]] = k;
    }
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> pl, pr;
    for (std::size_t k = 0; k < l.ImagePoints.size(); ++k)
    {
      const int id = l.Ids.empty() ? static_cast<int>(k) : l.Ids[k];
      const auto match = rightById.find(id);
      if (match == rightById.end())
      {
        continue;
      }
      const Eigen::Vector3d& p = l.ObjectPoints[k];
      o.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
      pl.emplace_back(static_cast<float>(l.ImagePoints[k].x()), static_cast<float>(l.ImagePoints[k].y()));
      const Eigen::Vector2d& q = r.ImagePoints[match->second];
      pr.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()));
    }
    if (static_cast<int>(o.size()) >= std::max(options.Mono.MinimumCornersPerView, 4))
    {
      object.push_back(o);
      imageLeft.push_back(pl);
      imageRight.push_back(pr);
      result.PairNames.push_back(l.Name + " + " + r.Name);
    }
  }
  if (static_cast<int>(object.size()) < std::max(options.Mono.MinimumViews, 1))
  {
    throw std::invalid_argument("stereo calibration needs at least " + std::to_string(std::max(options.Mono.MinimumViews, 1)) +
      " pairs with the board in both views, got " + std::to_string(object.size()));
  }
  cv::Mat k1 = ToCv(result.Left.Camera.Intrinsics), k2 = ToCv(result.Right.Camera.Intrinsics);
  cv::Mat d1 = DistortionToCv(result.Left.Camera.Distortion), d2 = DistortionToCv(result.Right.Camera.Distortion);
  if (options.Mono.DistortionCoefficients == 8)
  {
    d1 = d1.colRange(0, 8).clone();
    d2 = d2.colRange(0, 8).clone();
  }
  cv::Mat r, t, e, f;
  double rms = 0.0;
  try
  {
    rms = cv::stereoCalibrate(object, imageLeft, imageRight, k1, d1, k2, d2, cv::Size(width, height), r, t, e, f,
      flags | (options.FixIntrinsics ? cv::CALIB_FIX_INTRINSIC : cv::CALIB_USE_INTRINSIC_GUESS),
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  }
  catch (const cv::Exception& ex)
  {
    throw std::runtime_error("stereo calibration failed: " + ex.msg);
  }
  result.RmsReprojectionError = rms;
  result.Stereo.Left = result.Left.Camera;
  result.Stereo.Right = result.Right.Camera;
  result.Stereo.Left.Intrinsics = Matrix3FromCv(k1);
  result.Stereo.Right.Intrinsics = Matrix3FromCv(k2);
  result.Stereo.Left.Distortion = DistortionFromCv(d1, options.Mono.DistortionCoefficients);
  result.Stereo.Right.Distortion = DistortionFromCv(d2, options.Mono.DistortionCoefficients);
  result.Stereo.LeftToRight.topLeftCorner<3, 3>() = Matrix3FromCv(r);
  for (int i = 0; i < 3; ++i)
  {
    result.Stereo.LeftToRight(i, 3) = t.at<double>(i);
  }
  result.Essential = Matrix3FromCv(e);
  result.Fundamental = Matrix3FromCv(f);
  if (!std::isfinite(rms) || !result.Stereo.LeftToRight.allFinite())
  {
    throw std::runtime_error("stereo calibration diverged (RMS " + std::to_string(rms) + " px)");
  }
  return result;
}

StereoRectification RectifyStereo(const StereoCalibration& stereo, double alpha)
{
  stereo.Validate();
  if (stereo.Left.Width <= 0 || stereo.Left.Height <= 0)
  {
    throw std::invalid_argument("stereo rectification needs the image size of the calibration");
  }
  cv::Mat r = ToCv(stereo.LeftToRight.topLeftCorner<3, 3>());
  cv::Mat t = (cv::Mat_<double>(3, 1) << stereo.LeftToRight(0, 3), stereo.LeftToRight(1, 3), stereo.LeftToRight(2, 3));
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(ToCv(stereo.Left.Intrinsics), DistortionToCv(stereo.Left.Distortion), ToCv(stereo.Right.Intrinsics),
    DistortionToCv(stereo.Right.Distortion), cv::Size(stereo.Left.Width, stereo.Left.Height), r, t, r1, r2, p1, p2, q,
    cv::CALIB_ZERO_DISPARITY, alpha);
  StereoRectification out;
  out.LeftRotation = Matrix3FromCv(r1);
  out.RightRotation = Matrix3FromCv(r2);
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      out.LeftProjection(i, j) = p1.at<double>(i, j);
      out.RightProjection(i, j) = p2.at<double>(i, j);
    }
  }
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      out.DisparityToDepth(i, j) = q.at<double>(i, j);
    }
  }
  return out;
}

void RectifyImageFiles(const StereoCalibration& stereo, const StereoRectification& rectification,
  const std::string& leftInput, const std::string& rightInput, const std::string& leftOutput,
  const std::string& rightOutput)
{
  stereo.Validate();
  auto one = [&](const CameraModel& camera, const Eigen::Matrix3d& rotation, const Eigen::Matrix<double, 3, 4>& projection,
               const std::string& input, const std::string& output) {
    cv::Mat image = cv::imread(input, cv::IMREAD_UNCHANGED);
    if (image.empty())
    {
      throw std::runtime_error("'" + input + "' is not a readable image");
    }
    cv::Mat p(3, 4, CV_64F);
    for (int i = 0; i < 3; ++i)
    {
      for (int j = 0; j < 4; ++j)
      {
        p.at<double>(i, j) = projection(i, j);
      }
    }
    cv::Mat mapX, mapY, rectified;
    cv::initUndistortRectifyMap(ToCv(camera.Intrinsics), DistortionToCv(camera.Distortion), ToCv(rotation), p,
      image.size(), CV_32FC1, mapX, mapY);
    cv::remap(image, rectified, mapX, mapY, cv::INTER_LINEAR);
    detail::WriteAtomically(output, [&](const std::string& temporary) {
      if (!cv::imwrite(temporary, rectified))
      {
        throw std::runtime_error("cannot write the image '" + output + "'");
      }
    });
  };
  one(stereo.Left, rectification.LeftRotation, rectification.LeftProjection, leftInput, leftOutput);
  one(stereo.Right, rectification.RightRotation, rectification.RightProjection, rightInput, rightOutput);
}

void WriteStereoRectification(const StereoRectification& rectification, const std::string& path)
{
  if (!detail::HasOpenCVStorageExtension(path))
  {
    throw std::invalid_argument("'" + path + "': a rectification file ends with .yml, .yaml, .xml or .json");
  }
  auto toCv = [](const auto& e) {
    cv::Mat m(static_cast<int>(e.rows()), static_cast<int>(e.cols()), CV_64F);
    for (int r = 0; r < m.rows; ++r)
    {
      for (int c = 0; c < m.cols; ++c)
      {
        m.at<double>(r, c) = e(r, c);
      }
    }
    return m;
  };
  detail::WriteAtomically(path, [&](const std::string& temporary) {
    cv::FileStorage storage(temporary, cv::FileStorage::WRITE);
    if (!storage.isOpened())
    {
      throw std::runtime_error("cannot write '" + path + "'");
    }
    storage << "R1" << toCv(rectification.LeftRotation) << "R2" << toCv(rectification.RightRotation);
    storage << "P1" << toCv(rectification.LeftProjection) << "P2" << toCv(rectification.RightProjection);
    storage << "Q" << toCv(rectification.DisparityToDepth);
    storage.release();
  });
}
} // namespace calibration
} // namespace lapnav
