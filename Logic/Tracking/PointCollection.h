// The tracked pointer's tip and surface point collection: the tip is the
// tool pose applied to a tip offset from pivot calibration (PLUS
// "StylusTipToStylus"); points are kept at a minimum spacing (2 mm by
// default) while a trigger is held, as in Joeres et al. (IJCARS, 200+ points
// traced with a foot pedal held).
#ifndef lapnav_tracking_PointCollection_h
#define lapnav_tracking_PointCollection_h

#include "OpenIGTLinkClient.h"
#include "TrackedToolSource.h"

#include <Eigen/Core>

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace lapnav
{
namespace tracking
{
/// The tip in the tool's reference frame: toolToReference * (offset, 1).
/// Throws std::invalid_argument when the pose is not valid or not finite.
Eigen::Vector3d TipPosition(const ToolPose& toolToReference, const Eigen::Vector3d& tipOffset);

/// The tip in another tool's frame (the patient reference):
/// inverse(referenceToTracker) * stylusToTracker * (offset, 1).
/// Throws std::invalid_argument when either pose is not valid.
Eigen::Vector3d TipInReference(
  const ToolPose& stylusToTracker, const ToolPose& referenceToTracker, const Eigen::Vector3d& tipOffset);

/// What starts and stops point collection.
class Trigger
{
public:
  virtual ~Trigger() = default;
  virtual bool IsHeld() const = 0;
  virtual std::string Description() const = 0;
};

/// Held while the caller says so: a key held in a window, a GUI button, a
/// USB pedal seen as a key.
class ManualTrigger : public Trigger
{
public:
  explicit ManualTrigger(std::string description = "key") : Label(std::move(description)) {}
  void SetHeld(bool held) { this->Held = held; }
  bool IsHeld() const override { return this->Held; }
  std::string Description() const override { return this->Label; }

private:
  std::string Label;
  bool Held = false;
};

/// Held between two OpenIGTLink STRING messages from one device (a pedal
/// box or Slicer sending "pressed" / "released").
class StringMessageTrigger : public Trigger
{
public:
  StringMessageTrigger(std::string deviceName, std::string pressedText = "pressed",
    std::string releasedText = "released");
  /// Reads the messages in order; other devices and texts are ignored.
  void Update(const std::vector<ReceivedMessage>& messages);
  bool IsHeld() const override { return this->Held; }
  std::string Description() const override;

private:
  std::string Device;
  std::string Pressed;
  std::string Released;
  bool Held = false;
};

/// A simulated foot pedal: held during given intervals [start, end) of a clock.
class SimulatedPedal : public Trigger
{
public:
  /// Throws std::invalid_argument for an interval whose end is not after its start.
  SimulatedPedal(std::vector<std::pair<double, double>> intervals, std::function<double()> clock);
  bool IsHeld() const override;
  std::string Description() const override { return "simulated pedal"; }

private:
  std::vector<std::pair<double, double>> Intervals;
  std::function<double()> Clock;
};

struct PointCollectorOptions
{
  double MinimumSpacing = 2.0; ///< mm between consecutive collected points
};

struct CollectedPoint
{
  Eigen::Vector3d Position = Eigen::Vector3d::Zero();
  double Timestamp = 0.0;
  int Stroke = 0; ///< which press of the trigger collected it (0, 1, ...)
};

/// Keeps a tip position when the trigger is held and it is at least the
/// minimum spacing from the last kept point.
class PointCollector
{
public:
  /// Throws std::invalid_argument for a negative or non-finite spacing.
  explicit PointCollector(PointCollectorOptions options = {});
  /// Returns whether the point was kept. Non-finite positions are never kept.
  bool Offer(const Eigen::Vector3d& tip, double timestamp, bool triggerHeld);
  bool Offer(const Eigen::Vector3d& tip, double timestamp, const Trigger& trigger)
  {
    return this->Offer(tip, timestamp, trigger.IsHeld());
  }
  const std::vector<CollectedPoint>& Points() const { return this->Collected; }
  std::vector<Eigen::Vector3d> Positions() const;
  void Clear();

private:
  PointCollectorOptions Options;
  std::vector<CollectedPoint> Collected;
  bool WasHeld = false;
  int Stroke = -1;
};
} // namespace tracking
} // namespace lapnav

#endif
