// Starts LapNavIgtlTestServer as a child process, reads the port it listens
// on (127.0.0.1 only), and kills it by its pid.
#ifndef lapnav_tracking_IgtlTestServerProcess_h
#define lapnav_tracking_IgtlTestServerProcess_h

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

extern char** environ;

namespace trackingtest
{
class IgtlTestServerProcess
{
public:
  /// `port` 0: an ephemeral port, read back from the server.
  IgtlTestServerProcess(const std::vector<std::string>& script, int port = 0)
  {
    std::vector<std::string> args = { LAPNAV_IGTL_TEST_SERVER, "--port", std::to_string(port) };
    args.insert(args.end(), script.begin(), script.end());
    std::vector<char*> argv;
    for (auto& arg : args)
    {
      argv.push_back(arg.data());
    }
    argv.push_back(nullptr);
    int pipeFds[2];
    if (::pipe(pipeFds) != 0)
    {
      throw std::runtime_error("pipe() failed");
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, pipeFds[1], 1);
    posix_spawn_file_actions_addclose(&actions, pipeFds[0]);
    const int spawned = posix_spawn(&this->Pid, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(pipeFds[1]);
    if (spawned != 0)
    {
      ::close(pipeFds[0]);
      throw std::runtime_error(std::string("cannot start ") + LAPNAV_IGTL_TEST_SERVER);
    }
    FILE* output = ::fdopen(pipeFds[0], "r");
    int read = 0;
    if (!output || std::fscanf(output, "PORT %d", &read) != 1)
    {
      if (output)
      {
        std::fclose(output);
      }
      this->Kill();
      throw std::runtime_error("the test server did not report its port");
    }
    std::fclose(output);
    this->Port = read;
  }
  ~IgtlTestServerProcess() { this->Kill(); }
  IgtlTestServerProcess(const IgtlTestServerProcess&) = delete;
  IgtlTestServerProcess& operator=(const IgtlTestServerProcess&) = delete;

  /// SIGKILL, as a crashed tracking server: the kernel closes its sockets.
  void Kill()
  {
    if (this->Pid > 0)
    {
      ::kill(this->Pid, SIGKILL);
      int status = 0;
      ::waitpid(this->Pid, &status, 0);
      this->Pid = -1;
    }
  }
  int GetPort() const { return this->Port; }

private:
  pid_t Pid = -1;
  int Port = 0;
};
} // namespace trackingtest

#endif
