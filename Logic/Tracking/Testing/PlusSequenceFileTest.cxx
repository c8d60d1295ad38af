#include "PlusSequenceFile.h"
#include "TrackingTestUtilities.h"

#include <Eigen/Dense>

#include <gtest/gtest.h>

#include <cmath>

using namespace lapnav::tracking;

namespace
{
const char* const RealRecording = "plus_tracked_stylus_landmarks/EightLandmarkPointsTrackedForPhantomRegistration.igs.mha";

/// A two-frame MetaImage sequence; `frame1Stylus` replaces frame 1's stylus matrix line.
std::string SmallSequence(const std::string& dimSize = "0 0 2",
  const std::string& frame1Stylus = "1 0 0 10 0 1 0 20 0 0 1 30 0 0 0 1", const bool withTimestamp1 = true)
{
  std::string text = "ObjectType = Image\nNDims = 3\nDimSize = " + dimSize + "\n";
  text += "Seq_Frame0000_StylusToTrackerTransform = 0 -1 0 1 1 0 0 2 0 0 1 3 0 0 0 1\n";
  text += "Seq_Frame0000_StylusToTrackerTransformStatus = OK\n";
  text += "Seq_Frame0000_Timestamp = 1.5\n";
  text += "Seq_Frame0001_StylusToTrackerTransform = " + frame1Stylus + "\n";
  text += "Seq_Frame0001_StylusToTrackerTransformStatus = OUT_OF_VIEW\n";
  if (withTimestamp1)
  {
    text += "Seq_Frame0001_Timestamp = 1.75\n";
  }
  text += "ElementDataFile = LOCAL\n";
  return text;
}
std::string WithFrame1Ok(std::string text)
{
  return text.replace(text.find("OUT_OF_VIEW"), 11, "OK");
}
} // namespace

TEST(PlusSequenceFile, ReadsTheRealPlusRecording)
{
  LAPNAV_TRACKING_REQUIRE_DATA(path, RealRecording);
  const PlusSequence sequence = ReadPlusSequence(path);
  ASSERT_EQ(sequence.FrameCount(), 1000u);
  ASSERT_EQ(sequence.Transforms.size(), 2u);
  ASSERT_EQ(sequence.Transforms.count("StylusToTracker"), 1u);
  ASSERT_EQ(sequence.Transforms.count("ReferenceToTracker"), 1u);
  // First and last timestamps and one matrix element as printed in the file.
  EXPECT_DOUBLE_EQ(sequence.Timestamps.front(), 280.4611428572264);
  EXPECT_DOUBLE_EQ(sequence.Timestamps.back(), 347.0668714287492);
  EXPECT_DOUBLE_EQ(sequence.Transforms.at("ReferenceToTracker")[0].Matrix(0, 3), 359.30830078125);
  EXPECT_DOUBLE_EQ(sequence.Transforms.at("StylusToTracker")[999].Matrix(2, 3), -33.7095703125);
  EXPECT_EQ(sequence.Header.at("DimSize"), "0 0 1000");
  EXPECT_EQ(sequence.FrameFields.at("ImageStatus")[5], "INVALID");
  for (std::size_t i = 1; i < sequence.FrameCount(); ++i)
  {
    ASSERT_GT(sequence.Timestamps[i], sequence.Timestamps[i - 1]) << "frame " << i;
  }
  for (const auto& transform : sequence.Transforms)
  {
    ASSERT_EQ(transform.second.size(), 1000u);
    for (const ToolPose& pose : transform.second)
    {
      ASSERT_EQ(pose.Name, transform.first);
      if (!pose.Valid)
      {
        continue;
      }
      const Eigen::Matrix3d r = pose.Matrix.topLeftCorner<3, 3>();
      // Rigid to the tracker's own rounding (|R^T R - I| reaches 4e-4 in this file).
      ASSERT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-3);
      ASSERT_NEAR(r.determinant(), 1.0, 2e-3);
    }
  }
}

