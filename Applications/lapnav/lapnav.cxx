// lapnav: the LapNav command line (no Qt). `lapnav --help` lists the
// subcommands; every subcommand takes --help, most take --json.
#include "lapnavCLI.h"

#include <iostream>
#include <sstream>

using namespace lapnav::cli;

namespace
{
void PrintHelp(const std::vector<Command>& commands)
{
  std::cout << "lapnav " << LAPNAV_VERSION
            << ": augmented-reality navigation for laparoscopic surgery (command line)\n\n"
               "Usage: lapnav <command> [options]\n       lapnav <command> --help\n\nCommands:\n";
  for (const Command& c : commands)
  {
    std::cout << "  " << c.Name << std::string(c.Name.size() < 18 ? 18 - c.Name.size() : 1, ' ') << c.Synopsis << "\n";
  }
  std::cout << "\nExit codes: 0 success, 1 the input was refused or the work failed, 2 the command line was wrong.\n";
}

// The command whose words match the longest prefix of the arguments.
const Command* FindCommand(const std::vector<Command>& commands, const std::vector<std::string>& args, size_t& used)
{
  const Command* best = nullptr;
  used = 0;
  for (const Command& c : commands)
  {
    std::istringstream words(c.Name);
    std::string w;
    size_t n = 0;
    bool match = true;
    while (words >> w)
    {
      if (n >= args.size() || args[n] != w)
      {
        match = false;
        break;
      }
      ++n;
    }
    if (match && n > used)
    {
      best = &c;
      used = n;
    }
  }
  return best;
}
} // namespace

int main(int argc, char** argv)
{
  std::vector<std::string> args(argv + 1, argv + argc);
  std::vector<Command> commands = RegisteredCommands();
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help")
  {
    PrintHelp(commands);
    return args.empty() ? ExitUsage : ExitSuccess;
  }
  if (args[0] == "--version")
  {
    std::cout << "lapnav " << LAPNAV_VERSION << "\n";
    return ExitSuccess;
  }
  size_t used = 0;
  const Command* command = FindCommand(commands, args, used);
  if (!command)
  {
    std::cerr << "lapnav: error: unknown command '" << args[0] << "'; see lapnav --help\n";
    return ExitUsage;
  }
  std::vector<std::string> rest(args.begin() + static_cast<long>(used), args.end());
  for (const std::string& a : rest)
  {
    if (a == "--help" || a == "-h")
    {
      std::cout << command->Usage << "\n";
      return ExitSuccess;
    }
  }
  try
  {
    return command->Run(rest);
  }
  catch (const UsageError& e)
  {
    std::cerr << "lapnav " << command->Name << ": error: " << e.what() << "\n\n" << command->Usage << "\n";
    return ExitUsage;
  }
  catch (const std::exception& e)
  {
    std::cerr << "lapnav " << command->Name << ": error: " << e.what() << "\n";
    return ExitFailure;
  }
}
