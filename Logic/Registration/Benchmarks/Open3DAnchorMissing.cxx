#include "Open3DAnchor.h"

namespace benchicp
{
std::string Open3DVersion()
{
  return "";
}

std::optional<Eigen::Matrix4d> Open3DPointToPlane(const lapnav::registration::Points&, const lapnav::registration::Points&,
                                                  const lapnav::registration::Points&, double, int, int)
{
  return std::nullopt;
}
} // namespace benchicp
