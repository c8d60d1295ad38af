#include "CameraModel.h"

#include "CalibrationFileUtilities.h"
#include "PivotCalibration.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <locale>
#include <map>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace lapnav
{
namespace calibration
{
namespace
{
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

cv::Mat DistortionToCv(const std::vector<double>& d)
{
  if (d.empty())
  {
    return cv::Mat();
  }
  cv::Mat m(1, static_cast<int>(d.size()), CV_64F);
  for (std::size_t i = 0; i < d.size(); ++i)
  {
    m.at<double>(0, static_cast<int>(i)) = d[i];
  }
  return m;
}

Eigen::MatrixXd FromCv(const cv::Mat& input)
{
  cv::Mat m;
  input.convertTo(m, CV_64F);
  Eigen::MatrixXd e(m.rows, m.cols * m.channels());
  for (int r = 0; r < m.rows; ++r)
  {
    const double* row = m.ptr<double>(r);
    for (int c = 0; c < m.cols * m.channels(); ++c)
    {
      e(r, c) = row[c];
    }
  }
  return e;
}

cv::Mat MatrixToCv(const Eigen::MatrixXd& e)
{
  cv::Mat m(static_cast<int>(e.rows()), static_cast<int>(e.cols()), CV_64F);
  for (int r = 0; r < m.rows; ++r)
  {
    for (int c = 0; c < m.cols; ++c)
    {
      m.at<double>(r, c) = e(r, c);
    }
  }
  return m;
}

bool AllFinite(const std::vector<double>& v)
{
  for (double x : v)
  {
    if (!std::isfinite(x))
    {
      return false;
    }
  }
  return true;
}

cv::FileStorage OpenStorage(const std::string& path, int mode)
{
  try
  {
    cv::FileStorage storage(path, mode);
    if (!storage.isOpened())
    {
      throw std::runtime_error("cannot open '" + path + "' as OpenCV FileStorage");
    }
    return storage;
  }
  catch (const cv::Exception& e)
  {
    throw std::runtime_error("'" + path + "' is not a valid OpenCV FileStorage file: " + e.msg);
  }
}

// Every matrix in the file (top level only), in file order, by name.
std::vector<std::pair<std::string, cv::Mat>> StorageMatrices(const std::string& path)
{
  cv::FileStorage storage = OpenStorage(path, cv::FileStorage::READ);
  std::vector<std::pair<std::string, cv::Mat>> found;
  try
  {
    cv::FileNode root = storage.root();
    for (cv::FileNodeIterator it = root.begin(); it != root.end(); ++it)
    {
      cv::FileNode node = *it;
      if (node.isMap() || node.isSeq())
      {
        cv::Mat m;
        try
        {
          node >> m;
        }
        catch (const cv::Exception&)
        {
          continue;
        }
        if (!m.empty())
        {
          found.emplace_back(node.name(), m);
        }
      }
    }
  }
  catch (const cv::Exception& e)
  {
    throw std::runtime_error("'" + path + "': " + e.msg);
  }
  return found;
}

int StorageInt(const std::string& path, const std::string& name)
{
  cv::FileStorage storage = OpenStorage(path, cv::FileStorage::READ);
  cv::FileNode node = storage[name];
  if (node.empty() || !node.isInt())
  {
    return 0;
  }
  return static_cast<int>(node);
}

CameraModel FromMatrices(const Eigen::MatrixXd& k, const Eigen::MatrixXd* distortion, const std::string& what)
{
  if (k.rows() != 3 || k.cols() != 3)
  {
    throw std::runtime_error(what + ": the intrinsic matrix is " + std::to_string(k.rows()) + "x" +
      std::to_string(k.cols()) + ", expected 3x3");
  }
  CameraModel camera;
  camera.Intrinsics = k;
  if (distortion)
  {
    if (distortion->rows() != 1 && distortion->cols() != 1)
    {
      throw std::runtime_error(what + ": the distortion coefficients must be one row or one column");
    }
    for (Eigen::Index i = 0; i < distortion->size(); ++i)
    {
      camera.Distortion.push_back(distortion->data()[i]);
    }
    // A file of zeros means no distortion: keep the model canonical.
    bool zero = true;
    for (double d : camera.Distortion)
    {
      zero = zero && d == 0.0;
    }
    if (zero)
    {
      camera.Distortion.clear();
    }
  }
  try
  {
    camera.Validate();
  }
  catch (const std::invalid_argument& e)
  {
    throw std::runtime_error(what + ": " + e.what());
  }
  return camera;
}

std::string FirstExisting(const fs::path& folder, const std::vector<std::string>& names)
{
  for (const std::string& n : names)
  {
    if (fs::exists(folder / n))
    {
      return (folder / n).string();
    }
  }
  return std::string();
}
} // namespace

void CameraModel::Validate() const
{
  const Eigen::Matrix3d& k = this->Intrinsics;
  if (!k.allFinite())
  {
    throw std::invalid_argument("camera intrinsics have a NaN or infinite element");
  }
  if (!(k(0, 0) > 0.0) || !(k(1, 1) > 0.0))
  {
    throw std::invalid_argument("camera focal lengths must be positive (fx " + std::to_string(k(0, 0)) + ", fy " +
      std::to_string(k(1, 1)) + ")");
  }
  if (k(1, 0) != 0.0 || k(2, 0) != 0.0 || k(2, 1) != 0.0 || std::abs(k(2, 2) - 1.0) > 1e-12)
  {
    throw std::invalid_argument("camera intrinsics must be upper triangular with K(2,2) = 1");
  }
  const std::size_t n = this->Distortion.size();
  if (!(n == 0 || n == 4 || n == 5 || n == 8 || n == 12 || n == 14))
  {
    throw std::invalid_argument("camera distortion has " + std::to_string(n) +
      " coefficients; OpenCV's model takes 0, 4, 5, 8, 12 or 14");
  }
  if (!AllFinite(this->Distortion))
  {
    throw std::invalid_argument("camera distortion has a NaN or infinite coefficient");
  }
  if (this->Width < 0 || this->Height < 0 || this->Width > 100000 || this->Height > 100000)
  {
    throw std::invalid_argument("camera image size " + std::to_string(this->Width) + "x" +
      std::to_string(this->Height) + " is out of range");
  }
}

Pixels CameraModel::Project(const Points3& points) const
{
  this->Validate();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Pixels pixels(points.size(), Eigen::Vector2d(nan, nan));
  std::vector<cv::Point3d> front;
  std::vector<std::size_t> index;
  for (std::size_t i = 0; i < points.size(); ++i)
  {
    if (points[i].allFinite() && points[i].z() > 0.0)
    {
      front.emplace_back(points[i].x(), points[i].y(), points[i].z());
      index.push_back(i);
    }
  }
  if (front.empty())
  {
    return pixels;
  }
  std::vector<cv::Point2d> projected;
  const cv::Mat zero = cv::Mat::zeros(3, 1, CV_64F);
  cv::projectPoints(front, zero, zero, ToCv(this->Intrinsics), DistortionToCv(this->Distortion), projected);
  for (std::size_t k = 0; k < index.size(); ++k)
  {
    pixels[index[k]] = Eigen::Vector2d(projected[k].x, projected[k].y);
  }
  return pixels;
}

Eigen::Vector2d CameraModel::Project(const Eigen::Vector3d& point) const
{
  return this->Project(Points3{ point }).front();
}

Pixels CameraModel::Project(const Points3& pointsInModel, const Eigen::Matrix4d& modelToCamera) const
{
  CheckRigid(modelToCamera, "model-to-camera transform");
  Points3 inCamera;
  inCamera.reserve(pointsInModel.size());
  for (const Eigen::Vector3d& p : pointsInModel)
  {
    inCamera.push_back(modelToCamera.topLeftCorner<3, 3>() * p + modelToCamera.topRightCorner<3, 1>());
  }
  return this->Project(inCamera);
}

Pixels CameraModel::Normalize(const Pixels& distorted) const
{
  this->Validate();
  Pixels out(distorted.size());
  if (distorted.empty())
  {
    return out;
  }
  std::vector<cv::Point2d> in;
  for (const Eigen::Vector2d& p : distorted)
  {
    if (!p.allFinite())
    {
      throw std::invalid_argument("pixel with a NaN or infinite coordinate");
    }
    in.emplace_back(p.x(), p.y());
  }
  std::vector<cv::Point2d> undistorted;
  // Enough iterations that the inverse of the distortion converges well below
  // a hundredth of a pixel for laparoscope lenses (OpenCV's default is 5).
  cv::undistortPoints(in, undistorted, ToCv(this->Intrinsics), DistortionToCv(this->Distortion), cv::noArray(),
    cv::noArray(), cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12));
  for (std::size_t i = 0; i < out.size(); ++i)
  {
    out[i] = Eigen::Vector2d(undistorted[i].x, undistorted[i].y);
  }
  return out;
}

Pixels CameraModel::Undistort(const Pixels& distorted) const
{
  Pixels normalised = this->Normalize(distorted);
  for (Eigen::Vector2d& p : normalised)
  {
    const Eigen::Vector3d h = this->Intrinsics * Eigen::Vector3d(p.x(), p.y(), 1.0);
    p = h.head<2>();
  }
  return normalised;
}

void CameraModel::UndistortImageFile(const std::string& input, const std::string& output) const
{
  this->Validate();
  cv::Mat image = cv::imread(input, cv::IMREAD_UNCHANGED);
  if (image.empty())
  {
    throw std::runtime_error("cannot read '" + input + "' as an image");
  }
  cv::Mat undistorted;
  cv::undistort(image, undistorted, ToCv(this->Intrinsics), DistortionToCv(this->Distortion));
  detail::WriteAtomically(output, [&](const std::string& temporary) {
    if (!cv::imwrite(temporary, undistorted))
    {
      throw std::runtime_error("cannot write the image '" + output + "'");
    }
  });
}

Eigen::Matrix4d StereoCalibration::RightToLeft() const
{
  Eigen::Matrix4d inverse = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d r = this->LeftToRight.topLeftCorner<3, 3>();
  inverse.topLeftCorner<3, 3>() = r.transpose();
  inverse.topRightCorner<3, 1>() = -r.transpose() * this->LeftToRight.topRightCorner<3, 1>();
  return inverse;
}

double StereoCalibration::Baseline() const
{
  return this->LeftToRight.topRightCorner<3, 1>().norm();
}

void StereoCalibration::Validate() const
{
  this->Left.Validate();
  this->Right.Validate();
  CheckRigid(this->LeftToRight, "the left-to-right transform");
}

// ---- files ----------------------------------------------------------------

Eigen::MatrixXd ReadMatrixText(const std::string& path)
{
  std::ifstream in(path);
  if (!in)
  {
    throw std::runtime_error("cannot read '" + path + "': file does not exist or is not readable");
  }
  // A calibration matrix is a few hundred bytes; refuse anything large
  // before reading it into memory line by line.
  std::error_code sizeError;
  const auto size = fs::file_size(path, sizeError);
  if (!sizeError && size > 8u * 1024u * 1024u)
  {
    throw std::runtime_error("'" + path + "' is " + std::to_string(size / (1024 * 1024)) +
      " MB: too large for a matrix text file");
  }
  std::vector<std::vector<double>> rows;
  std::string line;
  int lineNumber = 0;
  std::size_t total = 0;
  while (std::getline(in, line))
  {
    ++lineNumber;
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos)
    {
      line.resize(hash);
    }
    std::istringstream s(line);
    s.imbue(std::locale::classic());
    std::vector<double> row;
    std::string token;
    while (s >> token)
    {
      std::istringstream t(token);
      t.imbue(std::locale::classic());
      double v = 0.0;
      if (!(t >> v) || !t.eof())
      {
        throw std::runtime_error(path + ":" + std::to_string(lineNumber) + ": '" + token + "' is not a number");
      }
      if (!std::isfinite(v))
      {
        throw std::runtime_error(path + ":" + std::to_string(lineNumber) + ": non-finite value");
      }
      row.push_back(v);
      if (++total > 100000)
      {
        throw std::runtime_error(path + ": more than 100000 values: not a calibration matrix");
      }
    }
    if (row.empty())
    {
      continue;
    }
    if (!rows.empty() && row.size() != rows.front().size())
    {
      throw std::runtime_error(path + ":" + std::to_string(lineNumber) + ": row of " + std::to_string(row.size()) +
        " values, the first row has " + std::to_string(rows.front().size()));
    }
    rows.push_back(std::move(row));
  }
  if (rows.empty())
  {
    throw std::runtime_error(path + ": no numbers found");
  }
  Eigen::MatrixXd m(rows.size(), rows.front().size());
  for (std::size_t r = 0; r < rows.size(); ++r)
  {
    for (std::size_t c = 0; c < rows[r].size(); ++c)
    {
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = rows[r][c];
    }
  }
  return m;
}

