// A tracked-tool source that plays back simulated pointer samples, so that a
// simulated OR session reads its poses through the same interface
// (lapnav::tracking::TrackedToolSource) as an OpenIGTLink or replay session.
// The pose is the pointer tip's (PLUS's "StylusTipToTracker": the tip
// calibration already applied), so its translation is the tip position.
#ifndef lapnav_simulation_SimulatedToolSource_h
#define lapnav_simulation_SimulatedToolSource_h

#include "StudySimulation.h"
#include "TrackedToolSource.h"

#include <cstddef>

namespace lapnav::simulation
{
class SimulatedToolSource : public tracking::TrackedToolSource
{
public:
  explicit SimulatedToolSource(std::string transformName = "StylusTipToTracker");

  /// Queues samples to be played after those already queued.
  void Queue(const std::vector<PointerSample>& samples);
  /// Makes the next queued sample the latest pose; false when none is left.
  bool Advance();
  std::size_t Remaining() const { return this->Samples.size() - this->Next; }
  /// Drops the queue and the latest pose.
  void Reset();

  std::string Description() const override;
  std::optional<tracking::ToolPose> LatestPose(const std::string& transformName) const override;
  std::vector<std::string> TransformNames() const override;
  bool IsConnected() const override { return true; }

private:
  std::string Name;
  std::vector<PointerSample> Samples;
  std::size_t Next = 0;
  std::optional<tracking::ToolPose> Latest;
};
} // namespace lapnav::simulation

#endif
