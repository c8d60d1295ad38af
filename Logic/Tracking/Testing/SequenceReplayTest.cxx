#include "PlusSequenceFile.h"
#include "SequenceReplay.h"
#include "TrackingTestUtilities.h"

#include <Eigen/Geometry>

#include <gtest/gtest.h>

using namespace lapnav::tracking;

namespace
{
constexpr double Pi = 3.14159265358979323846;

/// Frames at 10.0, 10.1, 10.2 s; the stylus at x = 0, 1, 2 mm turned 0, 10, 20 degrees about z.
PlusSequence ThreeFrames()
{
  PlusSequence sequence;
  sequence.Timestamps = { 10.0, 10.1, 10.2 };
  for (int i = 0; i < 3; ++i)
  {
    ToolPose pose;
    pose.Name = "StylusToTracker";
    pose.Timestamp = sequence.Timestamps[i];
    pose.Valid = true;
    pose.Matrix.topLeftCorner<3, 3>() = Eigen::AngleAxisd(i * 10.0 * Pi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.Matrix(0, 3) = i;
    sequence.Transforms["StylusToTracker"].push_back(pose);
  }
  return sequence;
}

double AngleAboutZ(const Eigen::Matrix4d& m)
{
  return std::atan2(m(1, 0), m(0, 0)) * 180 / Pi;
}
} // namespace

TEST(SequenceReplay, PlaysAgainstTheGivenClockWithInterpolation)
{
  double now = 0.0;
  SequenceReplaySource replay(ThreeFrames(), [&] { return now; }, {}, "replay of three frames");
  EXPECT_EQ(replay.Description(), "replay of three frames");
  EXPECT_EQ(replay.TransformNames(), std::vector<std::string>{ "StylusToTracker" });
  EXPECT_NEAR(replay.Duration(), 0.2, 1e-12);
  struct Case
  {
    double Clock;
    double X;
    double Angle;
  };
  for (const Case c : { Case{ 0.0, 0, 0 }, Case{ 0.05, 0.5, 5 }, Case{ 0.125, 1.25, 12.5 }, Case{ 0.2, 2, 20 } })
  {
    now = c.Clock;
    const auto pose = replay.LatestPose("StylusToTracker");
    ASSERT_TRUE(pose) << c.Clock;
    EXPECT_TRUE(pose->Valid);
    EXPECT_NEAR(pose->Matrix(0, 3), c.X, 1e-9);
    EXPECT_NEAR(AngleAboutZ(pose->Matrix), c.Angle, 1e-9);
    EXPECT_NEAR(pose->Timestamp, 10.0 + c.Clock, 1e-12);
    EXPECT_TRUE(replay.IsConnected());
  }
  EXPECT_FALSE(replay.LatestPose("ProbeToTracker"));
  now = -0.1;
  EXPECT_FALSE(replay.IsConnected());
  EXPECT_FALSE(replay.LatestPose("StylusToTracker"));
  now = 0.3;
  EXPECT_TRUE(replay.Finished());
  EXPECT_FALSE(replay.LatestPose("StylusToTracker"));
}

TEST(SequenceReplay, LoopsAndHoldsFrames)
{
  double now = 0.25; // 0.05 s into the second pass
  ReplayOptions options;
  options.Loop = true;
  SequenceReplaySource looping(ThreeFrames(), [&] { return now; }, options);
  EXPECT_FALSE(looping.Finished());
  EXPECT_NEAR(looping.LatestPose("StylusToTracker")->Matrix(0, 3), 0.5, 1e-9);
  options = {};
  options.Interpolate = false;
  SequenceReplaySource holding(ThreeFrames(), [&] { return now; }, options);
  now = 0.15;
  EXPECT_EQ(holding.LatestPose("StylusToTracker")->Matrix(0, 3), 1.0);
}

TEST(SequenceReplay, InvalidFramesAreNotBridgedBeyondTheGap)
{
  PlusSequence sequence = ThreeFrames();
  sequence.Transforms["StylusToTracker"][1].Valid = false;
  double now = 0.1;
  ReplayOptions options;
  options.Interpolation.MaximumGap = 0.15; // frames 0 and 2 are 0.2 s apart
  SequenceReplaySource replay(sequence, [&] { return now; }, options);
  const auto pose = replay.LatestPose("StylusToTracker");
  ASSERT_TRUE(pose);
  EXPECT_FALSE(pose->Valid);
}

TEST(SequenceReplay, RefusesBadSequences)
{
  EXPECT_THROW_WITH(SequenceReplaySource(PlusSequence{}, [] { return 0.0; }), std::invalid_argument, "no frames");
  PlusSequence backwards = ThreeFrames();
  backwards.Timestamps[2] = 9.0;
  EXPECT_THROW_WITH(SequenceReplaySource(backwards, [] { return 0.0; }), std::invalid_argument, "frame 2 time");
  EXPECT_THROW_WITH(SequenceReplaySource(ThreeFrames(), nullptr), std::invalid_argument, "no clock");
}

TEST(PoseRecorder, GroupsPosesByTimestampAndMarksMissingOnesInvalid)
{
  PoseRecorder recorder;
  ToolPose stylus;
  stylus.Name = "StylusToTracker";
  stylus.Valid = true;
  stylus.Timestamp = 1.0;
  ToolPose reference = stylus;
  reference.Name = "ReferenceToTracker";
  reference.Matrix(2, 3) = 5.0;
  EXPECT_TRUE(recorder.Add(stylus));
  EXPECT_TRUE(recorder.Add(reference)); // same time stamp: same frame
  stylus.Timestamp = 1.02;
  EXPECT_TRUE(recorder.Add(stylus)); // the reference is missing from this frame
  stylus.Timestamp = 1.01;
  EXPECT_FALSE(recorder.Add(stylus)); // older than the newest frame
  EXPECT_EQ(recorder.Refused(), 1u);
  ASSERT_EQ(recorder.FrameCount(), 2u);
  const PlusSequence sequence = recorder.Sequence();
  EXPECT_EQ(sequence.Timestamps, (std::vector<double>{ 1.0, 1.02 }));
  EXPECT_TRUE(sequence.Transforms.at("ReferenceToTracker")[0].Valid);
  EXPECT_EQ(sequence.Transforms.at("ReferenceToTracker")[0].Matrix(2, 3), 5.0);
  EXPECT_FALSE(sequence.Transforms.at("ReferenceToTracker")[1].Valid);
  EXPECT_TRUE(sequence.Transforms.at("StylusToTracker")[1].Valid);
}

TEST(PoseRecorder, RecordingAReplayOfTheRealFileReadsBackIdentically)
{
  LAPNAV_TRACKING_REQUIRE_DATA(path,
    "plus_tracked_stylus_landmarks/EightLandmarkPointsTrackedForPhantomRegistration.igs.mha");
  const PlusSequence original = ReadPlusSequence(path);
  double now = 0.0;
  ReplayOptions options;
  options.Interpolate = false;
  SequenceReplaySource replay(original, [&] { return now; }, options);
  PoseRecorder recorder;
  for (std::size_t i = 0; i < original.FrameCount(); ++i)
  {
    now = original.Timestamps[i] - original.Timestamps[0];
    ASSERT_TRUE(recorder.Sample(replay)) << "frame " << i;
    EXPECT_FALSE(recorder.Sample(replay)) << "nothing new at the same time";
  }
  trackingtest::TemporaryDirectory dir;
  recorder.Write(dir.File("recorded.igs.mha"));
  const PlusSequence back = ReadPlusSequence(dir.File("recorded.igs.mha"));
  ASSERT_EQ(back.FrameCount(), original.FrameCount());
  for (std::size_t i = 0; i < original.FrameCount(); ++i)
  {
    // Replay time (t - t0) + t0 may differ from t in the last bit.
    ASSERT_NEAR(back.Timestamps[i], original.Timestamps[i], 1e-9);
  }
  for (const auto& transform : original.Transforms)
  {
    for (std::size_t i = 0; i < original.FrameCount(); ++i)
    {
      ASSERT_EQ(back.Transforms.at(transform.first)[i].Matrix, transform.second[i].Matrix) << transform.first << " " << i;
      ASSERT_EQ(back.Transforms.at(transform.first)[i].Valid, transform.second[i].Valid);
    }
  }
}