void WriteMatrixText(const Eigen::MatrixXd& m, const std::string& path, int precision)
{
  if (!m.allFinite())
  {
    throw std::invalid_argument("refusing to write a matrix with NaN or infinite values to '" + path + "'");
  }
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s.precision(precision);
  for (Eigen::Index r = 0; r < m.rows(); ++r)
  {
    for (Eigen::Index c = 0; c < m.cols(); ++c)
    {
      s << (c ? " " : "") << m(r, c);
    }
    s << "\n";
  }
  detail::WriteAtomically(path, [&](const std::string& temporary) {
    std::ofstream out(temporary);
    out << s.str();
    out.close();
    if (!out)
    {
      throw std::runtime_error("cannot write '" + path + "'");
    }
  });
}

Eigen::MatrixXd ReadOpenCVMatrix(const std::string& path, const std::string& name)
{
  if (!fs::exists(path))
  {
    throw std::runtime_error("cannot read '" + path + "': file does not exist");
  }
  for (const auto& [nodeName, m] : StorageMatrices(path))
  {
    if (name.empty() || nodeName == name)
    {
      return FromCv(m);
    }
  }
  throw std::runtime_error("'" + path + "' holds no matrix" + (name.empty() ? std::string() : " named '" + name + "'"));
}

Eigen::Matrix4d ReadRigidTransform(const std::string& path)
{
  const Eigen::MatrixXd m = detail::HasOpenCVStorageExtension(path) ? ReadOpenCVMatrix(path) : ReadMatrixText(path);
  if (m.rows() != 4 || m.cols() != 4)
  {
    throw std::runtime_error(path + ": expected a 4x4 matrix, found " + std::to_string(m.rows()) + "x" +
      std::to_string(m.cols()));
  }
  Eigen::Matrix4d t = m;
  try
  {
    CheckRigid(t, "the matrix");
  }
  catch (const std::invalid_argument& e)
  {
    throw std::runtime_error(path + ": " + e.what());
  }
  return t;
}

