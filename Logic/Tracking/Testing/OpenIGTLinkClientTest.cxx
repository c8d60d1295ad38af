// The OpenIGTLink client against a real OpenIGTLink server process on
// loopback (LapNavIgtlTestServer, messages packed by the OpenIGTLink library).
#include "IgtlTestServerProcess.h"
#include "OpenIGTLinkClient.h"
#include "OpenIGTLinkPoseServer.h"
#include "TrackingTestUtilities.h"

#include "Statistics.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <thread>

using namespace lapnav::tracking;
using trackingtest::IgtlTestServerProcess;

namespace
{
/// Polls until `done` holds; the limit only keeps a broken build from hanging.
bool WaitFor(const std::function<bool()>& done, double seconds = 10.0)
{
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline)
  {
    if (done())
    {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return done();
}

OpenIGTLinkClientOptions LocalOptions(int port)
{
  OpenIGTLinkClientOptions options;
  options.Host = "127.0.0.1";
  options.Port = port;
  options.ReconnectInitialDelay = 0.05;
  options.ReconnectMaximumDelay = 0.2;
  return options;
}

std::vector<double> Xs(const std::vector<ReceivedMessage>& messages, const std::string& name)
{
  std::vector<double> xs;
  for (const auto& message : messages)
  {
    for (const auto& pose : message.Poses)
    {
      if (pose.Name == name)
      {
        xs.push_back(pose.Matrix(0, 3));
      }
    }
  }
  return xs;
}
} // namespace

TEST(OpenIGTLinkClient, DecodesTransformPositionTrackingDataAndString)
{
  IgtlTestServerProcess server({ "timestamp", "1700000000.25", "rotated", "StylusToTracker", "position",
    "ProbeToRefTransform", "tdata", "NeedleToTracker", "ReferenceToTracker", "string", "Pedal", "pressed",
    "hold" });
  OpenIGTLinkClient client(LocalOptions(server.GetPort()));
  EXPECT_EQ(client.Description(), "OpenIGTLink 127.0.0.1:" + std::to_string(server.GetPort()));
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return client.Statistics().Strings == 1; })) << client.LastError();
  EXPECT_TRUE(client.IsConnected());
  EXPECT_EQ(client.State(), ConnectionState::Connected);

  const auto stylus = client.LatestPose("StylusToTracker");
  ASSERT_TRUE(stylus);
  Eigen::Matrix4d expected;
  expected << 0, -1, 0, 1, 1, 0, 0, 2, 0, 0, 1, 3, 0, 0, 0, 1;
  EXPECT_TRUE(stylus->Matrix.isApprox(expected, 1e-6)) << stylus->Matrix;
  EXPECT_TRUE(stylus->Valid);
  EXPECT_NEAR(stylus->Timestamp, 1700000000.25, 1e-6);
  // Either spelling of a PLUS transform name finds the pose.
  EXPECT_TRUE(client.LatestPose("StylusToTrackerTransform"));

  // POSITION: quaternion (x, y, z, w) = (sqrt(.5), 0, 0, sqrt(.5)): 90 degrees about x.
  // Device names hold 20 characters, so PLUS's "...Transform" spelling fits short names only.
  const auto probe = client.LatestPose("ProbeToRef");
  ASSERT_TRUE(probe);
  Eigen::Matrix4d rotatedX;
  rotatedX << 1, 0, 0, 4, 0, 0, -1, 5, 0, 1, 0, 6, 0, 0, 0, 1;
  EXPECT_TRUE(probe->Matrix.isApprox(rotatedX, 1e-6)) << probe->Matrix;

  ASSERT_TRUE(client.LatestPose("NeedleToTracker"));
  ASSERT_TRUE(client.LatestPose("ReferenceToTracker"));
  EXPECT_DOUBLE_EQ(client.LatestPose("NeedleToTracker")->Matrix(0, 3), 7.0);
  EXPECT_DOUBLE_EQ(client.LatestPose("ReferenceToTracker")->Matrix(0, 3), 8.0);
  EXPECT_EQ(client.TransformNames(),
    (std::vector<std::string>{ "NeedleToTracker", "ProbeToRef", "ReferenceToTracker", "StylusToTracker" }));
  EXPECT_FALSE(client.LatestPose("CameraToTracker"));

  const auto strings = client.TakeStrings();
  ASSERT_EQ(strings.size(), 1u);
  EXPECT_EQ(strings[0].DeviceName, "Pedal");
  EXPECT_EQ(strings[0].Text, "pressed");
  EXPECT_NEAR(strings[0].SenderTimestamp, 1700000000.25, 1e-6);
  const auto rest = client.TakeMessages();
  ASSERT_EQ(rest.size(), 3u);
  EXPECT_EQ(rest[0].Type, "TRANSFORM");
  EXPECT_EQ(rest[1].Type, "POSITION");
  EXPECT_EQ(rest[2].Type, "TDATA");
  EXPECT_EQ(rest[2].Poses.size(), 2u);
  EXPECT_TRUE(client.TakeMessages().empty());
  const auto stats = client.Statistics();
  EXPECT_EQ(stats.Messages, 4u);
  EXPECT_EQ(stats.CrcErrors + stats.MalformedMessages + stats.SkippedUnknown, 0u);
  client.Stop();
  EXPECT_EQ(client.State(), ConnectionState::Stopped);
}

