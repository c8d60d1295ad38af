#include "PivotLandmarks.h"
#include "PlusSequenceFile.h"
#include "TrackingTestUtilities.h"

#include "PairedPointRegistration.h"

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include <iostream>
#include <random>

using namespace lapnav::tracking;

namespace
{
constexpr double Pi = 3.14159265358979323846;
const char* const Folder = "plus_tracked_stylus_landmarks/";

struct Gesture
{
  std::vector<ToolPose> Poses;
  double Time = 0.0;
  std::mt19937 Random{ 7 };
  std::normal_distribution<double> Noise{ 0.0, 0.2 }; ///< mm, per axis, on the stylus position
  const Eigen::Vector3d Offset{ 100, 5, 2 };          ///< tip in stylus coordinates
  Eigen::Vector3d LastTip = Eigen::Vector3d::Zero();
  Eigen::Matrix3d LastRotation = Eigen::Matrix3d::Identity();

  void Add(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& tip, bool valid = true)
  {
    ToolPose pose;
    pose.Name = "StylusToReference";
    pose.Timestamp = this->Time;
    pose.Valid = valid;
    pose.Matrix.topLeftCorner<3, 3>() = rotation;
    pose.Matrix.topRightCorner<3, 1>() =
      tip - rotation * this->Offset + Eigen::Vector3d(this->Noise(this->Random), this->Noise(this->Random), this->Noise(this->Random));
    this->Poses.push_back(pose);
    this->Time += 0.05; // 20 Hz
    this->LastTip = tip;
    this->LastRotation = rotation;
  }
  /// The shaft sweeps a cone of half-angle 15 degrees about the tip, one turn a second.
  void Pivot(const Eigen::Vector3d& point, double seconds, int invalidFrame = -1)
  {
    const int frames = static_cast<int>(seconds / 0.05);
    for (int k = 0; k < frames; ++k)
    {
      const double phase = 2 * Pi * k * 0.05;
      const Eigen::Vector3d axis(0, std::cos(phase), std::sin(phase));
      this->Add(Eigen::AngleAxisd(15 * Pi / 180, axis).toRotationMatrix(), point, k != invalidFrame);
    }
  }
  /// Tip still, stylus still: resting, not pivoting.
  void Rest(const Eigen::Vector3d& point, double seconds)
  {
    for (int k = 0; k < static_cast<int>(seconds / 0.05); ++k)
    {
      this->Add(this->LastRotation, point);
    }
  }
  void Move(const Eigen::Vector3d& to, double seconds)
  {
    const Eigen::Vector3d from = this->LastTip;
    const int frames = static_cast<int>(seconds / 0.05);
    for (int k = 1; k <= frames; ++k)
    {
      this->Add(this->LastRotation, from + (to - from) * k / frames);
    }
  }
};
} // namespace

TEST(PivotLandmarks, FindsSyntheticPivotsAndNothingElse)
{
  const Eigen::Vector3d p1(10, 20, 30), p2(60, 20, 30), rest(60, 70, 30), shortPivot(10, 70, 30), p4(35, 45, 0);
  Gesture gesture;
  gesture.Pivot(p1, 2.0);
  gesture.Move(p2, 0.8);
  gesture.Pivot(p2, 2.0);
  gesture.Move(rest, 0.8);
  gesture.Rest(rest, 2.0);       // still, but not turning: no landmark
  gesture.Move(shortPivot, 0.8);
  gesture.Pivot(shortPivot, 0.5); // shorter than the 1 s window: no landmark
  gesture.Move(p4, 0.8);
  gesture.Pivot(p4, 2.5, 25);     // one frame lost halfway: still one landmark
  const auto landmarks = DetectPivotLandmarks(gesture.Poses, gesture.Offset);
  ASSERT_EQ(landmarks.size(), 3u);
  const std::vector<Eigen::Vector3d> expected = { p1, p2, p4 };
  for (std::size_t i = 0; i < 3; ++i)
  {
    // The mean of 40-50 samples with 0.2 mm noise per axis: well under 0.2 mm.
    EXPECT_LT((landmarks[i].Position - expected[i]).norm(), 0.2) << i << ": " << landmarks[i].Position.transpose();
    EXPECT_GT(landmarks[i].RotationDegrees, 25.0); // the cone's full opening is 30 degrees
    EXPECT_LT(landmarks[i].TipRms, 0.6);
    EXPECT_GT(landmarks[i].EndTime - landmarks[i].StartTime, 1.0);
  }
  EXPECT_GE(landmarks[2].SampleCount, 40u);
}

