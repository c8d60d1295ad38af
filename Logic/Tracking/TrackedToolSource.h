// Where tool poses come from: an OpenIGTLink tracking server (PLUS), a replayed
// recording, or a simulator. The workflow reads poses through this interface
// only, so an OR session and a simulated one run the same code.
// Transform names follow PLUS: "<Tool>To<Reference>" (StylusToTracker).
#ifndef lapnav_tracking_TrackedToolSource_h
#define lapnav_tracking_TrackedToolSource_h

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace lapnav
{
namespace tracking
{
struct ToolPose
{
  std::string Name;                                   ///< "StylusToTracker"
  Eigen::Matrix4d Matrix = Eigen::Matrix4d::Identity(); ///< tool to reference, mm
  double Timestamp = 0.0;                             ///< seconds, the source's clock
  bool Valid = false;                                 ///< PLUS status OK / tool seen
};

class TrackedToolSource
{
public:
  virtual ~TrackedToolSource() = default;
  /// One line for logs and reports ("OpenIGTLink 127.0.0.1:18944").
  virtual std::string Description() const = 0;
  /// The newest pose of the named transform; never blocks. Empty when the
  /// transform has not been seen.
  virtual std::optional<ToolPose> LatestPose(const std::string& transformName) const = 0;
  /// Every transform name seen so far.
  virtual std::vector<std::string> TransformNames() const = 0;
  virtual bool IsConnected() const = 0;
};
} // namespace tracking
} // namespace lapnav

#endif