TEST(OpenIGTLinkClient, ReadsVersion2MessagesWithTheirTransformStatus)
{
  // Protocol v3 (header version 2): extended header, content, metadata.
  IgtlTestServerProcess server({ "v2transform", "StylusToTracker", "11", "OK", "v2transform", "ProbeToTracker", "12",
    "INVALID", "hold" });
  OpenIGTLinkClient client(LocalOptions(server.GetPort()));
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return client.Statistics().Transforms == 2; })) << client.LastError();
  const auto stylus = client.LatestPose("StylusToTracker");
  const auto probe = client.LatestPose("ProbeToTracker");
  ASSERT_TRUE(stylus && probe);
  EXPECT_EQ(stylus->Matrix(0, 3), 11.0);
  EXPECT_TRUE(stylus->Valid);
  EXPECT_EQ(probe->Matrix(0, 3), 12.0);
  EXPECT_FALSE(probe->Valid); // metadata TransformStatus = INVALID
  EXPECT_EQ(client.Statistics().MalformedMessages, 0u);
}

TEST(OpenIGTLinkClient, SkipsDropsAndRefusesBadMessagesThenReconnects)
{
  // Connection 1: good, wrong CRC, unknown type, good, wrong body layout, good,
  // then a header declaring 1 TiB. Connection 2: good, then a garbled header.
  // Connection 3: good, held.
  IgtlTestServerProcess server({ "transform", "StylusToTracker", "1", "badcrc", "StylusToTracker", "2", "unknown",
    "transform", "StylusToTracker", "3", "badsize", "StylusToTracker", "transform", "StylusToTracker", "4",
    "oversized", "hold", "--next", "transform", "StylusToTracker", "5", "garbage", "hold", "--next", "transform",
    "StylusToTracker", "6", "hold" });
  OpenIGTLinkClient client(LocalOptions(server.GetPort()));
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return client.Statistics().Connections == 3 && client.Statistics().Transforms == 5; }))
    << client.LastError();
  const auto stats = client.Statistics();
  EXPECT_EQ(stats.CrcErrors, 1u);
  EXPECT_EQ(stats.SkippedUnknown, 1u);
  EXPECT_EQ(stats.OversizedBodies, 1u);
  EXPECT_EQ(stats.MalformedMessages, 2u); // the 40-byte TRANSFORM and the garbled header
  EXPECT_EQ(stats.Disconnections, 2u);
  EXPECT_EQ(Xs(client.TakeMessages(), "StylusToTracker"), (std::vector<double>{ 1, 3, 4, 5, 6 }));
  EXPECT_DOUBLE_EQ(client.LatestPose("StylusToTracker")->Matrix(0, 3), 6.0);
  EXPECT_TRUE(client.IsConnected());
}

