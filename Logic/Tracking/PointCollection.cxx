#include "PointCollection.h"

#include <Eigen/Dense>

#include <cmath>
#include <stdexcept>

namespace lapnav
{
namespace tracking
{
namespace
{
void CheckPose(const ToolPose& pose)
{
  if (!pose.Valid)
  {
    throw std::invalid_argument("pose " + pose.Name + " is not valid (tool not tracked)");
  }
  if (!pose.Matrix.allFinite())
  {
    throw std::invalid_argument("pose " + pose.Name + " has a non-finite element");
  }
}
} // namespace

Eigen::Vector3d TipPosition(const ToolPose& toolToReference, const Eigen::Vector3d& tipOffset)
{
  CheckPose(toolToReference);
  if (!tipOffset.allFinite())
  {
    throw std::invalid_argument("tip offset has a non-finite element");
  }
  return toolToReference.Matrix.topLeftCorner<3, 3>() * tipOffset + toolToReference.Matrix.topRightCorner<3, 1>();
}

Eigen::Vector3d TipInReference(
  const ToolPose& stylusToTracker, const ToolPose& referenceToTracker, const Eigen::Vector3d& tipOffset)
{
  CheckPose(referenceToTracker);
  const Eigen::Vector3d tipInTracker = TipPosition(stylusToTracker, tipOffset);
  // Rigid inverse; the tracker's rotation is orthonormal to about 1e-4.
  const Eigen::Matrix3d r = referenceToTracker.Matrix.topLeftCorner<3, 3>();
  return r.transpose() * (tipInTracker - referenceToTracker.Matrix.topRightCorner<3, 1>());
}

StringMessageTrigger::StringMessageTrigger(std::string deviceName, std::string pressedText, std::string releasedText)
  : Device(std::move(deviceName))
  , Pressed(std::move(pressedText))
  , Released(std::move(releasedText))
{
  if (this->Pressed == this->Released)
  {
    throw std::invalid_argument("STRING trigger: pressed and released texts are both '" + this->Pressed + "'");
  }
}

void StringMessageTrigger::Update(const std::vector<ReceivedMessage>& messages)
{
  for (const auto& message : messages)
  {
    if (message.Type != "STRING" || message.DeviceName != this->Device)
    {
      continue;
    }
    if (message.Text == this->Pressed)
    {
      this->Held = true;
    }
    else if (message.Text == this->Released)
    {
      this->Held = false;
    }
  }
}

std::string StringMessageTrigger::Description() const
{
  return "STRING " + this->Device + " '" + this->Pressed + "'/'" + this->Released + "'";
}

SimulatedPedal::SimulatedPedal(std::vector<std::pair<double, double>> intervals, std::function<double()> clock)
  : Intervals(std::move(intervals))
  , Clock(std::move(clock))
{
  if (!this->Clock)
  {
    throw std::invalid_argument("simulated pedal: no clock given");
  }
  for (const auto& interval : this->Intervals)
  {
    if (!(interval.second > interval.first))
    {
      throw std::invalid_argument("simulated pedal: interval [" + std::to_string(interval.first) + ", " +
        std::to_string(interval.second) + ") does not end after it starts");
    }
  }
}

bool SimulatedPedal::IsHeld() const
{
  const double now = this->Clock();
  for (const auto& interval : this->Intervals)
  {
    if (now >= interval.first && now < interval.second)
    {
      return true;
    }
  }
  return false;
}

PointCollector::PointCollector(PointCollectorOptions options)
  : Options(options)
{
  if (!std::isfinite(options.MinimumSpacing) || options.MinimumSpacing < 0.0)
  {
    throw std::invalid_argument("point collector: minimum spacing " + std::to_string(options.MinimumSpacing) +
      " mm is negative or not finite");
  }
}

bool PointCollector::Offer(const Eigen::Vector3d& tip, double timestamp, bool triggerHeld)
{
  const bool pressed = triggerHeld && !this->WasHeld;
  this->WasHeld = triggerHeld;
  if (pressed)
  {
    ++this->Stroke;
  }
  if (!triggerHeld || !tip.allFinite() || !std::isfinite(timestamp))
  {
    return false;
  }
  // Spacing is measured from the last kept point, across strokes too, so
  // pressing the pedal twice on one spot does not record it twice.
  if (!this->Collected.empty() && (tip - this->Collected.back().Position).norm() < this->Options.MinimumSpacing)
  {
    return false;
  }
  CollectedPoint point;
  point.Position = tip;
  point.Timestamp = timestamp;
  point.Stroke = this->Stroke;
  this->Collected.push_back(point);
  return true;
}

std::vector<Eigen::Vector3d> PointCollector::Positions() const
{
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(this->Collected.size());
  for (const auto& point : this->Collected)
  {
    positions.push_back(point.Position);
  }
  return positions;
}

void PointCollector::Clear()
{
  this->Collected.clear();
  this->WasHeld = false;
  this->Stroke = -1;
}
} // namespace tracking
} // namespace lapnav