CameraModel ReadCameraModelText(const std::string& intrinsicsPath, const std::string& distortionPath)
{
  const Eigen::MatrixXd k = ReadMatrixText(intrinsicsPath);
  if (distortionPath.empty())
  {
    return FromMatrices(k, nullptr, intrinsicsPath);
  }
  const Eigen::MatrixXd d = ReadMatrixText(distortionPath);
  return FromMatrices(k, &d, intrinsicsPath + " and " + distortionPath);
}

CameraModel ReadCameraModel(const std::string& path)
{
  if (!fs::exists(path))
  {
    throw std::runtime_error("cannot read '" + path + "': file does not exist");
  }
  if (!detail::HasOpenCVStorageExtension(path))
  {
    // calib.intrinsics.txt -> calib.distortion.txt, calib.left.intrinsic.txt -> calib.left.distortion.txt
    std::string distortion;
    const std::string file = fs::path(path).filename().string();
    for (const std::string key : { "intrinsics", "intrinsic" })
    {
      const std::size_t at = file.find(key);
      if (at != std::string::npos)
      {
        std::string sibling = file;
        sibling.replace(at, key.size(), "distortion");
        const fs::path candidate = fs::path(path).parent_path() / sibling;
        if (fs::exists(candidate))
        {
          distortion = candidate.string();
        }
        break;
      }
    }
    return ReadCameraModelText(path, distortion);
  }
  const auto matrices = StorageMatrices(path);
  const Eigen::MatrixXd* k = nullptr;
  const Eigen::MatrixXd* d = nullptr;
  std::vector<Eigen::MatrixXd> converted;
  converted.reserve(matrices.size());
  for (const auto& [name, m] : matrices)
  {
    converted.push_back(FromCv(m));
  }
  for (std::size_t i = 0; i < matrices.size(); ++i)
  {
    const std::string& name = matrices[i].first;
    const Eigen::MatrixXd& m = converted[i];
    if (name == "camera_matrix" || name == "cameraMatrix" || name == "K")
    {
      k = &m;
    }
    if (name == "distortion_coefficients" || name == "dist_coeffs" || name == "distCoeffs" || name == "D")
    {
      d = &m;
    }
  }
  for (std::size_t i = 0; i < matrices.size() && (!k || !d); ++i)
  {
    const Eigen::MatrixXd& m = converted[i];
    if (!k && m.rows() == 3 && m.cols() == 3)
    {
      k = &m;
    }
    else if (!d && (m.rows() == 1 || m.cols() == 1) && m.size() >= 4 && m.size() <= 14)
    {
      d = &m;
    }
  }
  if (!k)
  {
    throw std::runtime_error("'" + path + "' holds no 3x3 camera matrix");
  }
  CameraModel camera = FromMatrices(*k, d, path);
  camera.Width = StorageInt(path, "image_width");
  camera.Height = StorageInt(path, "image_height");
  try
  {
    camera.Validate();
  }
  catch (const std::invalid_argument& e)
  {
    throw std::runtime_error(path + ": " + e.what());
  }
  return camera;
}

