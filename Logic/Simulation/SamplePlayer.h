// How a simulated OR session's pointer samples reach the workflow: through a
// tracked-tool source, as a tracker's poses do. Two paths, one interface: the
// in-process simulated source (SimulatedToolSource), and OpenIGTLink on
// loopback (an OpenIGTLinkPoseServer in the role of PlusServer, read back by
// the OpenIGTLinkClient the OR uses; openigtlink.org protocol, PLUS naming).
//
// The pedal of a surface stroke travels as OpenIGTLink STRING messages on the
// device "Pedal" ("pressed" before the stroke's first pose, "released" after
// its last), the way a foot switch reaches PLUS-based navigation software as
// a text event; every pose between the two belongs to the stroke. A single
// recording (landmark, fiducial) is the latest pose once the client has seen
// the sample's time stamp.
#ifndef lapnav_simulation_SamplePlayer_h
#define lapnav_simulation_SamplePlayer_h

#include "StudySimulation.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace lapnav::simulation
{
class SamplePlayer
{
public:
  enum class Acquisition
  {
    Points, ///< one recording per sample (the pointer held on a landmark or marker)
    Stroke  ///< the pedal held while the samples are tracked
  };
  virtual ~SamplePlayer() = default;
  /// One line for reports ("OpenIGTLink 127.0.0.1:40123").
  virtual std::string Description() const = 0;
  /// Plays `samples` through the tracker path and returns the tips (tracker
  /// coordinates, mm) and time stamps (the session's clock, s) the workflow
  /// receives, in order; samples whose tool is not seen (non-finite tip) give
  /// nothing. Throws std::runtime_error when the transport fails (a timeout
  /// or a lost message: the message says which sample and how long it waited).
  virtual void Play(const std::vector<PointerSample>& samples, Acquisition kind, Points& tips,
    std::vector<double>& timestamps) = 0;
};

/// The in-process path: every sample becomes the latest pose of a
/// SimulatedToolSource and is read back from it (bit-exact).
class SimulatedSamplePlayer : public SamplePlayer
{
public:
  explicit SimulatedSamplePlayer(std::string transformName = "StylusTipToTracker");
  ~SimulatedSamplePlayer() override;
  std::string Description() const override;
  void Play(const std::vector<PointerSample>& samples, Acquisition kind, Points& tips,
    std::vector<double>& timestamps) override;

private:
  struct Internals;
  std::unique_ptr<Internals> Impl;
};

struct OpenIGTLinkSamplePlayerOptions
{
  /// The pose's OpenIGTLink device name (at most 20 characters).
  std::string TransformName = "StylusTipToTracker";
  std::string PedalDevice = "Pedal";
  /// Added to the session's clock for the message header time stamp (and
  /// taken off on receipt): a zero stamp means "unset" in OpenIGTLink, and
  /// the session's clock starts at 0. A small offset keeps the stamp's
  /// resolution (some 10 ns after the library's rounding) for the session's times.
  double TimeOffset = 1.0;
  /// Longest wait for the client to connect and for each sample or stroke to arrive (s).
  double Timeout = 10.0;
};

/// The OR path on loopback: a server on 127.0.0.1 and an ephemeral port
/// sends every sample as a TRANSFORM message (float32 elements: a tip of
/// a few hundred mm comes back within about 1e-5 mm), the client receives
/// it on its own thread, and Play waits until it has. The server stops and
/// the port closes when the player is destroyed (or Stop is called).
class OpenIGTLinkSamplePlayer : public SamplePlayer
{
public:
  /// Listens, starts the client and waits for it to connect; throws
  /// std::runtime_error when that fails, std::invalid_argument for bad options.
  explicit OpenIGTLinkSamplePlayer(OpenIGTLinkSamplePlayerOptions options = {});
  ~OpenIGTLinkSamplePlayer() override;
  OpenIGTLinkSamplePlayer(const OpenIGTLinkSamplePlayer&) = delete;
  OpenIGTLinkSamplePlayer& operator=(const OpenIGTLinkSamplePlayer&) = delete;

  std::string Description() const override;
  void Play(const std::vector<PointerSample>& samples, Acquisition kind, Points& tips,
    std::vector<double>& timestamps) override;

  int Port() const;
  /// Messages sent by the server / received by the client so far.
  std::uint64_t MessagesSent() const;
  std::uint64_t MessagesReceived() const;
  /// Stops the client and the server and closes the port (idempotent); Play then throws.
  void Stop();

private:
  struct Internals;
  std::unique_ptr<Internals> Impl;
};
} // namespace lapnav::simulation

#endif
