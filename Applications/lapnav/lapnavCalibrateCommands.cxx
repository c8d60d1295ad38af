// `lapnav calibrate pivot|camera|stereo|handeye`: the calibrations of the
// navigation hardware (tracked pointer, laparoscope cameras, scope marker)
// through LapNavCalibration, writing the files SciKit-Surgery and NifTK read
// (calib.intrinsics.txt, calib.distortion.txt, calib.l2r.4x4, calib.extrinsics.N.txt)
// and OpenCV YAML.
#include "lapnavCLI.h"

#include "CameraCalibration.h"
#include "CameraModel.h"
#include "HandEyeCalibration.h"
#include "PivotCalibration.h"

#if __has_include("PlusSequenceFile.h") && __has_include("PivotLandmarks.h")
#include "PivotLandmarks.h"
#include "PlusSequenceFile.h"
#define LAPNAV_CALIBRATE_WITH_TRACKING 1
#endif

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <glob.h>
#include <iomanip>
#include <sstream>

namespace fs = std::filesystem;
namespace cal = lapnav::calibration;

namespace lapnav
{
namespace cli
{
namespace
{

std::string VectorText(const Eigen::Vector3d& v, int digits = 3)
{
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << std::setw(10) << v.x() << " " << std::setw(10) << v.y() << " "
    << std::setw(10) << v.z();
  return s.str();
}

nlohmann::json VectorJson(const Eigen::Vector3d& v)
{
  return { v.x(), v.y(), v.z() };
}

nlohmann::json MatrixJson(const Eigen::MatrixXd& m)
{
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r)
  {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c)
    {
      row.push_back(m(r, c));
    }
    rows.push_back(row);
  }
  return rows;
}

void MatrixLines(const Output& out, const std::string& title, const Eigen::Matrix4d& m)
{
  out.Line(title);
  for (int r = 0; r < 4; ++r)
  {
    std::ostringstream line;
    line << " ";
    for (int c = 0; c < 4; ++c)
    {
      line << " " << std::setw(12) << Fixed(m(r, c), 6);
    }
    out.Line(line.str());
  }
}

// Names compare with their digit runs as numbers, so view 10 follows view 9.
bool NaturalLess(const std::string& a, const std::string& b)
{
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size())
  {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j])))
    {
      std::size_t ei = i, ej = j;
      while (ei < a.size() && std::isdigit(static_cast<unsigned char>(a[ei])))
      {
        ++ei;
      }
      while (ej < b.size() && std::isdigit(static_cast<unsigned char>(b[ej])))
      {
        ++ej;
      }
      const std::string na = a.substr(i, ei - i), nb = b.substr(j, ej - j);
      const std::string ta = na.substr(std::min(na.find_first_not_of('0'), na.size()));
      const std::string tb = nb.substr(std::min(nb.find_first_not_of('0'), nb.size()));
      if (ta.size() != tb.size())
      {
        return ta.size() < tb.size();
      }
      if (ta != tb)
      {
        return ta < tb;
      }
      i = ei;
      j = ej;
      continue;
    }
    if (a[i] != b[j])
    {
      return a[i] < b[j];
    }
    ++i;
    ++j;
  }
  return a.size() - i < b.size() - j;
}

