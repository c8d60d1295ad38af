// Synthetic ground truth shared by the calibration tests: random rigid poses
// with a seeded generator, so every run sees the same cases.
#ifndef lapnav_calibration_CalibrationTestUtilities_h
#define lapnav_calibration_CalibrationTestUtilities_h

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <unistd.h>

namespace calibtest
{
inline Eigen::Matrix4d Rigid(const Eigen::Matrix3d& r, const Eigen::Vector3d& t)
{
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = r;
  m.topRightCorner<3, 1>() = t;
  return m;
}

inline Eigen::Matrix3d AxisAngle(double degrees, const Eigen::Vector3d& axis)
{
  return Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
}

/// A rotation by a uniformly random axis and an angle in [0, maxDegrees].
inline Eigen::Matrix3d RandomRotation(std::mt19937& random, double maxDegrees)
{
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> angle(0.0, maxDegrees);
  Eigen::Vector3d axis(normal(random), normal(random), normal(random));
  return AxisAngle(angle(random), axis);
}

inline Eigen::Vector3d RandomVector(std::mt19937& random, double sigma)
{
  std::normal_distribution<double> normal(0.0, sigma);
  return Eigen::Vector3d(normal(random), normal(random), normal(random));
}

/// A temporary folder removed at the end of the scope.
struct TemporaryFolder
{
  std::filesystem::path Path;
  TemporaryFolder()
  {
    static int counter = 0;
    Path = std::filesystem::temp_directory_path() /
      ("lapnav-calibration-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::create_directories(Path);
  }
  ~TemporaryFolder()
  {
    std::error_code ignored;
    std::filesystem::remove_all(Path, ignored);
  }
  std::string File(const std::string& name) const { return (Path / name).string(); }
};

inline std::string SharedData(const std::string& relative)
{
  return (std::filesystem::path(LAPNAV_SHARED_DATA_DIR) / relative).string();
}

#define CALIB_REQUIRE_DATA(relative)                                                                                   \
  if (!std::filesystem::exists(calibtest::SharedData(relative)))                                                       \
  {                                                                                                                    \
    GTEST_SKIP() << "shared data set missing: " << calibtest::SharedData(relative);                                    \
  }
} // namespace calibtest

#endif