TEST(PivotLandmarks, RefusesBadInput)
{
  PivotLandmarkOptions options;
  options.TipTolerance = 0;
  EXPECT_THROW_WITH(DetectPivotLandmarks({}, Eigen::Vector3d::Zero(), options), std::invalid_argument, "must be positive");
  EXPECT_THROW_WITH(DetectPivotLandmarks({}, Eigen::Vector3d(std::nan(""), 0, 0)), std::invalid_argument, "tip offset");
  std::vector<ToolPose> poses(2);
  poses[0].Timestamp = 1.0;
  poses[1].Timestamp = 0.5;
  EXPECT_THROW_WITH(DetectPivotLandmarks(poses, Eigen::Vector3d::Zero()), std::invalid_argument, "pose 1 is earlier");
  EXPECT_THROW_WITH(RelativePoses(poses, {}), std::invalid_argument, "2 stylus poses but 0 reference poses");
}

TEST(PlusConfiguration, ReadsTipCalibrationAndPhantomLandmarks)
{
  LAPNAV_TRACKING_REQUIRE_DATA(config, std::string(Folder) + "PlusDeviceSet_fCal_Sim_RecordPhantomLandmarks.xml");
  const Eigen::Matrix4d tip = ReadPlusCoordinateDefinition(config, "StylusTip", "Stylus");
  EXPECT_DOUBLE_EQ(tip(0, 3), 108.565);
  EXPECT_DOUBLE_EQ(tip(1, 3), 7.77385);
  EXPECT_DOUBLE_EQ(tip(2, 3), 2.5389);
  EXPECT_DOUBLE_EQ(tip(1, 0), 0.0714032);
  const Eigen::Matrix4d inverse = ReadPlusCoordinateDefinition(config, "Stylus", "StylusTip");
  EXPECT_TRUE((inverse * tip).isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  const auto landmarks = ReadPlusPhantomLandmarks(config);
  ASSERT_EQ(landmarks.size(), 8u);
  EXPECT_EQ(landmarks[0].Name, "#1");
  EXPECT_EQ(landmarks[4].Position, Eigen::Vector3d(-34.3, 45.0, 15.0));
  EXPECT_THROW_WITH(ReadPlusCoordinateDefinition(config, "Probe", "Tracker"), std::runtime_error,
    "no CoordinateDefinitions transform From=\"Probe\" To=\"Tracker\"");
  trackingtest::TemporaryDirectory dir;
  trackingtest::WriteText(dir.File("x.xml"), "<Other/>");
  EXPECT_THROW_WITH(ReadPlusPhantomLandmarks(dir.File("x.xml")), std::runtime_error, "not a PLUS device-set configuration");
  trackingtest::WriteText(dir.File("y.xml"), "<PlusConfiguration><CoordinateDefinitions><Transform From=\"A\" To=\"B\" Matrix=\"1 0 0\"/>");
  EXPECT_THROW_WITH(ReadPlusCoordinateDefinition(dir.File("y.xml"), "A", "B"), std::runtime_error, "has 3 numbers, expected 16");
}

TEST(PivotLandmarks, RealRecordingTouchesTheEightFcalLandmarks)
{
  LAPNAV_TRACKING_REQUIRE_DATA(config, std::string(Folder) + "PlusDeviceSet_fCal_Sim_RecordPhantomLandmarks.xml");
  LAPNAV_TRACKING_REQUIRE_DATA(recording, std::string(Folder) + "EightLandmarkPointsTrackedForPhantomRegistration.igs.mha");
  const PlusSequence sequence = ReadPlusSequence(recording);
  const Eigen::Vector3d offset = ReadPlusCoordinateDefinition(config, "StylusTip", "Stylus").topRightCorner<3, 1>();
  const auto poses = RelativePoses(sequence.Transforms.at("StylusToTracker"), sequence.Transforms.at("ReferenceToTracker"));
  const auto landmarks = DetectPivotLandmarks(poses, offset);
  const auto phantom = ReadPlusPhantomLandmarks(config);
  ASSERT_EQ(landmarks.size(), phantom.size());
  // The detections, in the order touched, against the phantom's own landmark
  // list through the best rigid fit: the residuals are tracking, calibration
  // and pointing errors, a few millimetres at most on this phantom.
  lapnav::registration::Points detected, model;
  for (std::size_t i = 0; i < landmarks.size(); ++i)
  {
    detected.push_back(landmarks[i].Position);
    model.push_back(phantom[i].Position);
  }
  const auto fit = lapnav::registration::RegisterPairedPoints(detected, model);
  for (std::size_t i = 0; i < landmarks.size(); ++i)
  {
    std::cout << "[ landmark ] " << phantom[i].Name << " phantom (" << phantom[i].Position.transpose() << ") detected in Reference ("
              << landmarks[i].Position.transpose() << ") t " << landmarks[i].StartTime << "-" << landmarks[i].EndTime
              << " s, turned " << landmarks[i].RotationDegrees << " deg, tip rms " << landmarks[i].TipRms
              << " mm, residual " << fit.residualLengths[i] << " mm" << std::endl;
  }
  std::cout << "[ landmark ] FRE " << fit.fre << " mm" << std::endl;
  EXPECT_LT(fit.fre, 3.0);
}