std::string Lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool EndsWith(const std::string& s, const std::string& suffix)
{
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Files of a folder whose names end with one of `suffixes`, or the matches of
// a shell pattern ('DIR/left*.jpg'), in natural order.
std::vector<std::string> ExpandFiles(const std::string& folderOrPattern, const std::vector<std::string>& suffixes,
  const std::string& what)
{
  std::vector<std::string> files;
  std::error_code error;
  if (fs::is_directory(folderOrPattern, error))
  {
    for (const auto& entry : fs::directory_iterator(folderOrPattern, error))
    {
      const std::string name = entry.path().filename().string();
      if (!entry.is_regular_file() || name.empty() || name[0] == '.')
      {
        continue;
      }
      for (const std::string& s : suffixes)
      {
        if (EndsWith(Lower(name), s))
        {
          files.push_back(entry.path().string());
          break;
        }
      }
    }
  }
  else
  {
    glob_t matches;
    if (::glob(folderOrPattern.c_str(), 0, nullptr, &matches) == 0)
    {
      for (std::size_t i = 0; i < matches.gl_pathc; ++i)
      {
        if (fs::is_regular_file(matches.gl_pathv[i], error))
        {
          files.emplace_back(matches.gl_pathv[i]);
        }
      }
    }
    globfree(&matches);
  }
  if (files.empty())
  {
    throw Failure("no " + what + " found at '" + folderOrPattern + "'");
  }
  std::sort(files.begin(), files.end(), NaturalLess);
  return files;
}

const std::vector<std::string> ImageSuffixes = { ".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff" };
const std::vector<std::string> MatrixSuffixes = { ".txt", ".4x4" };

std::vector<Eigen::Matrix4d> ReadPoseFolder(const std::string& folder, std::vector<std::string>* names = nullptr)
{
  std::vector<Eigen::Matrix4d> poses;
  for (const std::string& f : ExpandFiles(folder, MatrixSuffixes, "4x4 pose files (.txt, .4x4)"))
  {
    try
    {
      poses.push_back(cal::ReadRigidTransform(f));
    }
    catch (const std::exception& e)
    {
      throw Failure(e.what());
    }
    if (names)
    {
      names->push_back(f);
    }
  }
  return poses;
}

bool IsSequenceFile(const std::string& path)
{
  const std::string p = Lower(path);
  return EndsWith(p, ".mha") || EndsWith(p, ".mhd") || EndsWith(p, ".nrrd") || EndsWith(p, ".seq.mha");
}

// "StylusToReference" from a sequence: the transform itself, or composed from
// StylusToTracker and ReferenceToTracker (the frame PLUS records in).
std::vector<Eigen::Matrix4d> ReadSequencePoses(const std::string& path, const std::string& tool, Output& out)
{
#ifdef LAPNAV_CALIBRATE_WITH_TRACKING
  namespace trk = lapnav::tracking;
  trk::PlusSequence sequence;
  try
  {
    sequence = trk::ReadPlusSequence(path);
  }
  catch (const std::exception& e)
  {
    throw Failure(e.what());
  }
  std::vector<trk::ToolPose> poses;
  const auto direct = sequence.Transforms.find(tool);
  if (direct != sequence.Transforms.end())
  {
    poses = direct->second;
  }
  else
  {
    const std::size_t to = tool.find("To");
    const std::string from = to == std::string::npos ? tool : tool.substr(0, to);
    const std::string reference = to == std::string::npos ? std::string() : tool.substr(to + 2);
    const auto a = sequence.Transforms.find(from + "ToTracker");
    const auto b = sequence.Transforms.find(reference + "ToTracker");
    if (to == std::string::npos || a == sequence.Transforms.end() || b == sequence.Transforms.end())
    {
      std::string names;
      for (const auto& [name, ignored] : sequence.Transforms)
      {
        names += (names.empty() ? "" : ", ") + name;
      }
      throw Failure("'" + path + "' has no transform " + tool + " (nor " + from + "ToTracker and " + reference +
        "ToTracker to compose it); it has: " + names);
    }
    poses = trk::RelativePoses(a->second, b->second, tool);
    out.Line(tool + " = inverse(" + reference + "ToTracker) * " + from + "ToTracker");
  }
  std::vector<Eigen::Matrix4d> valid;
  for (const trk::ToolPose& p : poses)
  {
    if (p.Valid)
    {
      valid.push_back(p.Matrix);
    }
  }
  out.Document()["framesInFile"] = sequence.FrameCount();
  out.Line("Read " + std::to_string(sequence.FrameCount()) + " frames, " + std::to_string(valid.size()) +
    " with a valid " + tool + " pose");
  return valid;
#else
  (void)tool;
  (void)out;
  throw Failure("'" + path + "': reading PLUS sequence files needs the tracking library (LapNavTracking), "
                "which this build does not have; give a folder of 4x4 text files instead");
#endif
}

int CalibratePivotCommand(const std::vector<std::string>& argv)
{
  Arguments args(argv, { "poses", "tool", "method", "threshold", "min-rotation", "pivots", "plus-config", "out" },
    { "json" });
  if (!args.Positionals().empty())
  {
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  }
  const std::string input = args.Required("poses");
  const std::string tool = args.Get("tool", "StylusToReference");
  cal::PivotOptions options;
  try
  {
    options.Method = cal::PivotMethodFromString(args.Get("method", "lsq"));
  }
  catch (const std::invalid_argument& e)
  {
    throw UsageError(e.what());
  }
  options.RansacInlierThreshold = args.GetDouble("threshold", options.RansacInlierThreshold);
  options.MinimumRotationDegrees = args.GetDouble("min-rotation", options.MinimumRotationDegrees);
  const int pivots = args.GetInt("pivots", 1);
  if (options.RansacInlierThreshold <= 0.0 || options.MinimumRotationDegrees < 0.0 || pivots < 1 || pivots > 1000)
  {
    throw UsageError("--threshold must be > 0 mm, --min-rotation >= 0 degrees and --pivots 1 to 1000");
  }
  if (pivots > 1 && options.Method != cal::PivotMethod::Ransac)
  {
    throw UsageError("--pivots above 1 finds the divots by RANSAC: add --method ransac");
  }
  Output out(args.Flag("json"));
  auto& doc = out.Document();
  std::error_code error;
  if (!fs::exists(input, error))
  {
    throw Failure("cannot read '" + input + "': file does not exist");
  }
  const std::vector<Eigen::Matrix4d> poses =
    fs::is_directory(input, error) ? ReadPoseFolder(input) : IsSequenceFile(input) ? ReadSequencePoses(input, tool, out)
                                                                                   : throw Failure("'" + input +
                                                                                       "' is neither a folder of 4x4 text files nor a PLUS sequence file (.igs.mha, .mha, .nrrd)");
  doc["input"] = input;
  doc["tool"] = tool;
  doc["method"] = cal::PivotMethodToString(options.Method);
  doc["poses"] = poses.size();
  if (options.Method == cal::PivotMethod::Ransac)
  {
    doc["inlierThresholdMm"] = options.RansacInlierThreshold;
  }

  Eigen::Vector3d tip;
  if (pivots == 1)
  {
    const cal::PivotResult r = cal::CalibratePivot(poses, options);
    tip = r.TipOffset;
    doc["tipOffset"] = VectorJson(r.TipOffset);
    doc["pivotPoint"] = VectorJson(r.PivotPoint);
    doc["rmsDistance3D"] = r.RmsDistance;
    doc["rmsPerCoordinate"] = r.RmsPerCoordinate;
    doc["maximumDistance3D"] = r.MaximumDistance;
    doc["rotationRangeDegrees"] = r.RotationRangeDegrees;
    doc["posesUsed"] = r.InlierCount;
    doc["conditionNumber"] = r.ConditionNumber;
    out.Line("Pivot calibration (" + cal::PivotMethodToString(options.Method) + ") of " + tool + ": " +
      std::to_string(r.InlierCount) + " of " + std::to_string(poses.size()) + " poses used" +
      (options.Method == cal::PivotMethod::Ransac ? " (inlier threshold " + Fixed(options.RansacInlierThreshold, 2) + " mm)"
                                                  : std::string()));
    out.Line("Tip offset (tool frame, mm):       " + VectorText(r.TipOffset));
    out.Line("Pivot point (reference frame, mm): " + VectorText(r.PivotPoint));
    out.Line("RMS 3D tip distance " + Fixed(r.RmsDistance, 3) + " mm, RMS per coordinate " + Fixed(r.RmsPerCoordinate, 3) +
      " mm, maximum " + Fixed(r.MaximumDistance, 3) + " mm");
    out.Line("Rotation range " + Fixed(r.RotationRangeDegrees, 1) + " degrees, condition number " +
      Fixed(r.ConditionNumber, 1));
    // A pointer pivoting in one divot scatters by a millimetre or so; tens of
    // millimetres mean the poses do not share one pivot.
    if (r.RmsDistance > 5.0)
    {
      const std::string warning = "RMS 3D tip distance " + Fixed(r.RmsDistance, 1) +
        " mm: these poses do not share one pivot; a recording of several divots needs --method ransac --pivots N";
      doc["warning"] = warning;
      out.Line("Warning: " + warning);
    }
  }
  else
  {
    const cal::MultiplePivotResult r = cal::CalibrateMultiplePivots(poses, pivots, options);
    tip = r.TipOffset;
    doc["tipOffset"] = VectorJson(r.TipOffset);
    doc["rmsDistance3D"] = r.RmsDistance;
    doc["rmsPerCoordinate"] = r.RmsPerCoordinate;
    doc["rotationRangeDegrees"] = r.RotationRangeDegrees;
    doc["pivotPoints"] = nlohmann::json::array();
    std::size_t used = 0;
    for (std::size_t n : r.PosesPerPivot)
    {
      used += n;
    }
    doc["posesUsed"] = used;
    out.Line("Pivot calibration (ransac, " + std::to_string(pivots) + " pivots) of " + tool + ": " +
      std::to_string(used) + " of " + std::to_string(poses.size()) + " poses assigned (inlier threshold " +
      Fixed(options.RansacInlierThreshold, 2) + " mm)");
    out.Line("Tip offset (tool frame, mm): " + VectorText(r.TipOffset));
    out.Line("RMS 3D tip distance " + Fixed(r.RmsDistance, 3) + " mm, RMS per coordinate " + Fixed(r.RmsPerCoordinate, 3) +
      " mm, rotation range " + Fixed(r.RotationRangeDegrees, 1) + " degrees");
    // In time order of first contact, as the landmarks were touched.
    std::vector<std::size_t> order(r.PivotPoints.size());
    std::vector<std::size_t> first(r.PivotPoints.size(), poses.size());
    for (std::size_t i = 0; i < poses.size(); ++i)
    {
      if (r.Assignment[i] >= 0)
      {
        first[static_cast<std::size_t>(r.Assignment[i])] = std::min(first[static_cast<std::size_t>(r.Assignment[i])], i);
      }
    }
    for (std::size_t k = 0; k < order.size(); ++k)
    {
      order[k] = k;
    }
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return first[a] < first[b]; });
    out.Line("  pivot  first pose  poses  rotation (deg)  RMS 3D (mm)  position (reference frame, mm)");
    for (std::size_t rank = 0; rank < order.size(); ++rank)
    {
      const std::size_t k = order[rank];
      std::ostringstream line;
      line << "  " << std::setw(5) << rank + 1 << "  " << std::setw(10) << first[k] << "  " << std::setw(5)
           << r.PosesPerPivot[k] << "  " << std::setw(14) << Fixed(r.RotationRangePerPivot[k], 1) << "  " << std::setw(11)
           << Fixed(r.RmsDistancePerPivot[k], 3) << "  " << VectorText(r.PivotPoints[k]);
      out.Line(line.str());
      doc["pivotPoints"].push_back({ { "position", VectorJson(r.PivotPoints[k]) }, { "firstPose", first[k] },
        { "poses", r.PosesPerPivot[k] }, { "rotationRangeDegrees", r.RotationRangePerPivot[k] },
        { "rmsDistance3D", r.RmsDistancePerPivot[k] } });
    }
  }
  if (args.Has("plus-config"))
  {
#ifdef LAPNAV_CALIBRATE_WITH_TRACKING
    const std::string config = args.Get("plus-config");
    const std::size_t to = tool.find("To");
    const std::string from = to == std::string::npos ? tool : tool.substr(0, to);
    Eigen::Matrix4d stored;
    try
    {
      stored = lapnav::tracking::ReadPlusCoordinateDefinition(config, from + "Tip", from);
    }
    catch (const std::exception& e)
    {
      throw Failure(e.what());
    }
    const Eigen::Vector3d storedTip = stored.topRightCorner<3, 1>();
    doc["storedTipOffset"] = VectorJson(storedTip);
    doc["tipOffsetDifference"] = (tip - storedTip).norm();
    out.Line("PLUS configuration " + from + "TipTo" + from + ":   " + VectorText(storedTip) + "  (difference " +
      Fixed((tip - storedTip).norm(), 3) + " mm)");
#else
    throw Failure("--plus-config needs the tracking library (LapNavTracking), which this build does not have");
#endif
  }
  if (args.Has("out"))
  {
    Eigen::Matrix4d tipToTool = Eigen::Matrix4d::Identity();
    tipToTool.topRightCorner<3, 1>() = tip;
    cal::WriteMatrixText(tipToTool, args.Get("out"));
    doc["output"] = args.Get("out");
    out.Line("Wrote " + args.Get("out") + " (tip to tool, 4x4)");
  }
  out.Finish();
  return ExitSuccess;
}

