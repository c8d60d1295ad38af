// Runs the real `lapnav` binary for the command-line tests.
#ifndef lapnavTestRunner_h
#define lapnavTestRunner_h

#include "MRMLTestUtilities.h"

#include <string>

namespace lapnavtest
{
struct RunResult
{
  int ExitCode = -1;
  std::string Out;
  std::string Err;
};

/// Runs `lapnav <args>` (args already shell-quoted), stderr captured in `dir`.
RunResult Lapnav(const std::string& args, const mrmltest::TemporaryDirectory& dir);
/// Single-quotes a path for the shell.
inline std::string Q(const std::string& s)
{
  return "'" + s + "'";
}
} // namespace lapnavtest

#endif