TEST(PlusSequenceFile, RoundTripIsExactAndUsesPlusFieldNames)
{
  LAPNAV_TRACKING_REQUIRE_DATA(path, RealRecording);
  trackingtest::TemporaryDirectory dir;
  const PlusSequence original = ReadPlusSequence(path);
  const std::string copy = dir.File("copy.igs.mha");
  WritePlusSequence(original, copy);
  const PlusSequence back = ReadPlusSequence(copy);
  ASSERT_EQ(back.FrameCount(), original.FrameCount());
  EXPECT_EQ(back.Timestamps, original.Timestamps);
  EXPECT_EQ(back.FrameFields, original.FrameFields);
  ASSERT_EQ(back.Transforms.size(), original.Transforms.size());
  for (const auto& transform : original.Transforms)
  {
    const auto& other = back.Transforms.at(transform.first);
    for (std::size_t i = 0; i < transform.second.size(); ++i)
    {
      ASSERT_EQ(other[i].Matrix, transform.second[i].Matrix) << transform.first << " frame " << i;
      ASSERT_EQ(other[i].Valid, transform.second[i].Valid);
      ASSERT_EQ(other[i].Timestamp, transform.second[i].Timestamp);
    }
  }
  const std::string text = trackingtest::ReadText(copy);
  EXPECT_NE(text.find("\nSeq_Frame0000_StylusToTrackerTransform = "), std::string::npos);
  EXPECT_NE(text.find("\nSeq_Frame0999_ReferenceToTrackerTransformStatus = OK\n"), std::string::npos);
  EXPECT_NE(text.find("\nSeq_Frame0000_Timestamp = 280.4611428572264\n"), std::string::npos);
  EXPECT_NE(text.find("DimSize = 0 0 1000\n"), std::string::npos);
  EXPECT_EQ(text.substr(text.size() - 24), "ElementDataFile = LOCAL\n");
}

TEST(PlusSequenceFile, StatusAndMissingFieldsGiveValidity)
{
  trackingtest::TemporaryDirectory dir;
  std::string text = SmallSequence();
  // Frame 1 also has a reference without a status line (PLUS: always seen),
  // frame 0 has none (not seen).
  text.insert(text.find("Seq_Frame0001_Timestamp"), "Seq_Frame0001_ReferenceToTrackerTransform = 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n");
  trackingtest::WriteText(dir.File("a.igs.mha"), text);
  const PlusSequence sequence = ReadPlusSequence(dir.File("a.igs.mha"));
  ASSERT_EQ(sequence.FrameCount(), 2u);
  const auto& stylus = sequence.Transforms.at("StylusToTracker");
  EXPECT_TRUE(stylus[0].Valid);
  EXPECT_FALSE(stylus[1].Valid);
  EXPECT_EQ(stylus[0].Matrix(0, 1), -1.0);
  EXPECT_EQ(stylus[1].Matrix(2, 3), 30.0);
  EXPECT_EQ(stylus[1].Timestamp, 1.75);
  const auto& reference = sequence.Transforms.at("ReferenceToTracker");
  EXPECT_FALSE(reference[0].Valid);
  EXPECT_TRUE(reference[1].Valid);
}

TEST(PlusSequenceFile, ReadsNrrdHeaders)
{
  trackingtest::TemporaryDirectory dir;
  const std::string text = "NRRD0004\n# PLUS tracking-only\ntype: unsigned char\ndimension: 3\nsizes: 0 0 2\n"
                           "kinds: domain domain list\nencoding: raw\n"
                           "Seq_Frame0000_ProbeToTrackerTransform:=1 0 0 5 0 1 0 6 0 0 1 7 0 0 0 1\n"
                           "Seq_Frame0000_ProbeToTrackerTransformStatus:=OK\n"
                           "Seq_Frame0000_Timestamp:=0.25\n"
                           "Seq_Frame0001_ProbeToTrackerTransform:=1 0 0 8 0 1 0 9 0 0 1 10 0 0 0 1\n"
                           "Seq_Frame0001_ProbeToTrackerTransformStatus:=INVALID\n"
                           "Seq_Frame0001_Timestamp:=0.5\n\n";
  trackingtest::WriteText(dir.File("a.igs.nrrd"), text);
  const PlusSequence sequence = ReadPlusSequence(dir.File("a.igs.nrrd"));
  ASSERT_EQ(sequence.FrameCount(), 2u);
  EXPECT_EQ(sequence.Timestamps[1], 0.5);
  const auto& probe = sequence.Transforms.at("ProbeToTracker");
  EXPECT_EQ(probe[0].Matrix(1, 3), 6.0);
  EXPECT_TRUE(probe[0].Valid);
  EXPECT_FALSE(probe[1].Valid);
}

struct BadFileCase
{
  const char* Name;
  std::string Content;
  const char* Phrase;
};

class PlusSequenceFileBad : public ::testing::TestWithParam<BadFileCase>
{
};

TEST_P(PlusSequenceFileBad, IsRefusedWithAClearMessage)
{
  trackingtest::TemporaryDirectory dir;
  const std::string path = dir.File("bad.igs.mha");
  trackingtest::WriteText(path, GetParam().Content);
  EXPECT_THROW_WITH(ReadPlusSequence(path), std::runtime_error, GetParam().Phrase);
}

