// `lapnav simulate-study` and `lapnav run` as a user runs them: the study's
// statistics are consistent with the per-participant CSV, noiseless fiducials
// give exactly no TRE increase, a saved participant re-runs to the same
// metrics, a drifted baseline fails, and bad command lines exit 2; `lapnav
// demo --openigtlink` gives the plain demo's TREs (loopback only).
#include "MRMLTestUtilities.h"
#include "lapnavTestRunner.h"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

using lapnavtest::Lapnav;
using lapnavtest::Q;
using lapnavtest::RunResult;

namespace
{
std::vector<std::vector<double>> ReadCsv(const std::string& path)
{
  std::ifstream in(path);
  std::string line;
  std::getline(in, line); // header
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line))
  {
    std::vector<double> row;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ','))
    {
      row.push_back(std::stod(cell));
    }
    rows.push_back(row);
  }
  return rows;
}
} // namespace

TEST(SimulateStudy, TableAgreesWithTheCsvAndNoiselessFiducialsAddNoError)
{
  mrmltest::TemporaryDirectory dir;
  const std::string out = dir.File("study");
  RunResult r = Lapnav("simulate-study --phantom ellipsoid --participants 4 --seed 3 --no-pictures --json --out " +
      Q(out), dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err << r.Out;
  nlohmann::json d = nlohmann::json::parse(r.Out);
  EXPECT_EQ(d["participants"], 4);
  std::vector<std::vector<double>> rows = ReadCsv(out + "/study.csv");
  ASSERT_EQ(rows.size(), 4u);
  // Mean TRE increase = mean of (SR - ICP) over the CSV's rows (columns 3 and 4).
  double increase = 0.0;
  double secondary = 0.0;
  for (const auto& row : rows)
  {
    ASSERT_GE(row.size(), 16u);
    increase += (row[4] - row[3]) / 4.0;
    secondary += row[4] / 4.0;
    EXPECT_GE(row[13], 200.0); // ICP ran on at least 200 surface points
  }
  EXPECT_NEAR(d["treIncrease"]["mean"].get<double>(), increase, 1e-6);
  EXPECT_NEAR(d["tre"]["secondary"]["mean"].get<double>(), secondary, 1e-6);
  EXPECT_LT(d["treIncrease"]["lower"].get<double>(), increase);
  EXPECT_GT(d["treIncrease"]["upper"].get<double>(), increase);
  double p = d["pairedTTest"]["p"].get<double>();
  EXPECT_TRUE(p >= 0.0 && p <= 1.0) << p;
  EXPECT_TRUE(mrmltest::ReadFile(out + "/report.html").find("TRE increase primary -&gt; secondary") !=
    std::string::npos);

  // Without pointer noise the fiducials carry the primary registration over
  // exactly: the TRE increase is zero for every participant.
  RunResult exact = Lapnav("simulate-study --phantom ellipsoid --participants 3 --seed 5 --fle 0 --bending 0 "
                           "--slip 0 --no-pictures --json --out " + Q(dir.File("exact")), dir);
  ASSERT_EQ(exact.ExitCode, 0) << exact.Err << exact.Out;
  for (const auto& row : ReadCsv(dir.File("exact") + "/study.csv"))
  {
    EXPECT_NEAR(row[4], row[3], 1e-6);
  }
}

TEST(SimulateStudy, RefusesBadCommandLines)
{
  mrmltest::TemporaryDirectory dir;
  struct Case
  {
    const char* Args;
    const char* Phrase;
  };
  const Case cases[] = {
    { "--participants 1", "--participants must be in [2, 1000]" },
    { "--participants 5000", "--participants must be in [2, 1000]" },
    { "--fle -1", "--fle" },
    { "--slip 3", "--slip must be a probability" },
    { "--surface-points 150", "--surface-points must be in [200, 5000]" },
    { "--phantom cube", "--phantom knows only 'ellipsoid'" },
    { "--wrong", "--wrong" },
  };
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Args);
    RunResult r = Lapnav(std::string("simulate-study --no-pictures --out ") + Q(dir.File("x")) + " " + c.Args, dir);
    EXPECT_EQ(r.ExitCode, 2);
    EXPECT_NE(r.Err.find(c.Phrase), std::string::npos) << r.Err;
  }
}