TEST(OpenIGTLinkClient, ReportsEachRefusalInLastError)
{
  struct Case
  {
    std::vector<std::string> Script;
    const char* Phrase;
  };
  const std::vector<Case> cases = {
    { { "badcrc", "StylusToTracker", "2", "hold" }, "CRC mismatch in TRANSFORM StylusToTracker" },
    { { "badsize", "StylusToTracker", "hold" }, "body of 40 bytes, expected 48" },
    { { "oversized", "hold" }, "declares a body of 1099511627776 bytes, above the limit of 16777216" },
    { { "garbage", "hold" }, "malformed OpenIGTLink header" },
  };
  for (const Case& c : cases)
  {
    IgtlTestServerProcess server(c.Script);
    OpenIGTLinkClientOptions options = LocalOptions(server.GetPort());
    options.Reconnect = false;
    OpenIGTLinkClient client(options);
    client.Start();
    ASSERT_TRUE(WaitFor([&] { return client.LastError().find(c.Phrase) != std::string::npos; }))
      << "wanted '" << c.Phrase << "', got '" << client.LastError() << "'";
  }
}

TEST(OpenIGTLinkClient, ServerKilledMidMessageAndRestartedOnTheSamePort)
{
  auto server = std::make_unique<IgtlTestServerProcess>(
    std::vector<std::string>{ "stream", "StylusToTracker", "20", "200", "half", "StylusToTracker", "hold" });
  const int port = server->GetPort();
  OpenIGTLinkClient client(LocalOptions(port));
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return client.Statistics().Transforms == 20; })) << client.LastError();
  // The half message is in the client's socket now; the server dies mid-message.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  server->Kill();
  ASSERT_TRUE(WaitFor([&] { return client.Statistics().Disconnections == 1; }));
  EXPECT_FALSE(client.IsConnected());
  EXPECT_NE(client.LastError().find("closed the connection"), std::string::npos) << client.LastError();
  // The cache keeps the last pose seen; the half message produced none.
  EXPECT_DOUBLE_EQ(client.LatestPose("StylusToTracker")->Matrix(0, 3), 19.0);
  EXPECT_EQ(client.Statistics().Transforms, 20u);
  // While nobody listens, the client keeps trying (refused connections).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(client.Statistics().Connections, 1u);
  EXPECT_NE(client.State(), ConnectionState::Connected);

  server = std::make_unique<IgtlTestServerProcess>(
    std::vector<std::string>{ "transform", "StylusToTracker", "1000", "hold" }, port);
  ASSERT_EQ(server->GetPort(), port);
  ASSERT_TRUE(WaitFor([&] { return client.Statistics().Transforms == 21; })) << client.LastError();
  EXPECT_EQ(client.Statistics().Connections, 2u);
  EXPECT_TRUE(client.IsConnected());
  EXPECT_DOUBLE_EQ(client.LatestPose("StylusToTracker")->Matrix(0, 3), 1000.0);
  const auto xs = Xs(client.TakeMessages(), "StylusToTracker");
  ASSERT_EQ(xs.size(), 21u);
  for (int i = 0; i < 20; ++i)
  {
    EXPECT_EQ(xs[i], i);
  }
  EXPECT_EQ(xs[20], 1000.0);
}

TEST(OpenIGTLinkClient, UnreachableServerIsAStateNotABlock)
{
  // A port that was just free: bind to an ephemeral port, then release it.
  int port = 0;
  {
    IgtlTestServerProcess probe({});
    port = probe.GetPort();
  }
  OpenIGTLinkClientOptions options = LocalOptions(port);
  options.Reconnect = false;
  OpenIGTLinkClient client(options);
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return client.State() == ConnectionState::Failed; }));
  EXPECT_FALSE(client.IsConnected());
  EXPECT_NE(client.LastError().find("cannot connect to 127.0.0.1:" + std::to_string(port)), std::string::npos)
    << client.LastError();
  EXPECT_NE(client.LastError().find("refused"), std::string::npos) << client.LastError();
  EXPECT_EQ(client.Statistics().Connections, 0u);
  EXPECT_TRUE(client.TransformNames().empty());
  // Once a server is there, starting again connects.
  IgtlTestServerProcess server({ "transform", "StylusToTracker", "3", "hold" }, port);
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return client.LatestPose("StylusToTracker").has_value(); })) << client.LastError();
  EXPECT_EQ(client.Statistics().Connections, 1u);
}

TEST(OpenIGTLinkClient, RefusesBadOptions)
{
  OpenIGTLinkClientOptions options;
  options.Port = 0;
  EXPECT_THROW_WITH(OpenIGTLinkClient{ options }, std::invalid_argument, "port 0 is outside 1-65535");
  options = {};
  options.Host = "";
  EXPECT_THROW_WITH(OpenIGTLinkClient{ options }, std::invalid_argument, "host name is empty");
  options = {};
  options.MaximumBodySize = 1ull << 31;
  EXPECT_THROW_WITH(OpenIGTLinkClient{ options }, std::invalid_argument, "above 1 GiB");
  options = {};
  options.ConnectTimeout = 0.0;
  EXPECT_THROW_WITH(OpenIGTLinkClient{ options }, std::invalid_argument, "must be positive");
}

