// `lapnav demo`: the README's main job.
#include "lapnavCLI.h"

namespace lapnav
{
namespace cli
{
std::vector<Command> DemoCommands()
{
  return {};
}
} // namespace cli
} // namespace lapnav