TEST(Run, ReRunsASavedWorkflowToTheSameMetricsAndFailsOnDrift)
{
  mrmltest::TemporaryDirectory dir;
  const std::string out = dir.File("study");
  RunResult study = Lapnav("simulate-study --phantom ellipsoid --participants 2 --seed 11 --save-scenes "
                           "--no-pictures --out " + Q(out), dir);
  ASSERT_EQ(study.ExitCode, 0) << study.Err;
  const std::string scene = out + "/participant1/scene.mrml";
  const std::string baseline = dir.File("baseline.json");
  RunResult first = Lapnav("run " + Q(scene) + " --json --out " + Q(baseline), dir);
  ASSERT_EQ(first.ExitCode, 0) << first.Err << first.Out;
  nlohmann::json m = nlohmann::json::parse(first.Out)["metrics"];
  EXPECT_EQ(m["step"], "complete");
  EXPECT_EQ(m["recomputedUpTo"], "secondaryRegistration");
  ASSERT_EQ(m["tre"]["secondary"].size(), 8u);
  // The re-run reproduces what the study measured before saving.
  std::vector<std::vector<double>> rows = ReadCsv(out + "/study.csv");
  double mean = 0.0;
  for (double v : m["tre"]["secondary"])
  {
    mean += v / 8.0;
  }
  EXPECT_NEAR(mean, rows[0][4], 1e-6);
  EXPECT_NEAR(m["primaryRms"].get<double>(), rows[0][7], 1e-6);

  RunResult same = Lapnav("run " + Q(scene) + " --baseline " + Q(baseline), dir);
  EXPECT_EQ(same.ExitCode, 0) << same.Err << same.Out;
  EXPECT_NE(same.Out.find("Every metric matches the baseline"), std::string::npos) << same.Out;

  nlohmann::json drifted = nlohmann::json::parse(mrmltest::ReadFile(baseline));
  drifted["metrics"]["primaryRms"] = drifted["metrics"]["primaryRms"].get<double>() + 0.01;
  mrmltest::WriteFile(dir.File("drifted.json"), drifted.dump());
  RunResult drift = Lapnav("run " + Q(scene) + " --baseline " + Q(dir.File("drifted.json")), dir);
  EXPECT_EQ(drift.ExitCode, 1);
  EXPECT_NE(drift.Out.find("DRIFT primaryRms"), std::string::npos) << drift.Out;
  EXPECT_NE(drift.Err.find("drifted past their tolerance"), std::string::npos) << drift.Err;

  // Only the initial alignment, from its landmarks.
  RunResult ia = Lapnav("run " + Q(scene) + " --step landmarkAcquisition --json", dir);
  ASSERT_EQ(ia.ExitCode, 0) << ia.Err;
  EXPECT_EQ(nlohmann::json::parse(ia.Out)["metrics"]["recomputedUpTo"], "landmarkAcquisition");

  RunResult badStep = Lapnav("run " + Q(scene) + " --step resection", dir);
  EXPECT_EQ(badStep.ExitCode, 2);
  EXPECT_NE(badStep.Err.find("unknown --step 'resection'"), std::string::npos) << badStep.Err;
  mrmltest::WriteFile(dir.File("empty.mrml"), "<MRML version=\"Slicer4.4.0\">\n</MRML>\n");
  RunResult none = Lapnav("run " + Q(dir.File("empty.mrml")), dir);
  EXPECT_EQ(none.ExitCode, 1);
  EXPECT_NE(none.Err.find("holds no registration workflow"), std::string::npos) << none.Err;
}

namespace
{
// True when something accepts TCP connections on 127.0.0.1:port.
bool Listening(int port)
{
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &address.sin_addr);
  const bool connected = ::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0;
  ::close(fd);
  return connected;
}
} // namespace

