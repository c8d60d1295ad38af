#include "lapnavTestRunner.h"

#include <array>
#include <cstdio>
#include <sys/wait.h>

namespace lapnavtest
{
RunResult Lapnav(const std::string& args, const mrmltest::TemporaryDirectory& dir)
{
  std::string errFile = dir.File("stderr.txt");
  std::string cmd = std::string("'") + LAPNAV_EXECUTABLE + "' " + args + " 2>'" + errFile + "'";
  RunResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p)
  {
    return r;
  }
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0)
  {
    r.Out.append(buf.data(), n);
  }
  int status = pclose(p);
  r.ExitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.Err = mrmltest::ReadFile(errFile);
  return r;
}
} // namespace lapnavtest
