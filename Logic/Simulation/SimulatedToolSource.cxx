#include "SimulatedToolSource.h"

namespace lapnav::simulation
{
SimulatedToolSource::SimulatedToolSource(std::string transformName)
  : Name(std::move(transformName))
{
}

void SimulatedToolSource::Queue(const std::vector<PointerSample>& samples)
{
  this->Samples.insert(this->Samples.end(), samples.begin(), samples.end());
}

bool SimulatedToolSource::Advance()
{
  if (this->Next >= this->Samples.size())
  {
    return false;
  }
  const PointerSample& s = this->Samples[this->Next++];
  tracking::ToolPose pose;
  pose.Name = this->Name;
  pose.Matrix.topRightCorner<3, 1>() = s.Tip;
  pose.Timestamp = s.Timestamp;
  pose.Valid = s.Tip.allFinite();
  this->Latest = pose;
  return true;
}

void SimulatedToolSource::Reset()
{
  this->Samples.clear();
  this->Next = 0;
  this->Latest.reset();
}

std::string SimulatedToolSource::Description() const
{
  return "simulated pointer " + this->Name + " (" + std::to_string(this->Samples.size()) + " samples, " +
    std::to_string(this->Remaining()) + " to play)";
}

std::optional<tracking::ToolPose> SimulatedToolSource::LatestPose(const std::string& transformName) const
{
  if (transformName != this->Name)
  {
    return std::nullopt;
  }
  return this->Latest;
}

std::vector<std::string> SimulatedToolSource::TransformNames() const
{
  if (!this->Latest)
  {
    return {};
  }
  return { this->Name };
}
} // namespace lapnav::simulation
