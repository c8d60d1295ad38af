// `lapnav track info|landmarks|record|serve`: PLUS sequence files and
// OpenIGTLink tracking from the command line (Logic/Tracking; landmarks
// matched to a PLUS phantom definition through paired-point registration).
#include "lapnavCLI.h"
#include "lapnavSceneIO.h"

#include "OpenIGTLinkClient.h"
#include "OpenIGTLinkPoseServer.h"
#include "PivotLandmarks.h"
#include "PlusSequenceFile.h"
#include "SequenceReplay.h"

#include "PairedPointRegistration.h"
#include "Statistics.h"

#include "vtkMRMLMarkupsFiducialNode.h"

#include <vtkNew.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

namespace trk = lapnav::tracking;

namespace lapnav
{
namespace cli
{
namespace
{
std::atomic<bool> Interrupted{ false };

extern "C" void OnInterrupt(int)
{
  Interrupted = true;
}


std::string VectorText(const Eigen::Vector3d& v, int digits = 2)
{
  return Fixed(v.x(), digits) + " " + Fixed(v.y(), digits) + " " + Fixed(v.z(), digits);
}

trk::PlusSequence ReadSequence(const std::string& path)
{
  try
  {
    return trk::ReadPlusSequence(path);
  }
  catch (const std::exception& e)
  {
    throw Failure(e.what());
  }
}

Eigen::Vector3d ParseTip(const std::string& text)
{
  std::vector<double> values;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ','))
  {
    try
    {
      std::size_t used = 0;
      values.push_back(std::stod(item, &used));
      if (used != item.size() || !std::isfinite(values.back()))
      {
        throw std::invalid_argument(item);
      }
    }
    catch (const std::exception&)
    {
      throw UsageError("option --tip expects three numbers x,y,z in mm, not '" + text + "'");
    }
  }
  if (values.size() != 3)
  {
    throw UsageError("option --tip expects three numbers x,y,z in mm, not '" + text + "'");
  }
  return Eigen::Vector3d(values[0], values[1], values[2]);
}

double PositiveOption(const Arguments& args, const std::string& name, double fallback)
{
  const double value = args.GetDouble(name, fallback);
  if (!(value > 0) || !std::isfinite(value))
  {
    throw UsageError("option --" + name + " expects a positive number");
  }
  return value;
}

int TrackInfo(const std::vector<std::string>& argv)
{
  Arguments args(argv, {}, { "json" });
  if (args.Positionals().size() != 1)
  {
    throw UsageError("expects one PLUS sequence file");
  }
  const std::string path = args.Positionals()[0];
  const trk::PlusSequence sequence = ReadSequence(path);
  Output out(args.Flag("json"));
  const std::size_t frames = sequence.FrameCount();
  const double duration = frames > 1 ? sequence.Timestamps.back() - sequence.Timestamps.front() : 0.0;
  const double rate = duration > 0 ? static_cast<double>(frames - 1) / duration : 0.0;
  auto& doc = out.Document();
  doc["file"] = path;
  doc["frames"] = frames;
  doc["duration"] = duration;
  doc["rate"] = rate;
  doc["start"] = frames ? sequence.Timestamps.front() : 0.0;
  doc["transforms"] = nlohmann::json::array();
  out.Line("File: " + path);
  out.Line("Frames: " + std::to_string(frames));
  out.Line("Duration: " + Fixed(duration, 3) + " s (" + Fixed(rate, 2) + " Hz)");
  out.Line("Transforms:");
  std::size_t valid = 0;
  std::size_t total = 0;
  for (const auto& transform : sequence.Transforms)
  {
    std::size_t count = 0;
    for (const auto& pose : transform.second)
    {
      count += pose.Valid ? 1 : 0;
    }
    valid += count;
    total += transform.second.size();
    const double fraction = frames ? static_cast<double>(count) / static_cast<double>(frames) : 0.0;
    doc["transforms"].push_back({ { "name", transform.first }, { "valid", count }, { "validFraction", fraction } });
    std::ostringstream line;
    line << "  " << std::left << std::setw(24) << transform.first << std::right << " valid " << count << "/" << frames
         << " (" << Fixed(100.0 * fraction, 1) << " %)";
    out.Line(line.str());
  }
  const double fraction = total ? static_cast<double>(valid) / static_cast<double>(total) : 0.0;
  doc["validFraction"] = fraction;
  out.Line("Valid fraction (all transforms): " + Fixed(fraction, 3));
  out.Finish();
  return ExitSuccess;
}

int TrackLandmarks(const std::vector<std::string>& argv)
{
  Arguments args(argv,
    { "tip", "tip-from", "stylus", "reference", "phantom", "window", "tolerance", "rotation", "separation", "out" },
    { "json" });
  if (args.Positionals().size() != 1)
  {
    throw UsageError("expects one PLUS sequence file");
  }
  if (args.Has("tip") == args.Has("tip-from"))
  {
    throw UsageError("give the tip offset with exactly one of --tip x,y,z or --tip-from CONFIG.xml");
  }
  trk::PivotLandmarkOptions options;
  options.WindowDuration = PositiveOption(args, "window", options.WindowDuration);
  options.TipTolerance = PositiveOption(args, "tolerance", options.TipTolerance);
  options.MinimumRotation = PositiveOption(args, "rotation", options.MinimumRotation);
  options.MinimumSeparation = PositiveOption(args, "separation", options.MinimumSeparation);
  const std::string path = args.Positionals()[0];
  const std::string stylusName = args.Get("stylus", "StylusToTracker");
  const std::string referenceName = args.Get("reference", "ReferenceToTracker");
  Output out(args.Flag("json"));
  auto& doc = out.Document();

  Eigen::Vector3d tip;
  std::string phantomConfig = args.Get("phantom");
  if (args.Has("tip"))
  {
    tip = ParseTip(args.Get("tip"));
  }
  else
  {
    try
    {
      tip = trk::ReadPlusCoordinateDefinition(args.Get("tip-from"), "StylusTip", "Stylus").topRightCorner<3, 1>();
    }
    catch (const std::exception& e)
    {
      throw Failure(e.what());
    }
    if (phantomConfig.empty() && args.Get("tip-from").size() > 0)
    {
      phantomConfig = args.Get("tip-from"); // its PhantomDefinition, if it has one
    }
  }
  const trk::PlusSequence sequence = ReadSequence(path);
  const auto stylus = sequence.Transforms.find(stylusName);
  if (stylus == sequence.Transforms.end())
  {
    throw Failure(path + " has no transform " + stylusName + "Transform");
  }
  std::vector<trk::ToolPose> poses = stylus->second;
  std::string frameName = stylusName.substr(stylusName.find("To") + 2);
  if (referenceName != "none")
  {
    const auto reference = sequence.Transforms.find(referenceName);
    if (reference == sequence.Transforms.end())
    {
      throw Failure(path + " has no transform " + referenceName + "Transform (use --reference none for tracker coordinates)");
    }
    poses = trk::RelativePoses(stylus->second, reference->second);
    frameName = referenceName.substr(0, referenceName.find("To"));
  }
  std::vector<trk::PivotLandmark> landmarks;
  try
  {
    landmarks = trk::DetectPivotLandmarks(poses, tip, options);
  }
  catch (const std::exception& e)
  {
    throw Failure(e.what());
  }

  if (landmarks.empty())
  {
    throw Failure("no pivot landmarks in " + path + " (no " + Fixed(options.WindowDuration, 1) + " s window with the tip within " +
      Fixed(options.TipTolerance, 1) + " mm while the stylus turned " + Fixed(options.MinimumRotation, 0) +
      " degrees; check the tip offset, or loosen --tolerance / --rotation)");
  }
  doc["file"] = path;
  doc["tipOffset"] = { tip.x(), tip.y(), tip.z() };
  doc["frame"] = frameName;
  doc["landmarks"] = nlohmann::json::array();
  out.Line("Tip offset (stylus coordinates): " + VectorText(tip, 3) + " mm");
  out.Line(std::to_string(landmarks.size()) + " pivot landmarks in " + frameName + " coordinates (mm):");
  out.Line("     #        x        y        z   from (s)     to (s)  turned (deg)  tip rms (mm)");
  for (std::size_t i = 0; i < landmarks.size(); ++i)
  {
    const auto& l = landmarks[i];
    doc["landmarks"].push_back({ { "position", { l.Position.x(), l.Position.y(), l.Position.z() } },
      { "start", l.StartTime }, { "end", l.EndTime }, { "samples", l.SampleCount },
      { "rotationDegrees", l.RotationDegrees }, { "tipRms", l.TipRms } });
    std::ostringstream line;
    line << "  " << std::setw(4) << i + 1 << std::setw(9) << Fixed(l.Position.x(), 2) << std::setw(9)
         << Fixed(l.Position.y(), 2) << std::setw(9) << Fixed(l.Position.z(), 2) << std::setw(11) << Fixed(l.StartTime, 2)
         << std::setw(11) << Fixed(l.EndTime, 2) << std::setw(14) << Fixed(l.RotationDegrees, 1) << std::setw(14)
         << Fixed(l.TipRms, 2);
    out.Line(line.str());
  }

  if (!phantomConfig.empty())
  {
    std::vector<trk::NamedPoint> phantom;
    try
    {
      phantom = trk::ReadPlusPhantomLandmarks(phantomConfig);
    }
    catch (const std::exception& e)
    {
      if (args.Has("phantom"))
      {
        throw Failure(e.what());
      }
    }
    if (!phantom.empty() && phantom.size() != landmarks.size())
    {
      out.Line("Phantom: " + std::to_string(phantom.size()) + " landmarks defined but " +
        std::to_string(landmarks.size()) + " detected: not matched");
      doc["phantom"] = { { "defined", phantom.size() }, { "matched", false } };
    }
    else if (phantom.size() >= 3)
    {
      registration::Points detected, model;
      for (std::size_t i = 0; i < phantom.size(); ++i)
      {
        detected.push_back(landmarks[i].Position);
        model.push_back(phantom[i].Position);
      }
      const auto fit = registration::RegisterPairedPoints(detected, model);
      out.Line("Phantom landmarks of " + phantomConfig + ", matched in the order touched (rigid fit PhantomTo" +
        frameName + "):");
      out.Line("  name   phantom (mm)              detected (mm)               residual (mm)");
      nlohmann::json pairs = nlohmann::json::array();
      for (std::size_t i = 0; i < phantom.size(); ++i)
      {
        std::ostringstream line;
        line << "  " << std::left << std::setw(6) << phantom[i].Name << std::right << " " << std::left << std::setw(25)
             << VectorText(phantom[i].Position, 1) << " " << std::setw(27) << VectorText(landmarks[i].Position, 2)
             << std::right << Fixed(fit.residualLengths[i], 2);
        out.Line(line.str());
        pairs.push_back({ { "name", phantom[i].Name },
          { "phantom", { phantom[i].Position.x(), phantom[i].Position.y(), phantom[i].Position.z() } },
          { "residual", fit.residualLengths[i] } });
      }
      out.Line("FRE " + Fixed(fit.fre, 2) + " mm");
      doc["phantom"] = { { "defined", phantom.size() }, { "matched", true }, { "fre", fit.fre }, { "pairs", pairs } };
      nlohmann::json rows = nlohmann::json::array();
      for (int r = 0; r < 4; ++r)
      {
        rows.push_back({ fit.transform(r, 0), fit.transform(r, 1), fit.transform(r, 2), fit.transform(r, 3) });
      }
      doc["phantom"]["phantomTo" + frameName] = rows;
    }
  }

  if (args.Has("out"))
  {
    vtkNew<vtkMRMLMarkupsFiducialNode> markups;
    markups->SetName("PivotLandmarks");
    for (std::size_t i = 0; i < landmarks.size(); ++i)
    {
      double p[3] = { landmarks[i].Position.x(), landmarks[i].Position.y(), landmarks[i].Position.z() };
      markups->AddControlPoint(p, "L-" + std::to_string(i + 1));
    }
    WriteDataFile(markups, args.Get("out"));
    doc["output"] = args.Get("out");
    out.Line("Wrote " + args.Get("out"));
  }
  out.Finish();
  return ExitSuccess;
}

int TrackRecord(const std::vector<std::string>& argv)
{
  Arguments args(argv, { "host", "port", "duration", "out", "connect-timeout", "max-body" }, { "json" });
  if (!args.Positionals().empty())
  {
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  }
  trk::OpenIGTLinkClientOptions options;
  options.Host = args.Get("host", "127.0.0.1");
  options.Port = args.GetInt("port", 18944);
  if (options.Port < 1 || options.Port > 65535)
  {
    throw UsageError("option --port expects 1-65535");
  }
  const double duration = PositiveOption(args, "duration", 10.0);
  const double connectTimeout = PositiveOption(args, "connect-timeout", 5.0);
  if (args.Has("max-body"))
  {
    options.MaximumBodySize = static_cast<std::uint64_t>(PositiveOption(args, "max-body", 16.0) * 1024 * 1024);
  }
  const std::string outPath = args.Required("out");
  Output out(args.Flag("json"));

  trk::OpenIGTLinkClient client(options);
  client.Start();
  const auto connectDeadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(connectTimeout);
  while (!client.IsConnected() && std::chrono::steady_clock::now() < connectDeadline)
  {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!client.IsConnected())
  {
    const std::string error = client.LastError();
    client.Stop();
    throw Failure("no OpenIGTLink server at " + options.Host + ":" + std::to_string(options.Port) + " within " +
      Fixed(connectTimeout, 1) + " s (" + (error.empty() ? "no answer" : error) + "); is PlusServer running?");
  }
  Interrupted = false;
  const auto previous = std::signal(SIGINT, OnInterrupt);
  trk::PoseRecorder recorder;
  Progress progress("track record");
  const auto start = std::chrono::steady_clock::now();
  const auto end = start + std::chrono::duration<double>(duration);
  while (std::chrono::steady_clock::now() < end && !Interrupted)
  {
    for (const auto& message : client.TakeMessages())
    {
      for (const auto& pose : message.Poses)
      {
        recorder.Add(pose);
      }
    }
    progress.Update(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / duration);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  for (const auto& message : client.TakeMessages())
  {
    for (const auto& pose : message.Poses)
    {
      recorder.Add(pose);
    }
  }
  progress.Done();
  std::signal(SIGINT, previous);
  const auto stats = client.Statistics();
  const auto latencies = client.LatencySamples();
  const std::string lastError = client.LastError();
  client.Stop();

  auto& doc = out.Document();
  doc["server"] = options.Host + ":" + std::to_string(options.Port);
  doc["messages"] = stats.Messages;
  doc["frames"] = recorder.FrameCount();
  doc["crcErrors"] = stats.CrcErrors;
  doc["malformed"] = stats.MalformedMessages;
  doc["skipped"] = stats.SkippedUnknown;
  doc["oversized"] = stats.OversizedBodies;
  doc["disconnections"] = stats.Disconnections;
  doc["refusedOutOfOrder"] = recorder.Refused();
  doc["interrupted"] = Interrupted.load();
  out.Line("Recorded from OpenIGTLink " + options.Host + ":" + std::to_string(options.Port) + " for " +
    Fixed(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1) + " s" +
    (Interrupted ? " (interrupted)" : ""));
  out.Line("Messages " + std::to_string(stats.Messages) + " (TRANSFORM " + std::to_string(stats.Transforms) +
    ", POSITION " + std::to_string(stats.Positions) + ", TDATA " + std::to_string(stats.TrackingData) + ", STRING " +
    std::to_string(stats.Strings) + "); CRC errors " + std::to_string(stats.CrcErrors) + ", malformed " +
    std::to_string(stats.MalformedMessages) + ", skipped " + std::to_string(stats.SkippedUnknown) +
    ", disconnections " + std::to_string(stats.Disconnections));
  if (!latencies.empty())
  {
    const double p95 = metrics::Percentile(latencies, 95);
    doc["latencyMean"] = stats.LatencyMean;
    doc["latency95"] = p95;
    out.Line("Latency (sender time stamp to receipt) mean " + Fixed(1e3 * stats.LatencyMean, 2) + " ms, 95th percentile " +
      Fixed(1e3 * p95, 2) + " ms");
  }
  if (recorder.FrameCount() == 0)
  {
    throw Failure("received no poses from " + options.Host + ":" + std::to_string(options.Port) + " in " +
      Fixed(duration, 1) + " s" + (lastError.empty() ? "" : " (" + lastError + ")") + "; nothing written");
  }
  const trk::PlusSequence sequence = recorder.Sequence();
  try
  {
    trk::WritePlusSequence(sequence, outPath);
  }
  catch (const std::exception& e)
  {
    throw Failure(e.what());
  }
  nlohmann::json names = nlohmann::json::array();
  std::string list;
  for (const auto& transform : sequence.Transforms)
  {
    names.push_back(transform.first);
    list += (list.empty() ? "" : ", ") + transform.first;
  }
  doc["transforms"] = names;
  doc["output"] = outPath;
  out.Line("Wrote " + outPath + ": " + std::to_string(recorder.FrameCount()) + " frames of " + list);
  out.Finish();
  return ExitSuccess;
}

int TrackServe(const std::vector<std::string>& argv)
{
  Arguments args(argv, { "host", "port", "duration", "speed", "wait" }, { "loop" });
  if (args.Positionals().size() != 1)
  {
    throw UsageError("expects one PLUS sequence file");
  }
  const std::string path = args.Positionals()[0];
  trk::OpenIGTLinkPoseServerOptions options;
  options.Host = args.Get("host", "127.0.0.1");
  options.Port = args.GetInt("port", 18944);
  if (options.Port < 0 || options.Port > 65535)
  {
    throw UsageError("option --port expects 0-65535 (0: any free port)");
  }
  const double speed = PositiveOption(args, "speed", 1.0);
  const double duration = args.Has("duration") ? PositiveOption(args, "duration", 1.0) : INFINITY;
  const double wait = PositiveOption(args, "wait", 60.0);
  const bool loop = args.Flag("loop");
  const trk::PlusSequence sequence = ReadSequence(path);
  if (sequence.FrameCount() == 0)
  {
    throw Failure(path + " has no frames to serve");
  }
  for (const auto& transform : sequence.Transforms)
  {
    if (transform.first.size() > 20)
    {
      throw Failure("transform name " + transform.first + " is longer than OpenIGTLink's 20-character device names");
    }
  }
  std::unique_ptr<trk::OpenIGTLinkPoseServer> server;
  try
  {
    server = std::make_unique<trk::OpenIGTLinkPoseServer>(options);
  }
  catch (const std::exception& e)
  {
    throw Failure(e.what());
  }
  // Printed at once (and flushed) so a script or test can read the port.
  std::cout << "Serving " << sequence.FrameCount() << " frames of " << path << " on " << options.Host << ":"
            << server->Port() << std::endl;
  Interrupted = false;
  const auto previous = std::signal(SIGINT, OnInterrupt);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(std::min(wait, 1e7));
  while (!server->WaitForClient(0.1))
  {
    if (Interrupted || std::chrono::steady_clock::now() > deadline)
    {
      std::signal(SIGINT, previous);
      throw Failure("no client connected within " + Fixed(wait, 1) + " s");
    }
  }
  std::size_t sent = 0;
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  const double t0 = sequence.Timestamps.front();
  const double span = sequence.Timestamps.back() - t0;
  double passStart = 0.0;
  bool done = false;
  while (!done)
  {
    for (std::size_t i = 0; i < sequence.FrameCount() && !done; ++i)
    {
      const double due = passStart + (sequence.Timestamps[i] - t0) / speed;
      while (elapsed() < due && !Interrupted)
      {
        std::this_thread::sleep_for(std::chrono::duration<double>(std::min(0.005, due - elapsed())));
      }
      if (Interrupted || elapsed() > duration)
      {
        done = true;
        break;
      }
      // One time stamp per frame, as PLUS sends a tracker frame.
      const double now = trk::SystemTimeNow();
      for (const auto& transform : sequence.Transforms)
      {
        if (transform.second[i].Valid)
        {
          trk::ToolPose pose = transform.second[i];
          pose.Name = transform.first;
          server->SendPose(pose, now);
        }
      }
      ++sent;
    }
    passStart += span / speed + 1.0 / 15.0;
    done = done || !loop;
  }
  std::signal(SIGINT, previous);
  server->Stop();
  std::cout << "Sent " << sent << " frames" << std::endl;
  return ExitSuccess;
}

std::vector<Command> TrackCommands()
{
  return {
    { "track info", "frames, transforms, duration and rate of a PLUS sequence file",
      "usage: lapnav track info FILE.igs.mha|FILE.igs.nrrd [--json]\n"
      "  Reads a PLUS sequence file (per-frame <Tool>To<Reference>Transform, status, time stamp)\n"
      "  and prints its frame count, duration, rate and each transform's valid fraction.",
      TrackInfo },
    { "track landmarks", "landmarks touched by pivoting the stylus in a PLUS recording",
      "usage: lapnav track landmarks FILE.igs.mha (--tip x,y,z | --tip-from CONFIG.xml)\n"
      "         [--stylus StylusToTracker] [--reference ReferenceToTracker|none] [--phantom CONFIG.xml]\n"
      "         [--window 1.0] [--tolerance 1.5] [--rotation 10] [--separation 5] [--out FILE.mrk.json] [--json]\n"
      "  Finds windows of --window s in which the tip (stylus pose applied to the tip offset, mm)\n"
      "  stays within --tolerance mm while the stylus turns by more than --rotation degrees, in\n"
      "  the reference tool's coordinates. --tip-from reads the StylusTip-to-Stylus transform of a\n"
      "  PLUS device-set configuration; its PhantomDefinition landmarks (or --phantom's) are matched\n"
      "  in the order touched and registered rigidly (FRE, residuals). Exit 1 if none is found.",
      TrackLandmarks },
    { "track record", "record tool poses from an OpenIGTLink server (PLUS) to a PLUS sequence file",
      "usage: lapnav track record [--host 127.0.0.1] [--port 18944] [--duration 10] --out FILE.igs.mha\n"
      "         [--connect-timeout 5] [--max-body 16] [--json]\n"
      "  Connects to an OpenIGTLink server (PlusServer), records every TRANSFORM/POSITION/TDATA pose\n"
      "  for --duration s (Ctrl-C stops early and still writes), and writes a PLUS sequence file.\n"
      "  Reconnects if the server drops; exit 1 if no server answers within --connect-timeout s.",
      TrackRecord },
    { "track serve", "send a PLUS recording as OpenIGTLink TRANSFORMs (a stand-in for PlusServer)",
      "usage: lapnav track serve FILE.igs.mha [--host 127.0.0.1] [--port 18944] [--speed 1] [--loop]\n"
      "         [--duration S] [--wait 60]\n"
      "  Listens on --host:--port (0: any free port, printed), waits up to --wait s for a client, then\n"
      "  sends each frame's valid transforms at the recording's pace (time stamps: now).",
      TrackServe },
  };
}
} // namespace

LAPNAV_REGISTER_COMMANDS(TrackCommands);
} // namespace cli
} // namespace lapnav