TEST(Demo, OpenIGTLinkSessionGivesThePlainDemosTres)
{
  // The same seed through the in-process source and through OpenIGTLink on
  // loopback: TRANSFORM messages carry float32 (~2e-5 mm on these tips), so
  // the TREs agree to 1e-4 mm, not to the last bit.
  LAPNAV_REQUIRE_SHARED_DATA(ct, "totalseg_ct/example_ct.nii.gz");
  mrmltest::TemporaryDirectory dir;
  RunResult plain = Lapnav("demo --json --seed 3 --out " + Q(dir.File("plain")), dir);
  ASSERT_EQ(plain.ExitCode, 0) << plain.Err << plain.Out;
  RunResult wire = Lapnav("demo --json --seed 3 --openigtlink --out " + Q(dir.File("wire")), dir);
  ASSERT_EQ(wire.ExitCode, 0) << wire.Err << wire.Out;
  const nlohmann::json a = nlohmann::json::parse(plain.Out)["session"];
  const nlohmann::json b = nlohmann::json::parse(wire.Out)["session"];
  EXPECT_EQ(a["seed"], 3);
  EXPECT_EQ(a["transport"]["kind"], "inProcess");
  ASSERT_EQ(b["transport"]["kind"], "openigtlink");
  EXPECT_EQ(b["transport"]["host"], "127.0.0.1");
  EXPECT_EQ(b["transport"]["messagesReceived"], b["transport"]["messagesSent"]);
  // Every pose and two pedal events per stroke: more messages than kept surface points.
  EXPECT_GT(b["transport"]["messagesSent"].get<int>(), b["surfacePoints"].get<int>());
  EXPECT_EQ(b["surfacePoints"], a["surfacePoints"]);
  for (const char* registration : { "initialAlignment", "primary", "secondary" })
  {
    SCOPED_TRACE(registration);
    const std::vector<double> ta = a["tre"][registration].get<std::vector<double>>();
    const std::vector<double> tb = b["tre"][registration].get<std::vector<double>>();
    ASSERT_EQ(ta.size(), tb.size());
    ASSERT_FALSE(ta.empty());
    for (size_t i = 0; i < ta.size(); ++i)
    {
      EXPECT_NEAR(tb[i], ta[i], 1e-4) << "target " << i;
    }
  }
  // The demo's server has stopped: nothing listens on its port any more.
  EXPECT_FALSE(Listening(b["transport"]["port"].get<int>()));
  // The text output names the transport.
  RunResult text = Lapnav("demo --seed 3 --openigtlink --out " + Q(dir.File("text")), dir);
  ASSERT_EQ(text.ExitCode, 0) << text.Err;
  EXPECT_NE(text.Out.find("tracker:        OpenIGTLink 127.0.0.1:"), std::string::npos) << text.Out;
  EXPECT_NE(text.Out.find(" messages ("), std::string::npos) << text.Out;
}

TEST(Demo, RefusesABadSeed)
{
  mrmltest::TemporaryDirectory dir;
  for (const char* seed : { "0", "-4" })
  {
    RunResult r = Lapnav(std::string("demo --seed ") + seed + " --out " + Q(dir.File("x")), dir);
    EXPECT_EQ(r.ExitCode, 2) << r.Err;
    EXPECT_NE(r.Err.find("--seed must be a positive integer"), std::string::npos) << r.Err;
  }
}

TEST(SimulateStudy, DeformationAddsTheFfdRefinementRowAndRefusesAnAbsurdPush)
{
  mrmltest::TemporaryDirectory dir;
  RunResult r = Lapnav("simulate-study --phantom ellipsoid --participants 2 --seed 2 --deformation 8 --no-pictures --out " +
      Q(dir.File("study")), dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err << r.Out;
  EXPECT_NE(r.Out.find("TRE SR + FFD (8.0 mm push) (mm)"), std::string::npos) << r.Out;
  for (const char* bad : { "40", "-1" })
  {
    RunResult b = Lapnav(std::string("simulate-study --phantom ellipsoid --deformation ") + bad, dir);
    EXPECT_EQ(b.ExitCode, 2) << b.Err;
    EXPECT_NE(b.Err.find("--deformation must be in [0, 30] mm"), std::string::npos) << b.Err;
  }
}
