// `lapnav track info|landmarks|record|serve` as a user runs them: the real
// PLUS recording, a record-from-serve round trip over loopback OpenIGTLink,
// refusals with exit 1 and usage errors with exit 2.
#include "MRMLTestUtilities.h"
#include "lapnavTestRunner.h"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern char** environ;

using lapnavtest::Lapnav;
using lapnavtest::Q;
using lapnavtest::RunResult;

namespace
{
const char* const Recording = "plus_tracked_stylus_landmarks/EightLandmarkPointsTrackedForPhantomRegistration.igs.mha";
const char* const Config = "plus_tracked_stylus_landmarks/PlusDeviceSet_fCal_Sim_RecordPhantomLandmarks.xml";

std::size_t Count(const std::string& text, const std::string& what)
{
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1))
  {
    ++n;
  }
  return n;
}

/// The 16 numbers of `field` in a sequence file's text.
std::vector<double> Field(const std::string& text, const std::string& field)
{
  const auto start = text.find(field + " = ");
  std::vector<double> values;
  if (start == std::string::npos)
  {
    return values;
  }
  std::istringstream line(text.substr(start + field.size() + 3, text.find('\n', start) - start - field.size() - 3));
  double v;
  while (line >> v)
  {
    values.push_back(v);
  }
  return values;
}

/// `lapnav track serve ...` in the background, killed by its pid.
class ServeProcess
{
public:
  explicit ServeProcess(const std::vector<std::string>& extra)
  {
    std::vector<std::string> args = { LAPNAV_EXECUTABLE, "track", "serve" };
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args)
    {
      argv.push_back(a.data());
    }
    argv.push_back(nullptr);
    int fds[2];
    if (::pipe(fds) != 0)
    {
      return;
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    if (posix_spawn(&this->Pid, argv[0], &actions, nullptr, argv.data(), environ) != 0)
    {
      this->Pid = -1;
    }
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
    this->Output = ::fdopen(fds[0], "r");
    char line[4096];
    if (this->Output && std::fgets(line, sizeof(line), this->Output))
    {
      this->FirstLine = line;
      const auto colon = this->FirstLine.rfind(':');
      if (colon != std::string::npos)
      {
        this->Port = std::atoi(this->FirstLine.c_str() + colon + 1);
      }
    }
  }
  ~ServeProcess()
  {
    if (this->Pid > 0)
    {
      ::kill(this->Pid, SIGKILL);
      int status = 0;
      ::waitpid(this->Pid, &status, 0);
    }
    if (this->Output)
    {
      std::fclose(this->Output);
    }
  }
  int Port = 0;
  std::string FirstLine;

private:
  pid_t Pid = -1;
  FILE* Output = nullptr;
};
} // namespace

