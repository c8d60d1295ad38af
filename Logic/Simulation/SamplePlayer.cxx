#include "SamplePlayer.h"

#include "OpenIGTLinkClient.h"
#include "OpenIGTLinkPoseServer.h"
#include "SimulatedToolSource.h"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace lapnav::simulation
{
namespace
{
std::string Seconds(double value)
{
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::setprecision(9) << value << " s";
  return s.str();
}

// Polls `done` until it holds or `timeout` seconds have passed.
template <class Predicate>
bool WaitUntil(Predicate done, double timeout)
{
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  while (!done())
  {
    if (std::chrono::steady_clock::now() > deadline)
    {
      return done();
    }
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  return true;
}
} // namespace

// --- in process ---

struct SimulatedSamplePlayer::Internals
{
  explicit Internals(std::string name)
    : Name(name)
    , Source(std::move(name))
  {
  }
  std::string Name;
  SimulatedToolSource Source;
};

SimulatedSamplePlayer::SimulatedSamplePlayer(std::string transformName)
  : Impl(std::make_unique<Internals>(std::move(transformName)))
{
}

SimulatedSamplePlayer::~SimulatedSamplePlayer() = default;

std::string SimulatedSamplePlayer::Description() const
{
  return "simulated tracked-tool source (in process)";
}

void SimulatedSamplePlayer::Play(
  const std::vector<PointerSample>& samples, Acquisition, Points& tips, std::vector<double>& timestamps)
{
  // A stroke and single recordings read the same way: every sample becomes
  // the latest pose once, and the workflow takes each valid one.
  SimulatedToolSource& source = this->Impl->Source;
  source.Reset();
  source.Queue(samples);
  tips.clear();
  timestamps.clear();
  while (source.Advance())
  {
    std::optional<tracking::ToolPose> pose = source.LatestPose(this->Impl->Name);
    if (pose && pose->Valid)
    {
      tips.push_back(pose->Matrix.topRightCorner<3, 1>());
      timestamps.push_back(pose->Timestamp);
    }
  }
}

// --- OpenIGTLink on loopback ---

struct OpenIGTLinkSamplePlayer::Internals
{
  OpenIGTLinkSamplePlayerOptions Options;
  std::unique_ptr<tracking::OpenIGTLinkPoseServer> Server;
  std::unique_ptr<tracking::OpenIGTLinkClient> Client;
  int Port = 0;
  std::uint64_t Sent = 0;
  std::uint64_t Received = 0; ///< kept when the client stops

  void RequireRunning() const
  {
    if (!this->Server || !this->Client)
    {
      throw std::runtime_error("OpenIGTLink sample player: stopped (port " + std::to_string(this->Port) + " closed)");
    }
  }
  tracking::ToolPose Pose(const PointerSample& sample) const
  {
    tracking::ToolPose pose;
    pose.Name = this->Options.TransformName;
    pose.Matrix.topRightCorner<3, 1>() = sample.Tip;
    pose.Timestamp = sample.Timestamp;
    pose.Valid = true;
    return pose;
  }
  void Send(const PointerSample& sample)
  {
    this->Server->SendPose(this->Pose(sample), sample.Timestamp + this->Options.TimeOffset);
    ++this->Sent;
  }
  void SendPedal(const std::string& state, double time)
  {
    this->Server->SendString(this->Options.PedalDevice, state, time + this->Options.TimeOffset);
    ++this->Sent;
  }
  // The receipt of a sent time stamp: the header's 32.32 fixed point, which
  // the OpenIGTLink library rounds through nanoseconds, comes back within
  // some 10 ns; anything within 1 us is that sample (samples are tens of
  // milliseconds apart).
  bool Same(double received, double sessionTime) const
  {
    return std::abs(received - (sessionTime + this->Options.TimeOffset)) < 1e-6;
  }
  [[noreturn]] void Lost(const std::string& what) const
  {
    std::string why = this->Client->LastError();
    throw std::runtime_error("OpenIGTLink 127.0.0.1:" + std::to_string(this->Port) + ": " + what +
      " did not arrive within " + Seconds(this->Options.Timeout) + " (client " +
      tracking::ToString(this->Client->State()) + (why.empty() ? "" : ", " + why) + ")");
  }
};

OpenIGTLinkSamplePlayer::OpenIGTLinkSamplePlayer(OpenIGTLinkSamplePlayerOptions options)
  : Impl(std::make_unique<Internals>())
{
  if (!(options.Timeout > 0.0) || !std::isfinite(options.Timeout) || !(options.TimeOffset > 0.0) ||
    !std::isfinite(options.TimeOffset))
  {
    throw std::invalid_argument("OpenIGTLink sample player: the timeout and the time offset must be finite and > 0");
  }
  if (options.TransformName.empty() || options.TransformName.size() > 20 || options.PedalDevice.empty() ||
    options.PedalDevice.size() > 20)
  {
    throw std::invalid_argument("OpenIGTLink sample player: device names need 1 to 20 characters ('" +
      options.TransformName + "', '" + options.PedalDevice + "')");
  }
  this->Impl->Options = options;
  tracking::OpenIGTLinkPoseServerOptions serverOptions;
  serverOptions.Host = "127.0.0.1";
  serverOptions.Port = 0;
  this->Impl->Server = std::make_unique<tracking::OpenIGTLinkPoseServer>(serverOptions);
  this->Impl->Port = this->Impl->Server->Port();
  tracking::OpenIGTLinkClientOptions clientOptions;
  clientOptions.Host = "127.0.0.1";
  clientOptions.Port = this->Impl->Port;
  clientOptions.Reconnect = false;
  this->Impl->Client = std::make_unique<tracking::OpenIGTLinkClient>(clientOptions);
  this->Impl->Client->Start();
  if (!this->Impl->Server->WaitForClient(options.Timeout) ||
    !WaitUntil([&] { return this->Impl->Client->IsConnected(); }, options.Timeout))
  {
    const std::string why = this->Impl->Client->LastError();
    this->Stop();
    throw std::runtime_error("OpenIGTLink sample player: the client did not connect to 127.0.0.1:" +
      std::to_string(this->Impl->Port) + " within " + Seconds(options.Timeout) + (why.empty() ? "" : " (" + why + ")"));
  }
}

OpenIGTLinkSamplePlayer::~OpenIGTLinkSamplePlayer()
{
  this->Stop();
}

void OpenIGTLinkSamplePlayer::Stop()
{
  if (this->Impl->Client)
  {
    this->Impl->Received = this->Impl->Client->Statistics().Messages;
    this->Impl->Client->Stop();
    this->Impl->Client.reset();
  }
  if (this->Impl->Server)
  {
    this->Impl->Server->Stop();
    this->Impl->Server.reset();
  }
}

int OpenIGTLinkSamplePlayer::Port() const
{
  return this->Impl->Port;
}

std::uint64_t OpenIGTLinkSamplePlayer::MessagesSent() const
{
  return this->Impl->Sent;
}

std::uint64_t OpenIGTLinkSamplePlayer::MessagesReceived() const
{
  return this->Impl->Client ? this->Impl->Client->Statistics().Messages : this->Impl->Received;
}

std::string OpenIGTLinkSamplePlayer::Description() const
{
  return "OpenIGTLink 127.0.0.1:" + std::to_string(this->Impl->Port);
}

void OpenIGTLinkSamplePlayer::Play(
  const std::vector<PointerSample>& samples, Acquisition kind, Points& tips, std::vector<double>& timestamps)
{
  Internals& d = *this->Impl;
  d.RequireRunning();
  tips.clear();
  timestamps.clear();
  d.Client->TakeMessages(); // what came before this acquisition is not part of it
  const std::string name = d.Options.TransformName;
  auto keep = [&](const tracking::ToolPose& pose) {
    tips.push_back(pose.Matrix.topRightCorner<3, 1>());
    timestamps.push_back(pose.Timestamp - d.Options.TimeOffset);
  };
  if (kind == Acquisition::Points)
  {
    for (size_t i = 0; i < samples.size(); ++i)
    {
      // A tool the tracker does not see sends no pose: nothing is recorded.
      if (!samples[i].Tip.allFinite() || !std::isfinite(samples[i].Timestamp))
      {
        continue;
      }
      d.Send(samples[i]);
      std::optional<tracking::ToolPose> pose;
      if (!WaitUntil(
            [&] {
              pose = d.Client->LatestPose(name);
              return pose && d.Same(pose->Timestamp, samples[i].Timestamp);
            },
            d.Options.Timeout))
      {
        d.Lost("the pose of recording " + std::to_string(i + 1) + " (t = " + Seconds(samples[i].Timestamp) + ")");
      }
      if (pose->Valid)
      {
        keep(*pose);
      }
    }
    return;
  }
  // A stroke: pedal pressed, the poses, pedal released; the client's queue
  // keeps them in order and everything between the two pedal events counts.
  std::vector<const PointerSample*> seen;
  for (const PointerSample& s : samples)
  {
    if (s.Tip.allFinite() && std::isfinite(s.Timestamp))
    {
      seen.push_back(&s);
    }
  }
  if (seen.empty())
  {
    return;
  }
  d.SendPedal("pressed", seen.front()->Timestamp);
  for (const PointerSample* s : seen)
  {
    d.Send(*s);
  }
  d.SendPedal("released", seen.back()->Timestamp);
  std::vector<tracking::ReceivedMessage> messages;
  auto released = [&] {
    for (tracking::ReceivedMessage& m : d.Client->TakeMessages())
    {
      messages.push_back(std::move(m));
    }
    return !messages.empty() && messages.back().Type == "STRING" && messages.back().DeviceName == d.Options.PedalDevice &&
      messages.back().Text == "released";
  };
  if (!WaitUntil(released, d.Options.Timeout))
  {
    d.Lost("the stroke of " + std::to_string(seen.size()) + " poses ending at t = " + Seconds(seen.back()->Timestamp) +
      " (" + std::to_string(messages.size()) + " of " + std::to_string(seen.size() + 2) + " messages)");
  }
  bool pressed = false;
  for (const tracking::ReceivedMessage& m : messages)
  {
    if (m.Type == "STRING" && m.DeviceName == d.Options.PedalDevice)
    {
      pressed = m.Text == "pressed";
    }
    else if (pressed && m.Type == "TRANSFORM")
    {
      for (const tracking::ToolPose& pose : m.Poses)
      {
        if (pose.Name == name && pose.Valid)
        {
          keep(pose);
        }
      }
    }
  }
  if (tips.size() != seen.size() || !d.Same(timestamps.back() + d.Options.TimeOffset, seen.back()->Timestamp))
  {
    throw std::runtime_error("OpenIGTLink 127.0.0.1:" + std::to_string(d.Port) + ": the stroke ending at t = " +
      Seconds(seen.back()->Timestamp) + " arrived with " + std::to_string(tips.size()) + " of " +
      std::to_string(seen.size()) + " poses (client queue dropped " +
      std::to_string(d.Client->Statistics().QueueDropped) + ")");
  }
}
} // namespace lapnav::simulation