void WriteCameraModel(const CameraModel& camera, const std::string& path)
{
  camera.Validate();
  if (!detail::HasOpenCVStorageExtension(path))
  {
    throw std::invalid_argument("'" + path + "': an OpenCV calibration file ends with .yml, .yaml, .xml or .json");
  }
  detail::WriteAtomically(path, [&](const std::string& temporary) {
    cv::FileStorage storage = OpenStorage(temporary, cv::FileStorage::WRITE);
    storage << "image_width" << camera.Width;
    storage << "image_height" << camera.Height;
    storage << "camera_matrix" << ToCv(camera.Intrinsics);
    storage << "distortion_coefficients"
            << (camera.Distortion.empty() ? cv::Mat::zeros(1, 5, CV_64F) : DistortionToCv(camera.Distortion));
    storage.release();
  });
}

void WriteCameraModelText(const CameraModel& camera, const std::string& intrinsicsPath, const std::string& distortionPath)
{
  camera.Validate();
  WriteMatrixText(camera.Intrinsics, intrinsicsPath);
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(1, camera.Distortion.empty() ? 5 : static_cast<Eigen::Index>(camera.Distortion.size()));
  for (std::size_t i = 0; i < camera.Distortion.size(); ++i)
  {
    d(0, static_cast<Eigen::Index>(i)) = camera.Distortion[i];
  }
  WriteMatrixText(d, distortionPath);
}

