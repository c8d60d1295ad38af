// Replaying and recording tool poses. The replay source plays a PLUS sequence
// against a clock the caller passes in (tests and simulations stay
// deterministic), interpolating between frames (PoseInterpolation.h), as
// PLUS's SavedDataSource device does with UseOriginalTimestamps. The recorder
// collects poses from any TrackedToolSource into frames PLUS can read back.
#ifndef lapnav_tracking_SequenceReplay_h
#define lapnav_tracking_SequenceReplay_h

#include "PlusSequenceFile.h"
#include "PoseInterpolation.h"
#include "TrackedToolSource.h"

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace lapnav
{
namespace tracking
{
struct ReplayOptions
{
  bool Loop = false;        ///< PLUS's RepeatEnabled
  bool Interpolate = true;  ///< false: the newest frame at or before the time
  PoseAtTimeOptions Interpolation;
};

class SequenceReplaySource : public TrackedToolSource
{
public:
  /// `clock` returns seconds since the start of the replay; time 0 plays the
  /// first frame. Throws std::invalid_argument for an empty sequence, frame
  /// times that decrease, or no clock.
  SequenceReplaySource(PlusSequence sequence, std::function<double()> clock, ReplayOptions options = {},
    std::string description = "replay");

  std::string Description() const override;
  /// The pose at the clock's time; Valid false when the tool was not tracked
  /// then. Empty for an unknown name, before the start, or after the end
  /// (unless looping).
  std::optional<ToolPose> LatestPose(const std::string& transformName) const override;
  std::vector<std::string> TransformNames() const override;
  /// True from the first frame to the last (always, when looping).
  bool IsConnected() const override;

  /// The sequence time (the recording's own time stamps) the clock maps to.
  double SequenceTime() const;
  double Duration() const;
  bool Finished() const;

private:
  PlusSequence Sequence;
  std::function<double()> Clock;
  ReplayOptions Options;
  std::string Label;
};

/// Frames of poses. Poses with the same time stamp (one tracker frame, as
/// PLUS sends them) share a frame; a transform missing from a frame is stored
/// as not valid.
class PoseRecorder
{
public:
  /// Adds one pose; a pose older than the newest frame is refused (returns
  /// false) so the recording stays in time order.
  bool Add(const ToolPose& pose);
  /// Records the newest poses of `names` (all of the source's when empty) as
  /// one frame, if any of them is newer than the last recorded frame.
  /// Returns whether a frame was added.
  bool Sample(const TrackedToolSource& source, const std::vector<std::string>& names = {});

  std::size_t FrameCount() const;
  std::size_t Refused() const { return this->RefusedCount; }
  PlusSequence Sequence() const;
  /// WritePlusSequence(Sequence(), path).
  void Write(const std::string& path) const;

private:
  std::vector<double> Times;
  std::vector<std::map<std::string, ToolPose>> Frames;
  std::size_t RefusedCount = 0;
};
} // namespace tracking
} // namespace lapnav

#endif