// ---- camera and stereo -------------------------------------------------------

const std::set<std::string> BoardOptions = { "board", "corners", "square", "marker", "dictionary", "distortion",
  "subpix-window" };

cal::BoardSpec BoardFromArguments(const Arguments& args)
{
  cal::BoardSpec board;
  try
  {
    board.Type = cal::BoardTypeFromString(args.Get("board", "chessboard"));
    cal::ParseBoardSize(args.Required("corners"), board.Columns, board.Rows);
    board.SquareSize = args.GetDouble("square", 1.0);
    board.MarkerSize = args.GetDouble("marker", 0.75 * board.SquareSize);
    board.Dictionary = args.Get("dictionary", board.Dictionary);
    board.Validate();
  }
  catch (const std::invalid_argument& e)
  {
    throw UsageError(e.what());
  }
  return board;
}

cal::DetectionOptions DetectionFromArguments(const Arguments& args)
{
  cal::DetectionOptions options;
  const std::string w = args.Get("subpix-window", "11");
  options.SubpixelWindow = w == "auto" ? 0 : args.GetInt("subpix-window", 11);
  if (options.SubpixelWindow < 1 && w != "auto")
  {
    throw UsageError("--subpix-window expects a half-size in pixels (1 to 50) or auto");
  }
  return options;
}