TEST(LapnavTrack, InfoOnTheRealRecording)
{
  LAPNAV_REQUIRE_SHARED_DATA(path, Recording);
  mrmltest::TemporaryDirectory dir;
  const RunResult r = Lapnav("track info " + Q(path) + " --json", dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const auto doc = nlohmann::json::parse(r.Out);
  EXPECT_EQ(doc["frames"], 1000);
  // First and last time stamps as written in the file.
  EXPECT_NEAR(doc["duration"].get<double>(), 347.0668714287492 - 280.4611428572264, 1e-9);
  EXPECT_NEAR(doc["rate"].get<double>(), 999 / (347.0668714287492 - 280.4611428572264), 1e-9);
  ASSERT_EQ(doc["transforms"].size(), 2u);
  EXPECT_EQ(doc["transforms"][0]["name"], "ReferenceToTracker");
  EXPECT_EQ(doc["transforms"][1]["name"], "StylusToTracker");
  const std::string text = mrmltest::ReadFile(path);
  EXPECT_EQ(doc["transforms"][1]["valid"].get<std::size_t>(), Count(text, "StylusToTrackerTransformStatus = OK"));
  const RunResult plain = Lapnav("track info " + Q(path), dir);
  EXPECT_NE(plain.Out.find("Frames: 1000"), std::string::npos) << plain.Out;
}

TEST(LapnavTrack, InfoRefusesNonPlusAndTruncatedFiles)
{
  LAPNAV_REQUIRE_SHARED_DATA(path, Recording);
  mrmltest::TemporaryDirectory dir;
  mrmltest::WriteFile(dir.File("notes.igs.mha"), "just some notes\nnothing else\n");
  const std::string text = mrmltest::ReadFile(path);
  mrmltest::WriteFile(dir.File("cut.igs.mha"), text.substr(0, text.size() / 2));
  struct Case
  {
    std::string Args;
    int Exit;
    const char* Phrase;
  };
  for (const Case& c : { Case{ "track info " + Q(dir.File("notes.igs.mha")), 1, "not a MetaImage header line" },
         Case{ "track info " + Q(dir.File("cut.igs.mha")), 1, "truncated file" },
         Case{ "track info " + Q(dir.File("missing.igs.mha")), 1, "cannot open" },
         Case{ "track info", 2, "expects one PLUS sequence file" },
         Case{ "track landmarks " + Q(path), 2, "exactly one of --tip" },
         Case{ "track landmarks " + Q(path) + " --tip 1,2", 2, "three numbers x,y,z" },
         Case{ "track landmarks " + Q(path) + " --tip 0,0,0 --stylus NeedleToTracker", 1, "no transform NeedleToTrackerTransform" },
         Case{ "track landmarks " + Q(path) + " --tip-from " + Q(dir.File("notes.igs.mha")), 1, "not a PLUS device-set configuration" },
         Case{ "track landmarks " + Q(path) + " --tip 0,0,0 --reference none", 1, "no pivot landmarks" },
         Case{ "track record --port 70000 --out x.igs.mha", 2, "1-65535" } })
  {
    const RunResult r = Lapnav(c.Args, dir);
    EXPECT_EQ(r.ExitCode, c.Exit) << c.Args << "\n" << r.Err;
    EXPECT_NE(r.Err.find(c.Phrase), std::string::npos) << c.Args << "\n" << r.Err;
  }
}

TEST(LapnavTrack, LandmarksOfTheRealRecordingMatchTheFcalPhantom)
{
  LAPNAV_REQUIRE_SHARED_DATA(path, Recording);
  LAPNAV_REQUIRE_SHARED_DATA(config, Config);
  mrmltest::TemporaryDirectory dir;
  const RunResult r = Lapnav("track landmarks " + Q(path) + " --tip-from " + Q(config) + " --out " +
      Q(dir.File("landmarks.mrk.json")) + " --json", dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const auto doc = nlohmann::json::parse(r.Out);
  // The configuration's StylusTip-to-Stylus translation.
  EXPECT_DOUBLE_EQ(doc["tipOffset"][0].get<double>(), 108.565);
  EXPECT_EQ(doc["frame"], "Reference");
  EXPECT_EQ(doc["landmarks"].size(), 8u); // the recording touches the phantom's 8 landmarks
  ASSERT_TRUE(doc["phantom"]["matched"].get<bool>());
  EXPECT_LT(doc["phantom"]["fre"].get<double>(), 3.0);
  const std::string markups = mrmltest::ReadFile(dir.File("landmarks.mrk.json"));
  EXPECT_EQ(Count(markups, "\"label\": \"L-"), 8u) << markups.substr(0, 400);
}

TEST(LapnavTrack, RecordsWhatServeSendsOverOpenIGTLink)
{
  LAPNAV_REQUIRE_SHARED_DATA(path, Recording);
  mrmltest::TemporaryDirectory dir;
  ServeProcess serve({ path, "--port", "0", "--wait", "30" });
  ASSERT_GT(serve.Port, 0) << serve.FirstLine;
  EXPECT_NE(serve.FirstLine.find("Serving 1000 frames"), std::string::npos) << serve.FirstLine;
  const std::string out = dir.File("recorded.igs.mha");
  const RunResult r = Lapnav("track record --port " + std::to_string(serve.Port) + " --duration 1.5 --out " + Q(out) + " --json", dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const auto doc = nlohmann::json::parse(r.Out);
  EXPECT_GE(doc["frames"].get<int>(), 5); // 15 Hz for 1.5 s
  EXPECT_EQ(doc["crcErrors"], 0);
  EXPECT_EQ(doc["transforms"], nlohmann::json({ "ReferenceToTracker", "StylusToTracker" }));
  // The first recorded frame is the recording's first, to float precision (TRANSFORM carries float32).
  const std::vector<double> original = Field(mrmltest::ReadFile(path), "Seq_Frame0000_StylusToTrackerTransform");
  const std::vector<double> recorded = Field(mrmltest::ReadFile(out), "Seq_Frame0000_StylusToTrackerTransform");
  ASSERT_EQ(recorded.size(), 16u);
  for (int i = 0; i < 16; ++i)
  {
    EXPECT_NEAR(recorded[i], original[i], 1e-4 * std::max(1.0, std::abs(original[i]))) << i;
  }
  const RunResult info = Lapnav("track info " + Q(out) + " --json", dir);
  ASSERT_EQ(info.ExitCode, 0) << info.Err;
  EXPECT_EQ(nlohmann::json::parse(info.Out)["frames"], doc["frames"]);
}

TEST(LapnavTrack, RecordFromNoServerIsAClearError)
{
  mrmltest::TemporaryDirectory dir;
  int port = 0;
  {
    // A port that was free a moment ago: serve on any port, then stop it.
    LAPNAV_REQUIRE_SHARED_DATA(path, Recording);
    ServeProcess serve({ path, "--port", "0", "--wait", "30" });
    port = serve.Port;
  }
  ASSERT_GT(port, 0);
  const RunResult r = Lapnav("track record --port " + std::to_string(port) +
      " --duration 1 --connect-timeout 0.5 --out " + Q(dir.File("x.igs.mha")), dir);
  EXPECT_EQ(r.ExitCode, 1);
  EXPECT_NE(r.Err.find("no OpenIGTLink server at 127.0.0.1:" + std::to_string(port)), std::string::npos) << r.Err;
  EXPECT_NE(r.Err.find("refused"), std::string::npos) << r.Err;
  EXPECT_FALSE(std::ifstream(dir.File("x.igs.mha")).good());
}
