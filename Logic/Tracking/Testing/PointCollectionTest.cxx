#include "PointCollection.h"
#include "TrackingTestUtilities.h"

#include <Eigen/Geometry>

#include <gtest/gtest.h>

using namespace lapnav::tracking;

namespace
{
constexpr double Pi = 3.14159265358979323846;

ToolPose Pose(const std::string& name, double angleDegreesAboutZ, const Eigen::Vector3d& translation)
{
  ToolPose pose;
  pose.Name = name;
  pose.Valid = true;
  pose.Matrix.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angleDegreesAboutZ * Pi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.Matrix.topRightCorner<3, 1>() = translation;
  return pose;
}
} // namespace

TEST(PointerTip, TipFromPoseAndOffset)
{
  // 90 degrees about z sends the offset (10, 0, 0) to (0, 10, 0).
  const ToolPose stylus = Pose("StylusToTracker", 90, Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(TipPosition(stylus, Eigen::Vector3d(10, 0, 0)).isApprox(Eigen::Vector3d(1, 12, 3), 1e-12));
  // The reference turned -90 degrees about z and moved to (0, 0, 5): the
  // tracker point (1, 12, -2 + 5) is, in reference coordinates, R^T (p - t).
  const ToolPose reference = Pose("ReferenceToTracker", -90, Eigen::Vector3d(0, 0, 5));
  const Eigen::Vector3d tip = TipInReference(stylus, reference, Eigen::Vector3d(10, 0, 0));
  EXPECT_TRUE(tip.isApprox(Eigen::Vector3d(-12, 1, -2), 1e-12)) << tip.transpose();
}

TEST(PointerTip, RefusesInvalidPoses)
{
  ToolPose stylus = Pose("StylusToTracker", 0, Eigen::Vector3d::Zero());
  stylus.Valid = false;
  EXPECT_THROW_WITH(TipPosition(stylus, Eigen::Vector3d(1, 0, 0)), std::invalid_argument, "pose StylusToTracker is not valid");
  stylus.Valid = true;
  EXPECT_THROW_WITH(TipPosition(stylus, Eigen::Vector3d(std::nan(""), 0, 0)), std::invalid_argument, "tip offset");
  ToolPose reference = Pose("ReferenceToTracker", 0, Eigen::Vector3d::Zero());
  reference.Valid = false;
  EXPECT_THROW_WITH(TipInReference(stylus, reference, Eigen::Vector3d::Zero()), std::invalid_argument,
    "pose ReferenceToTracker is not valid");
}

TEST(PointCollector, KeepsPointsAtTheMinimumSpacingWhileHeld)
{
  struct Case
  {
    const char* Name;
    double Spacing;
    double ReleasedFrom; ///< mm along the path where the trigger is released
    double ReleasedTo;
    std::vector<double> Expected; ///< x of the kept points
    std::vector<int> Strokes;
  };
  const std::vector<Case> cases = {
    { "held throughout, 2 mm", 2.0, 99, 99, { 0, 2, 4, 6, 8, 10 }, { 0, 0, 0, 0, 0, 0 } },
    { "held throughout, 3 mm", 3.0, 99, 99, { 0, 3, 6, 9 }, { 0, 0, 0, 0 } },
    // Released over 4.5-6 mm: a new stroke starts at 6.5, 2.5 mm from the last point.
    { "released 4.5-6.5", 2.0, 4.5, 6.5, { 0, 2, 4, 6.5, 8.5 }, { 0, 0, 0, 1, 1 } },
  };
  for (const Case& c : cases)
  {
    PointCollectorOptions options;
    options.MinimumSpacing = c.Spacing;
    PointCollector collector(options);
    ManualTrigger pedal("simulated key");
    for (int step = 0; step <= 20; ++step) // the tip slides along x by 0.5 mm per sample
    {
      const double x = 0.5 * step;
      pedal.SetHeld(!(x >= c.ReleasedFrom && x < c.ReleasedTo));
      collector.Offer(Eigen::Vector3d(x, 0, 0), 0.01 * step, pedal);
    }
    std::vector<double> xs;
    std::vector<int> strokes;
    for (const auto& point : collector.Points())
    {
      xs.push_back(point.Position.x());
      strokes.push_back(point.Stroke);
    }
    EXPECT_EQ(xs, c.Expected) << c.Name;
    EXPECT_EQ(strokes, c.Strokes) << c.Name;
  }
}

TEST(PointCollector, IgnoresNonFiniteTipsAndRefusesBadSpacing)
{
  PointCollector collector;
  EXPECT_FALSE(collector.Offer(Eigen::Vector3d(std::nan(""), 0, 0), 0.0, true));
  EXPECT_TRUE(collector.Offer(Eigen::Vector3d(0, 0, 0), 0.1, true));
  EXPECT_FALSE(collector.Offer(Eigen::Vector3d(1.9, 0, 0), 0.2, true)); // default 2 mm
  EXPECT_TRUE(collector.Offer(Eigen::Vector3d(2.0, 0, 0), 0.3, true));
  EXPECT_FALSE(collector.Offer(Eigen::Vector3d(50, 0, 0), 0.4, false));
  EXPECT_EQ(collector.Positions().size(), 2u);
  collector.Clear();
  EXPECT_TRUE(collector.Points().empty());
  PointCollectorOptions options;
  options.MinimumSpacing = -1;
  EXPECT_THROW_WITH(PointCollector{ options }, std::invalid_argument, "minimum spacing -1");
}

TEST(Triggers, StringMessagesAndSimulatedPedal)
{
  StringMessageTrigger trigger("Pedal");
  auto message = [](const std::string& device, const std::string& text) {
    ReceivedMessage m;
    m.Type = "STRING";
    m.DeviceName = device;
    m.Text = text;
    return m;
  };
  EXPECT_FALSE(trigger.IsHeld());
  trigger.Update({ message("Pedal", "pressed") });
  EXPECT_TRUE(trigger.IsHeld());
  trigger.Update({ message("Other", "released"), message("Pedal", "noise") });
  EXPECT_TRUE(trigger.IsHeld());
  trigger.Update({ message("Pedal", "released"), message("Pedal", "pressed"), message("Pedal", "released") });
  EXPECT_FALSE(trigger.IsHeld());
  EXPECT_THROW_WITH(StringMessageTrigger("Pedal", "x", "x"), std::invalid_argument, "both 'x'");

  double now = 0.0;
  SimulatedPedal pedal({ { 1.0, 2.0 }, { 3.0, 3.5 } }, [&] { return now; });
  for (const auto& c : std::vector<std::pair<double, bool>>{ { 0.5, false }, { 1.0, true }, { 1.99, true }, { 2.0, false },
         { 3.2, true }, { 3.5, false } })
  {
    now = c.first;
    EXPECT_EQ(pedal.IsHeld(), c.second) << "t = " << c.first;
  }
  EXPECT_THROW_WITH(SimulatedPedal({ { 2.0, 1.0 } }, [] { return 0.0; }), std::invalid_argument, "does not end after");
}