cal::CameraCalibrationOptions MonoFromArguments(const Arguments& args)
{
  cal::CameraCalibrationOptions options;
  options.DistortionCoefficients = args.GetInt("distortion", 5);
  if (options.DistortionCoefficients != 4 && options.DistortionCoefficients != 5 && options.DistortionCoefficients != 8)
  {
    throw UsageError("--distortion expects 4, 5 or 8 coefficients");
  }
  return options;
}

struct Detected
{
  std::vector<cal::BoardView> Views;
  std::vector<std::string> Missing;
  int Width = 0;
  int Height = 0;
};

Detected DetectAll(const std::vector<std::string>& images, const cal::BoardSpec& board,
  const cal::DetectionOptions& options, Progress& progress, double from, double to)
{
  Detected d;
  for (std::size_t i = 0; i < images.size(); ++i)
  {
    progress.Update(from + (to - from) * static_cast<double>(i) / static_cast<double>(images.size()), "corners");
    cal::DetectionResult r;
    try
    {
      r = cal::DetectBoard(images[i], board, options);
    }
    catch (const std::exception& e)
    {
      throw Failure(e.what());
    }
    if (d.Width == 0)
    {
      d.Width = r.Width;
      d.Height = r.Height;
    }
    else if (r.Width != d.Width || r.Height != d.Height)
    {
      throw Failure("'" + images[i] + "' is " + std::to_string(r.Width) + "x" + std::to_string(r.Height) +
        ", the first image " + std::to_string(d.Width) + "x" + std::to_string(d.Height) + ": one camera, one size");
    }
    if (r.Found)
    {
      d.Views.push_back(r.View);
    }
    else
    {
      d.Missing.push_back(images[i]);
    }
  }
  return d;
}

std::string BoardText(const cal::BoardSpec& b)
{
  return (b.Type == cal::BoardType::Chessboard ? "chessboard " : "ChArUco ") + std::to_string(b.Columns) + "x" +
    std::to_string(b.Rows) + (b.Type == cal::BoardType::Chessboard ? " inner corners, " : " squares, ") +
    Fixed(b.SquareSize, 2) + " mm squares";
}

void CameraLines(const Output& out, const std::string& title, const cal::CameraModel& c)
{
  std::ostringstream d;
  for (double v : c.Distortion)
  {
    d << " " << std::setprecision(6) << v;
  }
  out.Line(title + "fx " + Fixed(c.Intrinsics(0, 0), 3) + "  fy " + Fixed(c.Intrinsics(1, 1), 3) + "  cx " +
    Fixed(c.Intrinsics(0, 2), 3) + "  cy " + Fixed(c.Intrinsics(1, 2), 3) + " px; distortion" + d.str());
}

nlohmann::json CameraJson(const cal::CameraModel& c)
{
  return { { "intrinsics", MatrixJson(c.Intrinsics) }, { "distortion", c.Distortion }, { "width", c.Width },
    { "height", c.Height } };
}

// Percent differences of fx fy cx cy against a stored calibration.
void CompareLines(Output& out, const std::string& key, const cal::CameraModel& ours, const std::string& referencePath)
{
  cal::CameraModel reference;
  try
  {
    reference = cal::ReadCameraModel(referencePath);
  }
  catch (const std::exception& e)
  {
    throw Failure(e.what());
  }
  const char* names[] = { "fx", "fy", "cx", "cy" };
  const int rows[] = { 0, 1, 0, 1 }, cols[] = { 0, 1, 2, 2 };
  nlohmann::json j = { { "file", referencePath } };
  std::ostringstream line;
  line << "Against " << referencePath << ":";
  double worst = 0.0;
  for (int k = 0; k < 4; ++k)
  {
    const double a = ours.Intrinsics(rows[k], cols[k]), b = reference.Intrinsics(rows[k], cols[k]);
    const double percent = 100.0 * std::abs(a - b) / std::abs(b);
    worst = std::max(worst, percent);
    j[std::string(names[k]) + "DifferencePercent"] = percent;
    line << " " << names[k] << " " << Fixed(percent, 2) << " %";
  }
  j["worstDifferencePercent"] = worst;
  out.Document()[key] = j;
  out.Line(line.str());
}

