// A small OpenIGTLink server that sends tool poses as TRANSFORM messages and
// texts as STRING messages to every connected client (the role PlusServer
// plays; openigtlink.org protocol v1). Used to replay recordings and by
// simulators, so the OpenIGTLink client is exercised end to end.
#ifndef lapnav_tracking_OpenIGTLinkPoseServer_h
#define lapnav_tracking_OpenIGTLinkPoseServer_h

#include "TrackedToolSource.h"

#include <memory>
#include <string>

namespace lapnav
{
namespace tracking
{
struct OpenIGTLinkPoseServerOptions
{
  /// The address to listen on: loopback unless another machine must connect.
  std::string Host = "127.0.0.1";
  int Port = 18944; ///< 0: any free port (read it back with Port())
};

class OpenIGTLinkPoseServer
{
public:
  /// Binds and listens at once; throws std::runtime_error naming the
  /// address when that fails (port in use, bad address) and
  /// std::invalid_argument for a port outside 0-65535.
  explicit OpenIGTLinkPoseServer(OpenIGTLinkPoseServerOptions options = {});
  ~OpenIGTLinkPoseServer();
  OpenIGTLinkPoseServer(const OpenIGTLinkPoseServer&) = delete;
  OpenIGTLinkPoseServer& operator=(const OpenIGTLinkPoseServer&) = delete;

  int Port() const;
  std::size_t ClientCount() const;
  /// Waits up to `seconds` for a client; true when one is connected.
  bool WaitForClient(double seconds) const;
  /// Sends to every client (a client that went away is dropped). The header
  /// time stamp is `senderTime` (seconds since the epoch; <= 0: now).
  /// Returns the number of clients it reached. The device name is the pose's
  /// name (at most 20 characters; longer names throw std::invalid_argument).
  std::size_t SendPose(const ToolPose& pose, double senderTime = 0.0);
  std::size_t SendString(const std::string& deviceName, const std::string& text, double senderTime = 0.0);
  /// Stops accepting and closes every connection.
  void Stop();

private:
  struct Internals;
  std::unique_ptr<Internals> Impl;
};
} // namespace tracking
} // namespace lapnav

#endif