StereoCalibration ReadStereoCalibration(const std::string& folderOrFile)
{
  if (!fs::exists(folderOrFile))
  {
    throw std::runtime_error("cannot read '" + folderOrFile + "': no such file or folder");
  }
  StereoCalibration stereo;
  std::string storagePath;
  if (fs::is_directory(folderOrFile))
  {
    const fs::path folder(folderOrFile);
    const std::string leftK = FirstExisting(folder, { "calib.left.intrinsics.txt", "calib.left.intrinsic.txt" });
    const std::string rightK = FirstExisting(folder, { "calib.right.intrinsics.txt", "calib.right.intrinsic.txt" });
    const std::string l2r = FirstExisting(folder, { "calib.l2r.4x4", "calib.l2r.txt" });
    if (leftK.empty() || rightK.empty() || l2r.empty())
    {
      storagePath = FirstExisting(folder, { "calib.stereo.yml", "calib.stereo.yaml", "calib.stereo.xml" });
      if (storagePath.empty())
      {
        throw std::runtime_error("'" + folderOrFile + "' holds no stereo calibration (calib.left.intrinsics.txt, "
                                 "calib.right.intrinsics.txt and calib.l2r.4x4, or calib.stereo.yml)");
      }
    }
    else
    {
      stereo.Left = ReadCameraModelText(leftK, FirstExisting(folder, { "calib.left.distortion.txt" }));
      stereo.Right = ReadCameraModelText(rightK, FirstExisting(folder, { "calib.right.distortion.txt" }));
      stereo.LeftToRight = ReadRigidTransform(l2r);
      return stereo;
    }
  }
  else
  {
    storagePath = folderOrFile;
  }
  std::map<std::string, Eigen::MatrixXd> byName;
  for (const auto& [name, m] : StorageMatrices(storagePath))
  {
    byName[name] = FromCv(m);
  }
  for (const std::string n : { "left_camera_matrix", "right_camera_matrix", "l2r" })
  {
    if (!byName.count(n))
    {
      throw std::runtime_error("'" + storagePath + "' has no matrix '" + n + "'");
    }
  }
  auto camera = [&](const std::string& side) {
    const auto d = byName.find(side + "_distortion_coefficients");
    CameraModel c = FromMatrices(byName[side + "_camera_matrix"], d == byName.end() ? nullptr : &d->second, storagePath);
    c.Width = StorageInt(storagePath, "image_width");
    c.Height = StorageInt(storagePath, "image_height");
    return c;
  };
  stereo.Left = camera("left");
  stereo.Right = camera("right");
  const Eigen::MatrixXd& l2r = byName["l2r"];
  if (l2r.rows() != 4 || l2r.cols() != 4)
  {
    throw std::runtime_error("'" + storagePath + "': l2r must be 4x4");
  }
  stereo.LeftToRight = l2r;
  try
  {
    stereo.Validate();
  }
  catch (const std::invalid_argument& e)
  {
    throw std::runtime_error(storagePath + ": " + e.what());
  }
  return stereo;
}