std::vector<cal::BoardView> ReadPointViews(const std::string& folder)
{
  std::vector<cal::BoardView> views;
  for (int i = 0;; ++i)
  {
    const fs::path base(folder);
    const std::string n = std::to_string(i);
    const fs::path object = base / ("calib.object_points." + n + ".txt");
    const fs::path image = base / ("calib.image_points." + n + ".txt");
    if (!fs::exists(object) || !fs::exists(image))
    {
      break;
    }
    try
    {
      const Eigen::MatrixXd o = cal::ReadMatrixText(object.string());
      const Eigen::MatrixXd p = cal::ReadMatrixText(image.string());
      if (o.cols() != 3 || p.cols() != 2 || o.rows() != p.rows())
      {
        throw Failure("view " + n + " of '" + folder + "': object points must be N x 3 and image points N x 2 (got " +
          std::to_string(o.rows()) + "x" + std::to_string(o.cols()) + " and " + std::to_string(p.rows()) + "x" +
          std::to_string(p.cols()) + ")");
      }
      cal::BoardView v;
      v.Name = "view " + n;
      for (Eigen::Index k = 0; k < o.rows(); ++k)
      {
        v.ObjectPoints.emplace_back(o(k, 0), o(k, 1), o(k, 2));
        v.ImagePoints.emplace_back(p(k, 0), p(k, 1));
        v.Ids.push_back(static_cast<int>(k));
      }
      const fs::path ids = base / ("calib.ids." + n + ".txt");
      if (fs::exists(ids))
      {
        const Eigen::MatrixXd d = cal::ReadMatrixText(ids.string());
        if (d.size() == o.rows())
        {
          for (Eigen::Index k = 0; k < d.size(); ++k)
          {
            v.Ids[static_cast<std::size_t>(k)] = static_cast<int>(d.data()[k]);
          }
        }
      }
      views.push_back(v);
    }
    catch (const Failure&)
    {
      throw;
    }
    catch (const std::exception& e)
    {
      throw Failure(e.what());
    }
  }
  if (views.empty())
  {
    throw Failure("'" + folder + "' holds no calib.object_points.0.txt and calib.image_points.0.txt");
  }
  return views;
}

void WriteCameraFiles(Output& out, const cal::CameraCalibrationResult& r, const std::string& folder)
{
  std::error_code error;
  fs::create_directories(folder, error);
  if (!fs::is_directory(folder))
  {
    throw Failure("cannot create the output folder '" + folder + "'");
  }
  const fs::path f(folder);
  cal::WriteCameraModelText(r.Camera, (f / "calib.intrinsics.txt").string(), (f / "calib.distortion.txt").string());
  cal::WriteCameraModel(r.Camera, (f / "calib.yml").string());
  for (std::size_t i = 0; i < r.BoardToCamera.size(); ++i)
  {
    cal::WriteMatrixText(r.BoardToCamera[i], (f / ("calib.extrinsics." + std::to_string(i) + ".txt")).string());
  }
  out.Document()["output"] = folder;
  out.Line("Wrote " + folder + ": calib.intrinsics.txt, calib.distortion.txt, calib.yml, calib.extrinsics.0-" +
    std::to_string(r.BoardToCamera.size() - 1) + ".txt (board to camera)");
}

int CalibrateCameraCommand(const std::vector<std::string>& argv)
{
  std::set<std::string> values = BoardOptions;
  values.insert({ "images", "points", "size", "out", "reference" });
  Arguments args(argv, values, { "json" });
  if (!args.Positionals().empty())
  {
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  }
  if (args.Has("images") == args.Has("points"))
  {
    throw UsageError("give either --images (board images) or --points (a folder of calib.object_points.N.txt files)");
  }
  const std::string outFolder = args.Required("out");
  const cal::CameraCalibrationOptions options = MonoFromArguments(args);
  Output out(args.Flag("json"));
  auto& doc = out.Document();
  std::vector<cal::BoardView> views;
  int width = 0, height = 0;
  if (args.Has("images"))
  {
    const cal::BoardSpec board = BoardFromArguments(args);
    const std::vector<std::string> images = ExpandFiles(args.Get("images"), ImageSuffixes, "images");
    Progress progress("calibrate camera");
    Detected d = DetectAll(images, board, DetectionFromArguments(args), progress, 0.0, 0.8);
    progress.Done();
    out.Line("Board: " + BoardText(board));
    out.Line("Found the board in " + std::to_string(d.Views.size()) + " of " + std::to_string(images.size()) +
      " images (" + std::to_string(d.Width) + "x" + std::to_string(d.Height) + ")");
    for (const std::string& m : d.Missing)
    {
      out.Line("  board not found: " + m);
    }
    doc["images"] = images.size();
    doc["boardNotFound"] = d.Missing;
    if (static_cast<int>(d.Views.size()) < options.MinimumViews)
    {
      throw Failure("board not found in enough images: " + std::to_string(d.Views.size()) + " of " +
        std::to_string(images.size()) + " show the " + BoardText(board) + ", at least " +
        std::to_string(options.MinimumViews) + " are needed");
    }
    views = d.Views;
    width = d.Width;
    height = d.Height;
  }
  else
  {
    views = ReadPointViews(args.Get("points"));
    int w = 0, h = 0;
    try
    {
      cal::ParseBoardSize(args.Required("size"), w, h);
    }
    catch (const std::invalid_argument&)
    {
      throw UsageError("--size expects the image size WIDTHxHEIGHT (e.g. 640x480)");
    }
    width = w;
    height = h;
    out.Line("Read " + std::to_string(views.size()) + " views of stored corners from " + args.Get("points"));
  }
  const cal::CameraCalibrationResult r = cal::CalibrateCamera(views, width, height, options);
  CameraLines(out, "Intrinsics: ", r.Camera);
  out.Line("RMS reprojection error " + Fixed(r.RmsReprojectionError, 4) + " px over " + std::to_string(views.size()) +
    " views");
  out.Line("  view  corners  RMS (px)  name");
  doc["camera"] = CameraJson(r.Camera);
  doc["rmsReprojectionError"] = r.RmsReprojectionError;
  doc["views"] = nlohmann::json::array();
  for (std::size_t i = 0; i < views.size(); ++i)
  {
    std::ostringstream line;
    line << "  " << std::setw(4) << i << "  " << std::setw(7) << views[i].ImagePoints.size() << "  " << std::setw(8)
         << Fixed(r.ViewRmsErrors[i], 4) << "  " << views[i].Name;
    out.Line(line.str());
    doc["views"].push_back({ { "name", views[i].Name }, { "corners", views[i].ImagePoints.size() },
      { "rmsReprojectionError", r.ViewRmsErrors[i] }, { "boardToCamera", MatrixJson(r.BoardToCamera[i]) } });
  }
  if (args.Has("reference"))
  {
    CompareLines(out, "reference", r.Camera, args.Get("reference"));
  }
  WriteCameraFiles(out, r, outFolder);
  out.Finish();
  return ExitSuccess;
}

