#include "SequenceReplay.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

namespace lapnav
{
namespace tracking
{
SequenceReplaySource::SequenceReplaySource(
  PlusSequence sequence, std::function<double()> clock, ReplayOptions options, std::string description)
  : Sequence(std::move(sequence))
  , Clock(std::move(clock))
  , Options(options)
  , Label(std::move(description))
{
  if (this->Sequence.FrameCount() == 0)
  {
    throw std::invalid_argument("replay: the sequence has no frames");
  }
  if (!this->Clock)
  {
    throw std::invalid_argument("replay: no clock given");
  }
  for (std::size_t i = 1; i < this->Sequence.Timestamps.size(); ++i)
  {
    if (!(this->Sequence.Timestamps[i] >= this->Sequence.Timestamps[i - 1]))
    {
      throw std::invalid_argument("replay: frame " + std::to_string(i) + " time " +
        std::to_string(this->Sequence.Timestamps[i]) + " is before frame " + std::to_string(i - 1) + "'s");
    }
  }
  for (const auto& transform : this->Sequence.Transforms)
  {
    if (transform.second.size() != this->Sequence.FrameCount())
    {
      throw std::invalid_argument("replay: transform " + transform.first + " has " +
        std::to_string(transform.second.size()) + " poses for " + std::to_string(this->Sequence.FrameCount()) +
        " frames");
    }
  }
}

std::string SequenceReplaySource::Description() const
{
  return this->Label;
}

double SequenceReplaySource::Duration() const
{
  return this->Sequence.Timestamps.back() - this->Sequence.Timestamps.front();
}

double SequenceReplaySource::SequenceTime() const
{
  double elapsed = this->Clock();
  const double duration = this->Duration();
  if (this->Options.Loop && duration > 0.0 && elapsed > duration)
  {
    elapsed = std::fmod(elapsed, duration);
  }
  return this->Sequence.Timestamps.front() + elapsed;
}

bool SequenceReplaySource::Finished() const
{
  return !this->Options.Loop && this->Clock() > this->Duration() + 1e-9;
}

bool SequenceReplaySource::IsConnected() const
{
  const double elapsed = this->Clock();
  // A nanosecond of slack: t_last - t_first is rounded.
  return elapsed >= -1e-9 && (this->Options.Loop || elapsed <= this->Duration() + 1e-9);
}

std::optional<ToolPose> SequenceReplaySource::LatestPose(const std::string& transformName) const
{
  const auto found = this->Sequence.Transforms.find(transformName);
  if (found == this->Sequence.Transforms.end() || !this->IsConnected())
  {
    return std::nullopt;
  }
  const double time = this->SequenceTime();
  const std::vector<ToolPose>& poses = found->second;
  if (this->Options.Interpolate)
  {
    if (auto pose = PoseAtTime(poses, time, this->Options.Interpolation))
    {
      pose->Name = transformName;
      return pose;
    }
  }
  // The newest frame at or before the time, with its own validity.
  const auto& times = this->Sequence.Timestamps;
  // A clock that adds and subtracts the first time stamp may land a rounding
  // error before a frame's own time; a nanosecond is far below any frame interval.
  const auto after = std::upper_bound(times.begin(), times.end(), time + 1e-9);
  const std::size_t index = after == times.begin() ? 0 : static_cast<std::size_t>(after - times.begin()) - 1;
  ToolPose pose = poses[index];
  pose.Name = transformName;
  if (this->Options.Interpolate)
  {
    pose.Valid = false; // interpolation found no valid samples close enough
  }
  return pose;
}

std::vector<std::string> SequenceReplaySource::TransformNames() const
{
  std::vector<std::string> names;
  for (const auto& transform : this->Sequence.Transforms)
  {
    names.push_back(transform.first);
  }
  return names;
}

bool PoseRecorder::Add(const ToolPose& pose)
{
  if (!std::isfinite(pose.Timestamp) || !pose.Matrix.allFinite() || pose.Name.empty())
  {
    ++this->RefusedCount;
    return false;
  }
  if (!this->Times.empty() && pose.Timestamp == this->Times.back())
  {
    this->Frames.back()[pose.Name] = pose;
    return true;
  }
  if (!this->Times.empty() && pose.Timestamp < this->Times.back())
  {
    ++this->RefusedCount;
    return false;
  }
  this->Times.push_back(pose.Timestamp);
  this->Frames.emplace_back();
  this->Frames.back()[pose.Name] = pose;
  return true;
}

bool PoseRecorder::Sample(const TrackedToolSource& source, const std::vector<std::string>& names)
{
  const std::vector<std::string> wanted = names.empty() ? source.TransformNames() : names;
  std::map<std::string, ToolPose> frame;
  double newest = -std::numeric_limits<double>::infinity();
  for (const auto& name : wanted)
  {
    if (const auto pose = source.LatestPose(name))
    {
      if (std::isfinite(pose->Timestamp) && pose->Matrix.allFinite())
      {
        frame[name] = *pose;
        frame[name].Name = name;
        newest = std::max(newest, pose->Timestamp);
      }
    }
  }
  if (frame.empty() || (!this->Times.empty() && newest <= this->Times.back()))
  {
    return false;
  }
  this->Times.push_back(newest);
  this->Frames.push_back(std::move(frame));
  return true;
}

std::size_t PoseRecorder::FrameCount() const
{
  return this->Times.size();
}

PlusSequence PoseRecorder::Sequence() const
{
  PlusSequence sequence;
  sequence.Timestamps = this->Times;
  std::set<std::string> names;
  for (const auto& frame : this->Frames)
  {
    for (const auto& entry : frame)
    {
      names.insert(entry.first);
    }
  }
  for (const auto& name : names)
  {
    auto& poses = sequence.Transforms[name];
    poses.resize(this->Times.size());
    for (std::size_t i = 0; i < this->Frames.size(); ++i)
    {
      const auto found = this->Frames[i].find(name);
      if (found != this->Frames[i].end())
      {
        poses[i] = found->second;
      }
      poses[i].Name = name;
      poses[i].Timestamp = this->Times[i];
    }
  }
  return sequence;
}

void PoseRecorder::Write(const std::string& path) const
{
  WritePlusSequence(this->Sequence(), path);
}
} // namespace tracking
} // namespace lapnav
