// An OpenIGTLink client for a tracking server such as PLUS (OpenIGTLink
// protocol v1-v3, openigtlink.org "Protocol" and PlusServer docs): receives
// TRANSFORM, POSITION, TDATA and STRING messages on its own thread, keeps the
// newest pose per transform and a bounded queue of received messages, and
// reconnects with exponential back-off. The caller never blocks on the socket.
#ifndef lapnav_tracking_OpenIGTLinkClient_h
#define lapnav_tracking_OpenIGTLinkClient_h

#include "TrackedToolSource.h"

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace lapnav
{
namespace tracking
{
struct OpenIGTLinkClientOptions
{
  std::string Host = "127.0.0.1";
  int Port = 18944; ///< PLUS's default OpenIGTLink port
  double ConnectTimeout = 2.0;        ///< seconds per connection attempt
  double ReconnectInitialDelay = 0.1; ///< seconds; doubles after each failure
  double ReconnectMaximumDelay = 2.0; ///< seconds
  bool Reconnect = true;              ///< false: stop after the first disconnection
  /// Larger bodies are refused before anything is allocated for them and the
  /// connection is dropped (its stream can no longer be trusted).
  std::uint64_t MaximumBodySize = 16u << 20;
  /// Received messages kept for TakeMessages(); the oldest are dropped (and
  /// counted) when the caller does not keep up.
  std::size_t MessageQueueCapacity = 4096;
  /// Latency samples kept for percentiles (the newest ones).
  std::size_t LatencySampleCapacity = 100000;
};

enum class ConnectionState
{
  Stopped,      ///< Start() not called, or Stop() called
  Connecting,   ///< an attempt is under way
  Connected,    ///< receiving
  WaitingToReconnect,
  Failed,       ///< disconnected and Reconnect is false
};
std::string ToString(ConnectionState state);

struct ReceivedMessage
{
  std::string Type;            ///< "TRANSFORM", "POSITION", "TDATA", "STRING"
  std::string DeviceName;      ///< the OpenIGTLink device name
  double SenderTimestamp = 0.0; ///< header time stamp, seconds since the epoch (0 if unset)
  double ReceiveTime = 0.0;     ///< system clock at receipt, seconds since the epoch
  std::vector<ToolPose> Poses;  ///< TRANSFORM/POSITION: one; TDATA: one per element
  std::string Text;             ///< STRING only
};

struct OpenIGTLinkStatistics
{
  std::uint64_t Messages = 0;   ///< every message whose header was read
  std::uint64_t Transforms = 0;
  std::uint64_t Positions = 0;
  std::uint64_t TrackingData = 0;
  std::uint64_t Strings = 0;
  std::uint64_t SkippedUnknown = 0;  ///< unknown types, skipped by body size
  std::uint64_t CrcErrors = 0;       ///< dropped messages
  std::uint64_t MalformedMessages = 0; ///< bad header or body layout
  std::uint64_t OversizedBodies = 0;
  std::uint64_t QueueDropped = 0;
  std::uint64_t Connections = 0;     ///< successful connections
  std::uint64_t Disconnections = 0;
  double LatencyMean = 0.0;          ///< seconds, receipt minus sender time stamp
  double LatencyMaximum = 0.0;
  std::uint64_t LatencyCount = 0;
};

class OpenIGTLinkClient : public TrackedToolSource
{
public:
  /// Throws std::invalid_argument for an empty host, a port outside 1-65535,
  /// non-positive timeouts or a body limit above 1 GiB.
  explicit OpenIGTLinkClient(OpenIGTLinkClientOptions options = {});
  ~OpenIGTLinkClient() override;
  OpenIGTLinkClient(const OpenIGTLinkClient&) = delete;
  OpenIGTLinkClient& operator=(const OpenIGTLinkClient&) = delete;

  /// Starts the receiving thread (returns at once; connecting happens there).
  /// Does nothing while running; after a Failed run it starts again.
  void Start();
  /// Stops the thread and closes the socket; returns within about 0.1 s.
  void Stop();

  std::string Description() const override;
  std::optional<ToolPose> LatestPose(const std::string& transformName) const override;
  std::vector<std::string> TransformNames() const override;
  bool IsConnected() const override;

  ConnectionState State() const;
  /// The newest problem ("connection refused", "CRC mismatch in TRANSFORM
  /// StylusToTracker", ...); empty when there was none.
  std::string LastError() const;
  OpenIGTLinkStatistics Statistics() const;
  /// Receipt minus sender time stamp, seconds, the newest samples.
  std::vector<double> LatencySamples() const;
  /// Removes and returns the queued messages, oldest first.
  std::vector<ReceivedMessage> TakeMessages();
  /// Removes and returns only the queued STRING messages, keeping the rest.
  std::vector<ReceivedMessage> TakeStrings();

private:
  struct Internals;
  std::unique_ptr<Internals> Impl;
};

/// Seconds since the epoch on the system clock (what OpenIGTLink time stamps use).
double SystemTimeNow();
} // namespace tracking
} // namespace lapnav

#endif