int CalibrateStereoCommand(const std::vector<std::string>& argv)
{
  std::set<std::string> values = BoardOptions;
  values.insert({ "left", "right", "out", "reference-left", "reference-right", "alpha" });
  Arguments args(argv, values, { "json", "fix-intrinsics", "rectified-images" });
  if (!args.Positionals().empty())
  {
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  }
  const std::string outFolder = args.Required("out");
  const cal::BoardSpec board = BoardFromArguments(args);
  cal::StereoCalibrationOptions options;
  options.Mono = MonoFromArguments(args);
  options.FixIntrinsics = args.Flag("fix-intrinsics");
  const double alpha = args.GetDouble("alpha", -1.0);
  Output out(args.Flag("json"));
  auto& doc = out.Document();
  const std::vector<std::string> leftImages = ExpandFiles(args.Required("left"), ImageSuffixes, "left images");
  const std::vector<std::string> rightImages = ExpandFiles(args.Required("right"), ImageSuffixes, "right images");
  if (leftImages.size() != rightImages.size())
  {
    throw Failure(std::to_string(leftImages.size()) + " left images but " + std::to_string(rightImages.size()) +
      " right images: stereo calibration pairs them one to one, in name order");
  }
  Progress progress("calibrate stereo");
  const cal::DetectionOptions detection = DetectionFromArguments(args);
  std::vector<cal::BoardView> left, right;
  std::vector<std::string> skipped;
  int width = 0, height = 0;
  for (std::size_t i = 0; i < leftImages.size(); ++i)
  {
    progress.Update(0.8 * static_cast<double>(i) / static_cast<double>(leftImages.size()), "corners");
    cal::DetectionResult l, r;
    try
    {
      l = cal::DetectBoard(leftImages[i], board, detection);
      r = cal::DetectBoard(rightImages[i], board, detection);
    }
    catch (const std::exception& e)
    {
      throw Failure(e.what());
    }
    if (i == 0)
    {
      width = l.Width;
      height = l.Height;
    }
    if (l.Width != width || l.Height != height || r.Width != width || r.Height != height)
    {
      throw Failure("pair " + std::to_string(i + 1) + " (" + leftImages[i] + ", " + rightImages[i] +
        ") differs in size from the first left image " + std::to_string(width) + "x" + std::to_string(height));
    }
    if (l.Found && r.Found)
    {
      left.push_back(l.View);
      right.push_back(r.View);
    }
    else
    {
      skipped.push_back(leftImages[i] + " + " + rightImages[i] + (l.Found ? " (not in right)" : r.Found ? " (not in left)" : " (in neither)"));
    }
  }
  progress.Update(0.8, "calibration");
  out.Line("Board: " + BoardText(board));
  out.Line("Found the board in both images of " + std::to_string(left.size()) + " of " +
    std::to_string(leftImages.size()) + " pairs (" + std::to_string(width) + "x" + std::to_string(height) + ")");
  for (const std::string& s : skipped)
  {
    out.Line("  skipped: " + s);
  }
  doc["pairs"] = leftImages.size();
  doc["pairsSkipped"] = skipped;
  if (static_cast<int>(left.size()) < options.Mono.MinimumViews)
  {
    throw Failure("board not found in both images of enough pairs: " + std::to_string(left.size()) + " of " +
      std::to_string(leftImages.size()) + ", at least " + std::to_string(options.Mono.MinimumViews) + " are needed");
  }
  const cal::StereoCalibrationResult r = cal::CalibrateStereo(left, right, width, height, options);
  const cal::StereoRectification rect = cal::RectifyStereo(r.Stereo, alpha);
  progress.Done();
  CameraLines(out, "Left:  ", r.Stereo.Left);
  CameraLines(out, "Right: ", r.Stereo.Right);
  MatrixLines(out, "LeftToRight (x_right = R x_left + T; units of --square):", r.Stereo.LeftToRight);
  out.Line("Baseline " + Fixed(r.Stereo.Baseline(), 4) + " (units of --square)");
  out.Line("RMS reprojection error: stereo " + Fixed(r.RmsReprojectionError, 4) + " px; left alone " +
    Fixed(r.Left.RmsReprojectionError, 4) + " px, right alone " + Fixed(r.Right.RmsReprojectionError, 4) + " px");
  doc["left"] = CameraJson(r.Stereo.Left);
  doc["right"] = CameraJson(r.Stereo.Right);
  doc["leftToRight"] = MatrixJson(r.Stereo.LeftToRight);
  doc["baseline"] = r.Stereo.Baseline();
  doc["rmsReprojectionError"] = r.RmsReprojectionError;
  doc["leftRmsReprojectionError"] = r.Left.RmsReprojectionError;
  doc["rightRmsReprojectionError"] = r.Right.RmsReprojectionError;
  doc["leftViewRmsErrors"] = r.Left.ViewRmsErrors;
  doc["rightViewRmsErrors"] = r.Right.ViewRmsErrors;
  if (args.Has("reference-left"))
  {
    CompareLines(out, "referenceLeft", r.Stereo.Left, args.Get("reference-left"));
  }
  if (args.Has("reference-right"))
  {
    CompareLines(out, "referenceRight", r.Stereo.Right, args.Get("reference-right"));
  }
  std::vector<std::string> written = cal::WriteStereoCalibration(r.Stereo, outFolder);
  const fs::path f(outFolder);
  cal::WriteStereoRectification(rect, (f / "calib.rectification.yml").string());
  written.push_back((f / "calib.rectification.yml").string());
  if (args.Flag("rectified-images"))
  {
    // The first pair used, as a visual check that epipolar lines are rows.
    const std::string l = left.front().Name, rr = right.front().Name;
    cal::RectifyImageFiles(r.Stereo, rect, l, rr, (f / "rectified.left.png").string(), (f / "rectified.right.png").string());
    written.push_back((f / "rectified.left.png").string());
    written.push_back((f / "rectified.right.png").string());
  }
  doc["written"] = written;
  out.Line("Wrote " + std::to_string(written.size()) + " files to " + outFolder +
    " (calib.left/right.intrinsics.txt, .distortion.txt, calib.l2r.4x4, calib.stereo.yml, calib.rectification.yml)");
  out.Finish();
  return ExitSuccess;
}

