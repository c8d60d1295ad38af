#include "PivotLandmarks.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace lapnav
{
namespace tracking
{
namespace
{
constexpr double Pi = 3.14159265358979323846;

double AngleDegrees(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b)
{
  const double cosine = std::clamp(((a.transpose() * b).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(cosine) * 180.0 / Pi;
}

// A small reader for the flat attribute-only elements of PLUS configurations
// (<Transform From=".." To=".." Matrix=".."/>); comments are skipped.
struct XmlElement
{
  std::string Tag;
  std::map<std::string, std::string> Attributes;
};

std::vector<XmlElement> ReadElements(const std::string& path)
{
  std::ifstream file(path, std::ios::binary);
  if (!file)
  {
    throw std::runtime_error(path + ": cannot open the PLUS configuration file");
  }
  std::ostringstream buffer;
  buffer << file.rdbuf();
  const std::string text = buffer.str();
  if (text.find("<PlusConfiguration") == std::string::npos)
  {
    throw std::runtime_error(path + ": not a PLUS device-set configuration (no <PlusConfiguration> element)");
  }
  std::vector<XmlElement> elements;
  std::size_t position = 0;
  while ((position = text.find('<', position)) != std::string::npos)
  {
    if (text.compare(position, 4, "<!--") == 0)
    {
      const auto end = text.find("-->", position);
      if (end == std::string::npos)
      {
        throw std::runtime_error(path + ": unterminated XML comment");
      }
      position = end + 3;
      continue;
    }
    ++position;
    if (position < text.size() && (text[position] == '/' || text[position] == '?' || text[position] == '!'))
    {
      continue;
    }
    XmlElement element;
    while (position < text.size() && (std::isalnum(static_cast<unsigned char>(text[position])) || text[position] == '_'))
    {
      element.Tag.push_back(text[position++]);
    }
    while (position < text.size())
    {
      while (position < text.size() && std::isspace(static_cast<unsigned char>(text[position])))
      {
        ++position;
      }
      if (position >= text.size() || text[position] == '>' || text[position] == '/')
      {
        break;
      }
      std::string name;
      while (position < text.size() && text[position] != '=' && !std::isspace(static_cast<unsigned char>(text[position])) &&
        text[position] != '>')
      {
        name.push_back(text[position++]);
      }
      while (position < text.size() && std::isspace(static_cast<unsigned char>(text[position])))
      {
        ++position;
      }
      if (position >= text.size() || text[position] != '=')
      {
        throw std::runtime_error(path + ": attribute '" + name + "' of <" + element.Tag + "> has no value");
      }
      ++position;
      while (position < text.size() && std::isspace(static_cast<unsigned char>(text[position])))
      {
        ++position;
      }
      if (position >= text.size() || (text[position] != '"' && text[position] != '\''))
      {
        throw std::runtime_error(path + ": attribute '" + name + "' of <" + element.Tag + "> is not quoted");
      }
      const char quote = text[position++];
      const auto end = text.find(quote, position);
      if (end == std::string::npos)
      {
        throw std::runtime_error(path + ": attribute '" + name + "' of <" + element.Tag + "> is not terminated");
      }
      element.Attributes[name] = text.substr(position, end - position);
      position = end + 1;
    }
    elements.push_back(std::move(element));
  }
  return elements;
}

std::vector<double> Numbers(const std::string& path, const std::string& what, const std::string& text)
{
  std::vector<double> values;
  std::istringstream stream(text);
  std::string token;
  while (stream >> token)
  {
    double value = 0.0;
    const auto result = std::from_chars(token.data(), token.data() + token.size(), value);
    if (result.ec != std::errc() || result.ptr != token.data() + token.size() || !std::isfinite(value))
    {
      throw std::runtime_error(path + ": " + what + " has a value that is not a finite number: '" + token + "'");
    }
    values.push_back(value);
  }
  return values;
}
} // namespace

std::vector<ToolPose> RelativePoses(
  const std::vector<ToolPose>& stylusToTracker, const std::vector<ToolPose>& referenceToTracker, const std::string& name)
{
  if (stylusToTracker.size() != referenceToTracker.size())
  {
    throw std::invalid_argument("RelativePoses: " + std::to_string(stylusToTracker.size()) + " stylus poses but " +
      std::to_string(referenceToTracker.size()) + " reference poses");
  }
  std::vector<ToolPose> relative(stylusToTracker.size());
  for (std::size_t i = 0; i < stylusToTracker.size(); ++i)
  {
    const ToolPose& s = stylusToTracker[i];
    const ToolPose& r = referenceToTracker[i];
    ToolPose& pose = relative[i];
    pose.Name = name;
    pose.Timestamp = s.Timestamp;
    pose.Valid = s.Valid && r.Valid && s.Matrix.allFinite() && r.Matrix.allFinite();
    if (pose.Valid)
    {
      Eigen::Matrix4d inverse = Eigen::Matrix4d::Identity();
      inverse.topLeftCorner<3, 3>() = r.Matrix.topLeftCorner<3, 3>().transpose();
      inverse.topRightCorner<3, 1>() = -inverse.topLeftCorner<3, 3>() * r.Matrix.topRightCorner<3, 1>();
      pose.Matrix = inverse * s.Matrix;
    }
  }
  return relative;
}

std::vector<PivotLandmark> DetectPivotLandmarks(
  const std::vector<ToolPose>& poses, const Eigen::Vector3d& tipOffset, const PivotLandmarkOptions& options)
{
  if (!(options.WindowDuration > 0) || !(options.TipTolerance > 0) || !(options.MinimumRotation > 0) ||
    !(options.MinimumSeparation >= 0) || !std::isfinite(options.WindowDuration + options.TipTolerance +
                                                          options.MinimumRotation + options.MinimumSeparation))
  {
    throw std::invalid_argument("pivot landmarks: window, tip tolerance and rotation must be positive and finite");
  }
  if (!tipOffset.allFinite())
  {
    throw std::invalid_argument("pivot landmarks: the tip offset is not finite");
  }
  const std::size_t n = poses.size();
  std::vector<Eigen::Vector3d> tips(n);
  std::vector<bool> usable(n, false);
  for (std::size_t i = 0; i < n; ++i)
  {
    if (!std::isfinite(poses[i].Timestamp))
    {
      throw std::invalid_argument("pivot landmarks: time of pose " + std::to_string(i) + " is not finite");
    }
    if (i > 0 && poses[i].Timestamp < poses[i - 1].Timestamp)
    {
      throw std::invalid_argument("pivot landmarks: pose " + std::to_string(i) + " is earlier than pose " +
        std::to_string(i - 1));
    }
    usable[i] = poses[i].Valid && poses[i].Matrix.allFinite();
    if (usable[i])
    {
      tips[i] = poses[i].Matrix.topLeftCorner<3, 3>() * tipOffset + poses[i].Matrix.topRightCorner<3, 1>();
    }
  }

  // Mark every frame inside a window that shows a pivot.
  std::vector<bool> pivoting(n, false);
  for (std::size_t i = 0; i < n; ++i)
  {
    if (!usable[i])
    {
      continue;
    }
    std::size_t j = i;
    while (j + 1 < n && usable[j + 1] && poses[j].Timestamp - poses[i].Timestamp < options.WindowDuration)
    {
      ++j;
    }
    if (poses[j].Timestamp - poses[i].Timestamp < options.WindowDuration)
    {
      continue; // the valid run ends before a full window
    }
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t k = i; k <= j; ++k)
    {
      mean += tips[k];
    }
    mean /= static_cast<double>(j - i + 1);
    bool still = true;
    double rotation = 0.0;
    const Eigen::Matrix3d first = poses[i].Matrix.topLeftCorner<3, 3>();
    for (std::size_t k = i; k <= j && still; ++k)
    {
      still = (tips[k] - mean).norm() <= options.TipTolerance;
      rotation = std::max(rotation, AngleDegrees(first, poses[k].Matrix.topLeftCorner<3, 3>()));
    }
    if (still && rotation >= options.MinimumRotation)
    {
      std::fill(pivoting.begin() + static_cast<std::ptrdiff_t>(i), pivoting.begin() + static_cast<std::ptrdiff_t>(j + 1), true);
    }
  }

  std::vector<PivotLandmark> landmarks;
  std::vector<std::vector<std::size_t>> members;
  for (std::size_t i = 0; i < n;)
  {
    if (!pivoting[i])
    {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < n && pivoting[j + 1])
    {
      ++j;
    }
    std::vector<std::size_t> segment;
    for (std::size_t k = i; k <= j; ++k)
    {
      segment.push_back(k);
    }
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t k : segment)
    {
      mean += tips[k];
    }
    mean /= static_cast<double>(segment.size());
    // A pivot interrupted for a moment (a lost frame, a slip) is the same landmark.
    if (!landmarks.empty() && (landmarks.back().Position - mean).norm() < options.MinimumSeparation)
    {
      members.back().insert(members.back().end(), segment.begin(), segment.end());
    }
    else
    {
      landmarks.emplace_back();
      members.push_back(segment);
    }
    PivotLandmark& landmark = landmarks.back();
    const auto& all = members.back();
    landmark.Position.setZero();
    for (std::size_t k : all)
    {
      landmark.Position += tips[k];
    }
    landmark.Position /= static_cast<double>(all.size());
    landmark.StartTime = poses[all.front()].Timestamp;
    landmark.EndTime = poses[all.back()].Timestamp;
    landmark.SampleCount = all.size();
    double sum = 0.0;
    double rotation = 0.0;
    const Eigen::Matrix3d first = poses[all.front()].Matrix.topLeftCorner<3, 3>();
    for (std::size_t k : all)
    {
      sum += (tips[k] - landmark.Position).squaredNorm();
      rotation = std::max(rotation, AngleDegrees(first, poses[k].Matrix.topLeftCorner<3, 3>()));
    }
    landmark.TipRms = std::sqrt(sum / static_cast<double>(all.size()));
    landmark.RotationDegrees = rotation;
    i = j + 1;
  }
  return landmarks;
}

Eigen::Matrix4d ReadPlusCoordinateDefinition(const std::string& path, const std::string& from, const std::string& to)
{
  for (const auto& element : ReadElements(path))
  {
    if (element.Tag != "Transform")
    {
      continue;
    }
    const auto f = element.Attributes.find("From");
    const auto t = element.Attributes.find("To");
    const auto m = element.Attributes.find("Matrix");
    if (f == element.Attributes.end() || t == element.Attributes.end() || m == element.Attributes.end())
    {
      continue;
    }
    const bool forward = f->second == from && t->second == to;
    const bool backward = f->second == to && t->second == from;
    if (!forward && !backward)
    {
      continue;
    }
    const std::string what = "transform " + f->second + "To" + t->second;
    const auto values = Numbers(path, what, m->second);
    if (values.size() != 16)
    {
      throw std::runtime_error(path + ": " + what + " has " + std::to_string(values.size()) +
        " numbers, expected 16");
    }
    Eigen::Matrix4d matrix;
    for (int i = 0; i < 16; ++i)
    {
      matrix(i / 4, i % 4) = values[i];
    }
    if ((matrix.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9 ||
      std::abs(matrix.topLeftCorner<3, 3>().determinant()) < 1e-9)
    {
      throw std::runtime_error(path + ": " + what + " is not an invertible affine matrix");
    }
    return forward ? matrix : Eigen::Matrix4d(matrix.inverse());
  }
  throw std::runtime_error(path + ": no CoordinateDefinitions transform From=\"" + from + "\" To=\"" + to + "\"");
}

std::vector<NamedPoint> ReadPlusPhantomLandmarks(const std::string& path)
{
  std::vector<NamedPoint> landmarks;
  for (const auto& element : ReadElements(path))
  {
    if (element.Tag != "Landmark")
    {
      continue;
    }
    const auto name = element.Attributes.find("Name");
    const auto position = element.Attributes.find("Position");
    if (name == element.Attributes.end() || position == element.Attributes.end())
    {
      throw std::runtime_error(path + ": a <Landmark> lacks its Name or Position");
    }
    const auto values = Numbers(path, "landmark " + name->second, position->second);
    if (values.size() != 3)
    {
      throw std::runtime_error(path + ": landmark " + name->second + " has " + std::to_string(values.size()) +
        " coordinates, expected 3");
    }
    landmarks.push_back({ name->second, Eigen::Vector3d(values[0], values[1], values[2]) });
  }
  if (landmarks.empty())
  {
    throw std::runtime_error(path + ": no <Landmark> elements (no PhantomDefinition landmarks)");
  }
  return landmarks;
}
} // namespace tracking
} // namespace lapnav