std::vector<std::string> WriteStereoCalibration(const StereoCalibration& stereo, const std::string& folder)
{
  stereo.Validate();
  std::error_code error;
  fs::create_directories(folder, error);
  if (!fs::is_directory(folder))
  {
    throw std::runtime_error("cannot create the folder '" + folder + "'");
  }
  const fs::path f(folder);
  std::vector<std::string> written;
  auto path = [&](const std::string& name) {
    written.push_back((f / name).string());
    return written.back();
  };
  WriteCameraModelText(stereo.Left, path("calib.left.intrinsics.txt"), path("calib.left.distortion.txt"));
  WriteCameraModelText(stereo.Right, path("calib.right.intrinsics.txt"), path("calib.right.distortion.txt"));
  WriteMatrixText(stereo.LeftToRight, path("calib.l2r.4x4"));
  const std::string yml = path("calib.stereo.yml");
  detail::WriteAtomically(yml, [&](const std::string& temporary) {
    cv::FileStorage storage = OpenStorage(temporary, cv::FileStorage::WRITE);
    storage << "image_width" << stereo.Left.Width;
    storage << "image_height" << stereo.Left.Height;
    storage << "left_camera_matrix" << ToCv(stereo.Left.Intrinsics);
    storage << "left_distortion_coefficients"
            << (stereo.Left.Distortion.empty() ? cv::Mat::zeros(1, 5, CV_64F) : DistortionToCv(stereo.Left.Distortion));
    storage << "right_camera_matrix" << ToCv(stereo.Right.Intrinsics);
    storage << "right_distortion_coefficients"
            << (stereo.Right.Distortion.empty() ? cv::Mat::zeros(1, 5, CV_64F) : DistortionToCv(stereo.Right.Distortion));
    storage << "l2r" << MatrixToCv(stereo.LeftToRight);
    storage.release();
  });
  return written;
}
} // namespace calibration
} // namespace lapnav