int CalibrateHandEyeCommand(const std::vector<std::string>& argv)
{
  std::set<std::string> values = BoardOptions;
  values.insert({ "tracking", "images", "camera", "board-poses", "method", "out" });
  Arguments args(argv, values, { "json" });
  if (!args.Positionals().empty())
  {
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  }
  if (args.Has("images") == args.Has("board-poses"))
  {
    throw UsageError("give either --images (with --camera and the board) or --board-poses (a folder of 4x4 files)");
  }
  cal::HandEyeOptions options;
  try
  {
    options.Method = cal::HandEyeMethodFromString(args.Get("method", "tsai"));
  }
  catch (const std::invalid_argument& e)
  {
    throw UsageError(e.what());
  }
  Output out(args.Flag("json"));
  auto& doc = out.Document();
  const std::vector<Eigen::Matrix4d> markers = ReadPoseFolder(args.Required("tracking"));
  std::vector<Eigen::Matrix4d> boards;
  std::vector<cal::BoardView> views;
  cal::CameraModel camera;
  cal::Points3 boardPoints;
  if (args.Has("images"))
  {
    const cal::BoardSpec board = BoardFromArguments(args);
    try
    {
      camera = cal::ReadCameraModel(args.Required("camera"));
    }
    catch (const std::exception& e)
    {
      throw Failure(e.what());
    }
    const std::vector<std::string> images = ExpandFiles(args.Get("images"), ImageSuffixes, "images");
    if (images.size() != markers.size())
    {
      throw Failure(std::to_string(markers.size()) + " tracked poses but " + std::to_string(images.size()) +
        " images: hand-eye calibration pairs them one to one, in name order");
    }
    Progress progress("calibrate handeye");
    const Detected d = DetectAll(images, board, DetectionFromArguments(args), progress, 0.0, 0.9);
    progress.Done();
    if (!d.Missing.empty())
    {
      throw Failure("board not found in " + std::to_string(d.Missing.size()) + " of " + std::to_string(images.size()) +
        " images (first: " + d.Missing.front() + "); every tracked pose needs its view");
    }
    views = d.Views;
    for (const cal::BoardView& v : views)
    {
      boards.push_back(cal::EstimateBoardPose(camera, v));
    }
    for (int id = 0; id < board.CornerCount(); ++id)
    {
      boardPoints.push_back(board.CornerPosition(id));
    }
  }
  else
  {
    boards = ReadPoseFolder(args.Get("board-poses"));
  }
  if (boards.size() != markers.size())
  {
    throw Failure(std::to_string(markers.size()) + " tracked poses but " + std::to_string(boards.size()) +
      " board poses: hand-eye calibration pairs them one to one, in name order");
  }
  cal::HandEyeResult r = cal::CalibrateHandEye(markers, boards, boardPoints, options);
  if (!views.empty())
  {
    std::vector<cal::Points3> object;
    std::vector<cal::Pixels> image;
    for (const cal::BoardView& v : views)
    {
      object.push_back(v.ObjectPoints);
      image.push_back(v.ImagePoints);
    }
    cal::AddProjectionErrors(r, camera, markers, object, image);
  }
  out.Line("Hand-eye calibration (" + cal::HandEyeMethodToString(options.Method) + ") from " +
    std::to_string(markers.size()) + " views");
  MatrixLines(out, "CameraToMarker (X: camera coordinates to marker coordinates, mm):", r.CameraToMarker);
  MatrixLines(out, "BoardToReference (mean over the views):", r.BoardToReference);
  out.Line("RMS reconstruction error " + Fixed(r.RmsReconstructionError, 3) + " mm (board " +
    (boardPoints.empty() ? std::string("square of 100 mm") : "corners") + " through each view's chain)");
  doc["method"] = cal::HandEyeMethodToString(options.Method);
  doc["views"] = markers.size();
  doc["cameraToMarker"] = MatrixJson(r.CameraToMarker);
  doc["boardToReference"] = MatrixJson(r.BoardToReference);
  doc["rmsReconstructionError"] = r.RmsReconstructionError;
  doc["viewReconstructionErrors"] = r.ViewReconstructionErrors;
  if (!views.empty())
  {
    out.Line("RMS projection error " + Fixed(r.RmsProjectionError, 3) + " px (board through the tracked chain into each image)");
    doc["rmsProjectionError"] = r.RmsProjectionError;
    doc["viewProjectionErrors"] = r.ViewProjectionErrors;
  }
  if (args.Has("out"))
  {
    cal::WriteMatrixText(r.CameraToMarker, args.Get("out"));
    doc["output"] = args.Get("out");
    out.Line("Wrote " + args.Get("out") + " (CameraToMarker, 4x4)");
  }
  out.Finish();
  return ExitSuccess;
}
} // namespace