TEST(OpenIGTLinkClient, Stream500HzFor10sDropsNothing)
{
  IgtlTestServerProcess server({ "stream", "StylusToTracker", "5000", "500", "hold" });
  OpenIGTLinkClientOptions options = LocalOptions(server.GetPort());
  // Drained every 10 ms as a caller would; the default queue (4096 messages,
  // 8 s at 500 Hz) absorbs a test thread starved by a loaded machine.
  OpenIGTLinkClient client(options);
  client.Start();
  std::vector<double> xs;
  WaitFor(
    [&] {
      const auto taken = Xs(client.TakeMessages(), "StylusToTracker");
      xs.insert(xs.end(), taken.begin(), taken.end());
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      return xs.size() >= 5000;
    },
    30.0);
  const auto stats = client.Statistics();
  ASSERT_EQ(xs.size(), 5000u) << client.LastError();
  for (int i = 0; i < 5000; ++i)
  {
    ASSERT_EQ(xs[i], i) << "message " << i;
  }
  EXPECT_EQ(stats.Transforms, 5000u);
  EXPECT_EQ(stats.QueueDropped, 0u);
  EXPECT_EQ(stats.Connections, 1u);
  EXPECT_EQ(stats.LatencyCount, 5000u);
  const auto latencies = client.LatencySamples();
  ASSERT_EQ(latencies.size(), 5000u);
  // Printed, not asserted: latency depends on the machine's load.
  std::cout << "[ latency  ] 500 Hz x 10 s over loopback: " << stats.Transforms << " messages, mean "
            << 1e3 * stats.LatencyMean << " ms, 95th percentile " << 1e3 * lapnav::metrics::Percentile(latencies, 95)
            << " ms, maximum " << 1e3 * stats.LatencyMaximum << " ms" << std::endl;
}

TEST(OpenIGTLinkPoseServer, SendsPosesAndStringsToTheClient)
{
  OpenIGTLinkPoseServerOptions serverOptions;
  serverOptions.Port = 0;
  OpenIGTLinkPoseServer server(serverOptions);
  ASSERT_GT(server.Port(), 0);
  OpenIGTLinkPoseServerOptions taken;
  taken.Port = server.Port();
  EXPECT_THROW_WITH(OpenIGTLinkPoseServer{ taken }, std::runtime_error,
    "cannot listen on 127.0.0.1:" + std::to_string(server.Port()));
  OpenIGTLinkPoseServerOptions badHost;
  badHost.Host = "not-an-address";
  EXPECT_THROW_WITH(OpenIGTLinkPoseServer{ badHost }, std::runtime_error, "not an IPv4 address");

  OpenIGTLinkClient client(LocalOptions(server.Port()));
  client.Start();
  ASSERT_TRUE(server.WaitForClient(10.0));
  ToolPose pose;
  pose.Name = "StylusToTracker";
  pose.Matrix << 0, 0, 1, 10.5, 0, 1, 0, -20.25, -1, 0, 0, 30.125, 0, 0, 0, 1;
  EXPECT_EQ(server.SendPose(pose, 1700000001.5), 1u);
  EXPECT_EQ(server.SendString("Pedal", "pressed"), 1u);
  ASSERT_TRUE(WaitFor([&] { return client.Statistics().Strings == 1; })) << client.LastError();
  const auto received = client.LatestPose("StylusToTracker");
  ASSERT_TRUE(received);
  EXPECT_EQ(received->Matrix, pose.Matrix); // every element is exact in float
  EXPECT_NEAR(received->Timestamp, 1700000001.5, 1e-6);
  EXPECT_EQ(client.TakeStrings().at(0).Text, "pressed");
  pose.Name = "ThisNameIsLongerThanTwenty";
  EXPECT_THROW_WITH(server.SendPose(pose), std::invalid_argument, "must have 1 to 20 characters");
  server.Stop();
  ASSERT_TRUE(WaitFor([&] { return !client.IsConnected(); }));
}