INSTANTIATE_TEST_SUITE_P(Table, PlusSequenceFileBad,
  ::testing::Values(BadFileCase{ "Empty", "", "empty" },
    BadFileCase{ "NotPlus", "hello world\nthis is text\n", "not a MetaImage header line" },
    BadFileCase{ "NoFrames", "Foo = 1\nBar = 2\n", "not a PLUS sequence file" },
    BadFileCase{ "Truncated", SmallSequence().substr(0, SmallSequence().find("Seq_Frame0001_Timestamp")),
      "no ElementDataFile" },
    BadFileCase{ "FifteenNumbers", SmallSequence("0 0 2", "1 0 0 10 0 1 0 20 0 0 1 30 0 0 0"), "has 15 numbers" },
    BadFileCase{ "NaN", SmallSequence("0 0 2", "1 0 0 nan 0 1 0 20 0 0 1 30 0 0 0 1"), "not a finite number" },
    BadFileCase{ "Word", SmallSequence("0 0 2", "1 0 0 x 0 1 0 20 0 0 1 30 0 0 0 1"), "element 3" },
    BadFileCase{ "IndexOutOfDimSize", SmallSequence("0 0 1"), "out of DimSize" },
    BadFileCase{ "MissingFrame", SmallSequence("0 0 3"), "frame 2 of 3" },
    BadFileCase{ "MissingTimestamp", SmallSequence("0 0 2", "1 0 0 10 0 1 0 20 0 0 1 30 0 0 0 1", false),
      "frame 1 has no Timestamp" },
    BadFileCase{ "NotRigid", WithFrame1Ok(SmallSequence("0 0 2", "2 0 0 10 0 1 0 20 0 0 1 30 0 0 0 1")),
      "not a rigid transform" },
    BadFileCase{ "Reflection", WithFrame1Ok(SmallSequence("0 0 2", "-1 0 0 10 0 1 0 20 0 0 1 30 0 0 0 1")),
      "not a rigid transform" },
    BadFileCase{ "TooManyFrames", SmallSequence("0 0 100000000000"), "more than the limit" },
    BadFileCase{ "NoDimSize", "ObjectType = Image\nSeq_Frame0000_Timestamp = 1\nElementDataFile = LOCAL\n",
      "no DimSize" },
    BadFileCase{ "BadFrameFieldName", "ObjectType = Image\nDimSize = 0 0 1\nSeq_FrameX_Timestamp = 1\n",
      "malformed frame field name" },
    BadFileCase{ "BinaryWithoutHeaderEnd", "ObjectType = Image\n" + std::string(70000, 'x'), "longer than" },
    BadFileCase{ "NrrdWithoutEnd", "NRRD0004\nsizes: 0 0 1\nSeq_Frame0000_Timestamp:=1\n", "does not end" }),
  [](const ::testing::TestParamInfo<BadFileCase>& info) { return std::string(info.param.Name); });

TEST(PlusSequenceFile, MissingFileIsNamed)
{
  EXPECT_THROW_WITH(ReadPlusSequence("/nonexistent/x.igs.mha"), std::runtime_error, "/nonexistent/x.igs.mha: cannot open");
}

TEST(PlusSequenceFile, WriterRefusesInconsistentSequences)
{
  trackingtest::TemporaryDirectory dir;
  PlusSequence sequence;
  sequence.Timestamps = { 0.0, 1.0 };
  sequence.Transforms["StylusToTracker"].resize(1);
  EXPECT_THROW_WITH(WritePlusSequence(sequence, dir.File("a.igs.mha")), std::invalid_argument, "has 1 poses");
  sequence.Transforms["StylusToTracker"].resize(2);
  sequence.Timestamps[1] = std::nan("");
  EXPECT_THROW_WITH(WritePlusSequence(sequence, dir.File("a.igs.mha")), std::invalid_argument, "frame 1 is not finite");
  sequence.Timestamps[1] = 1.0;
  EXPECT_THROW_WITH(WritePlusSequence(sequence, dir.File("a.igs.nrrd")), std::invalid_argument, ".igs.nrrd is not supported");
  sequence.Transforms["Bad Name"].resize(2);
  EXPECT_THROW_WITH(WritePlusSequence(sequence, dir.File("a.igs.mha")), std::invalid_argument, "'Bad Name'");
  EXPECT_FALSE(std::filesystem::exists(dir.File("a.igs.mha")));
}

TEST(PlusSequenceFile, EmptySequenceRoundTrips)
{
  trackingtest::TemporaryDirectory dir;
  PlusSequence empty;
  WritePlusSequence(empty, dir.File("e.igs.mha"));
  EXPECT_EQ(ReadPlusSequence(dir.File("e.igs.mha")).FrameCount(), 0u);
}