static std::vector<Command> CalibrateCommands()
{
  const std::string boardUsage =
    "Board: --board chessboard|charuco (default chessboard) --corners CxR (chessboard: inner corners;\n"
    "ChArUco: squares) --square MM [--marker MM (ChArUco, default 0.75 x square)] [--dictionary DICT_4X4_50]\n"
    "[--subpix-window 11|N|auto] [--distortion 4|5|8 coefficients, default 5].\n";
  return {
    { "calibrate pivot", "pivot calibration of a tracked pointer (tip offset, pivot point)",
      "Usage: lapnav calibrate pivot --poses DIR|FILE.igs.mha [--tool StylusToReference] [--method lsq|ransac]\n"
      "                              [--threshold MM] [--min-rotation DEG] [--pivots N]\n"
      "                              [--plus-config PlusDeviceSet.xml] [--out tip.4x4] [--json]\n\n"
      "Poses: a folder of 4x4 text files (one ToolToReference pose each, name order) or a PLUS\n"
      "sequence file; there --tool names the transform, composed from <Tool>ToTracker and\n"
      "<Reference>ToTracker when the file has no such transform. lsq: algebraic least squares\n"
      "(Yaniv 2015); ransac: consensus of 3-pose samples, a pose is an inlier when its tip lies\n"
      "within --threshold mm (3D, default 1) of the pivot. --pivots N (with ransac) finds N\n"
      "divots touched in turn and fits one tip to all of them (the landmark positions).\n"
      "Reports the tip offset (tool frame), the pivot point (reference frame), the RMS 3D tip\n"
      "distance (PLUS's calibration error) and the RMS per coordinate (SciKit-Surgery's residual\n"
      "error). Refuses under --min-rotation degrees (default 15) between poses (exit 1).\n"
      "--plus-config compares with the <Tool>TipTo<Tool> transform of a PLUS configuration.",
      CalibratePivotCommand },
    { "calibrate camera", "camera intrinsics and distortion from chessboard or ChArUco images",
      "Usage: lapnav calibrate camera --images 'DIR/left*.jpg'|DIR --corners 9x6 --square MM --out DIR\n"
      "                               [board options] [--reference calib.intrinsics.txt] [--json]\n"
      "       lapnav calibrate camera --points DIR --size 640x480 --out DIR   (calib.object_points.N.txt,\n"
      "                               calib.image_points.N.txt and calib.ids.N.txt per view)\n\n" +
        boardUsage +
        "Zhang's calibration (OpenCV). Prints the intrinsics, the RMS and per-view reprojection\n"
        "errors and, with --reference, the difference from a stored calibration. Writes\n"
        "calib.intrinsics.txt, calib.distortion.txt, calib.yml (OpenCV) and calib.extrinsics.N.txt\n"
        "(board to camera per view). Fewer than 3 views with the board, or a file that is not an\n"
        "image, is refused (exit 1).",
      CalibrateCameraCommand },
    { "calibrate stereo", "stereo calibration (left to right) and rectification",
      "Usage: lapnav calibrate stereo --left 'DIR/left*.jpg' --right 'DIR/right*.jpg' --corners 9x6 --square MM\n"
      "                               --out DIR [board options] [--fix-intrinsics] [--alpha A]\n"
      "                               [--reference-left FILE] [--reference-right FILE] [--rectified-images] [--json]\n\n" +
        boardUsage +
        "Pairs left and right images in name order (different counts: exit 1); pairs without the\n"
        "board in both are skipped. Calibrates each camera, then the pair (OpenCV stereoCalibrate),\n"
        "and Bouguet's rectification (--alpha: -1 default, 0 valid pixels only, 1 all pixels).\n"
        "LeftToRight maps left-camera to right-camera coordinates. Writes calib.left.intrinsics.txt,\n"
        "calib.left.distortion.txt, the same for right, calib.l2r.4x4, calib.stereo.yml,\n"
        "calib.rectification.yml and with --rectified-images the first pair rectified.",
      CalibrateStereoCommand },
    { "calibrate handeye", "hand-eye calibration of a tracked laparoscope (camera to marker)",
      "Usage: lapnav calibrate handeye --tracking DIR --images 'DIR/*.png'|DIR --camera calib.yml\n"
      "                                --corners 14x10 --square MM [board options]\n"
      "                                [--method tsai|park|horaud|andreff|daniilidis] [--out X.4x4] [--json]\n"
      "       lapnav calibrate handeye --tracking DIR --board-poses DIR [--method ...] [--out X.4x4]\n\n"
      "--tracking: 4x4 MarkerToReference files, one per view, in name order; --images: the board\n"
      "seen at the same moments (board poses by solvePnP with --camera), or --board-poses:\n"
      "BoardToCamera 4x4 files. Solves AX = XB with OpenCV calibrateHandEye (default Tsai) and\n"
      "reports the reconstruction error (mm: the board through each view's chain against their\n"
      "mean) and, with images, the projection error (px). Writes CameraToMarker with --out.",
      CalibrateHandEyeCommand },
  };
}
LAPNAV_REGISTER_COMMANDS(CalibrateCommands);
} // namespace cli
} // namespace lapnav
