// The two paths of a simulated session's samples: in process (bit-exact) and
// OpenIGTLink on loopback (TRANSFORM messages carry float32 elements, so a tip
// comes back within |tip| * 2^-24; the header time stamp, 32.32 fixed point, comes
// back within 0.1 us: the OpenIGTLink library truncates it through nanoseconds).
#include "SamplePlayer.h"

#include "OpenIGTLinkPoseServer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace sim = lapnav::simulation;

namespace
{
std::vector<sim::PointerSample> Samples(int n, double t0)
{
  std::vector<sim::PointerSample> samples;
  for (int i = 0; i < n; ++i)
  {
    sim::PointerSample s;
    s.Tip = Eigen::Vector3d(120.0 + 0.37 * i, -85.25 - 0.11 * i, 240.0 + std::sin(0.1 * i));
    s.Timestamp = t0 + 0.05 * i;
    samples.push_back(s);
  }
  return samples;
}

template <class Call>
std::string MessageOf(Call call)
{
  try
  {
    call();
  }
  catch (const std::exception& e)
  {
    return e.what();
  }
  return "(no exception)";
}
} // namespace

TEST(SamplePlayer, InProcessIsExactAndSkipsAnUnseenTool)
{
  sim::SimulatedSamplePlayer player;
  std::vector<sim::PointerSample> samples = Samples(5, 3.0);
  samples[2].Tip.x() = std::numeric_limits<double>::quiet_NaN();
  sim::Points tips;
  std::vector<double> times;
  player.Play(samples, sim::SamplePlayer::Acquisition::Stroke, tips, times);
  ASSERT_EQ(tips.size(), 4u);
  EXPECT_EQ(tips[2], samples[3].Tip);
  EXPECT_EQ(times[2], samples[3].Timestamp);
}

TEST(SamplePlayer, OpenIGTLinkCarriesPointsAndStrokesWithinFloatPrecision)
{
  sim::OpenIGTLinkSamplePlayer player;
  EXPECT_GT(player.Port(), 0);
  EXPECT_EQ(player.Description(), "OpenIGTLink 127.0.0.1:" + std::to_string(player.Port()));
  struct Case
  {
    sim::SamplePlayer::Acquisition Kind;
    int Count;
    double Start;
    std::uint64_t Messages; ///< what the acquisition adds on the wire
  };
  const Case cases[] = { { sim::SamplePlayer::Acquisition::Points, 4, 0.0, 4 },
    { sim::SamplePlayer::Acquisition::Stroke, 300, 12.5, 302 }, // + pedal pressed and released
    { sim::SamplePlayer::Acquisition::Points, 1, 1800.0, 1 } };
  std::uint64_t expected = 0;
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Count);
    const std::vector<sim::PointerSample> samples = Samples(c.Count, c.Start);
    sim::Points tips;
    std::vector<double> times;
    player.Play(samples, c.Kind, tips, times);
    ASSERT_EQ(tips.size(), samples.size());
    for (size_t i = 0; i < samples.size(); ++i)
    {
      // float32 has a 24-bit significand: half an ulp of the largest coordinate.
      const double bound = samples[i].Tip.cwiseAbs().maxCoeff() * std::ldexp(1.0, -24);
      EXPECT_LE((tips[i] - samples[i].Tip).cwiseAbs().maxCoeff(), bound) << i;
      EXPECT_NEAR(times[i], samples[i].Timestamp, 1e-7) << i; // the library truncates through nanoseconds
    }
    expected += c.Messages;
    EXPECT_EQ(player.MessagesSent(), expected);
    EXPECT_EQ(player.MessagesReceived(), expected);
  }
}

TEST(SamplePlayer, OpenIGTLinkSkipsAnUnseenToolInAStroke)
{
  sim::OpenIGTLinkSamplePlayer player;
  std::vector<sim::PointerSample> samples = Samples(6, 1.0);
  samples[0].Tip.z() = std::numeric_limits<double>::infinity();
  sim::Points tips;
  std::vector<double> times;
  player.Play(samples, sim::SamplePlayer::Acquisition::Stroke, tips, times);
  ASSERT_EQ(tips.size(), 5u);
  EXPECT_NEAR(times.front(), samples[1].Timestamp, 1e-7);
}

TEST(SamplePlayer, OpenIGTLinkStopClosesThePortAndRefusesToPlay)
{
  int port = 0;
  {
    sim::OpenIGTLinkSamplePlayer player;
    port = player.Port();
    player.Stop();
    sim::Points tips;
    std::vector<double> times;
    const std::string message =
      MessageOf([&] { player.Play(Samples(2, 0.0), sim::SamplePlayer::Acquisition::Points, tips, times); });
    EXPECT_NE(message.find("stopped (port " + std::to_string(port) + " closed)"), std::string::npos) << message;
  }
  // Nothing listens on the port any more: a new server may bind it.
  lapnav::tracking::OpenIGTLinkPoseServerOptions options;
  options.Port = port;
  EXPECT_NO_THROW(lapnav::tracking::OpenIGTLinkPoseServer{ options });
  // Destroyed without Stop: the destructor closes it too.
  {
    sim::OpenIGTLinkSamplePlayer player;
    port = player.Port();
  }
  options.Port = port;
  EXPECT_NO_THROW(lapnav::tracking::OpenIGTLinkPoseServer{ options });
}

TEST(SamplePlayer, OpenIGTLinkRefusesBadOptions)
{
  struct Case
  {
    sim::OpenIGTLinkSamplePlayerOptions Options;
    const char* Phrase;
  };
  std::vector<Case> cases(4);
  cases[0].Options.Timeout = 0.0;
  cases[0].Phrase = "timeout and the time offset must be finite and > 0";
  cases[1].Options.TimeOffset = std::numeric_limits<double>::quiet_NaN();
  cases[1].Phrase = "timeout and the time offset must be finite and > 0";
  cases[2].Options.TransformName = "AVeryLongStylusTipToTracker";
  cases[2].Phrase = "device names need 1 to 20 characters";
  cases[3].Options.PedalDevice = "";
  cases[3].Phrase = "device names need 1 to 20 characters";
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Phrase);
    try
    {
      sim::OpenIGTLinkSamplePlayer player(c.Options);
      ADD_FAILURE() << "accepted";
    }
    catch (const std::invalid_argument& e)
    {
      EXPECT_NE(std::string(e.what()).find(c.Phrase), std::string::npos) << e.what();
    }
  }
}
