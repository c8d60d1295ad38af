#include "lapnavCLI.h"

#include <algorithm>
#include <sstream>
#include <iomanip>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <unistd.h>

namespace lapnav
{
namespace cli
{
Arguments::Arguments(const std::vector<std::string>& args, const std::set<std::string>& valueOptions,
  const std::set<std::string>& flags)
{
  for (size_t i = 0; i < args.size(); ++i)
  {
    const std::string& a = args[i];
    if (a.size() > 2 && a.compare(0, 2, "--") == 0)
    {
      std::string name = a.substr(2);
      std::string value;
      bool hasInlineValue = false;
      size_t eq = name.find('=');
      if (eq != std::string::npos)
      {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        hasInlineValue = true;
      }
      if (flags.count(name))
      {
        if (hasInlineValue)
        {
          throw UsageError("option --" + name + " takes no value");
        }
        this->Flags.insert(name);
      }
      else if (valueOptions.count(name))
      {
        if (!hasInlineValue)
        {
          if (i + 1 >= args.size())
          {
            throw UsageError("option --" + name + " needs a value");
          }
          value = args[++i];
        }
        this->Values[name].push_back(value);
      }
      else
      {
        throw UsageError("unknown option --" + name);
      }
    }
    else
    {
      this->Positional.push_back(a);
    }
  }
}

bool Arguments::Has(const std::string& name) const
{
  return this->Values.count(name) > 0 || this->Flags.count(name) > 0;
}

std::string Arguments::Get(const std::string& name, const std::string& fallback) const
{
  auto it = this->Values.find(name);
  return it == this->Values.end() ? fallback : it->second.back();
}

std::string Arguments::Required(const std::string& name) const
{
  auto it = this->Values.find(name);
  if (it == this->Values.end())
  {
    throw UsageError("option --" + name + " is required");
  }
  return it->second.back();
}

std::vector<std::string> Arguments::GetAll(const std::string& name) const
{
  auto it = this->Values.find(name);
  return it == this->Values.end() ? std::vector<std::string>() : it->second;
}

double Arguments::GetDouble(const std::string& name, double fallback) const
{
  if (!this->Has(name))
  {
    return fallback;
  }
  std::string v = this->Get(name);
  char* end = nullptr;
  double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end || !std::isfinite(d))
  {
    throw UsageError("option --" + name + " expects a number, got \"" + v + "\"");
  }
  return d;
}

int Arguments::GetInt(const std::string& name, int fallback) const
{
  if (!this->Has(name))
  {
    return fallback;
  }
  std::string v = this->Get(name);
  char* end = nullptr;
  long l = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end || l < -2147483647L || l > 2147483647L)
  {
    throw UsageError("option --" + name + " expects an integer, got \"" + v + "\"");
  }
  return static_cast<int>(l);
}

void Output::Line(const std::string& text) const
{
  if (!this->Json)
  {
    std::cout << text << "\n";
  }
}

void Output::Finish() const
{
  if (this->Json)
  {
    std::cout << this->Doc.dump(2) << "\n";
  }
  std::cout.flush();
}

Progress::Progress(const std::string& task)
  : Task(task)
{
  const char* env = std::getenv("LAPNAV_PROGRESS");
  this->Enabled = env ? std::string(env) == "1" : ::isatty(STDERR_FILENO) != 0;
}

Progress::~Progress()
{
  if (!this->Finished && this->Enabled && this->LastPercent >= 0)
  {
    std::fprintf(stderr, "\n");
  }
}

void Progress::Update(double fraction, const std::string& stage)
{
  if (!this->Enabled)
  {
    return;
  }
  fraction = std::min(1.0, std::max(0.0, fraction));
  int percent = static_cast<int>(std::lround(fraction * 100));
  if (percent == this->LastPercent && stage.empty())
  {
    return;
  }
  this->LastPercent = percent;
  const int width = 30;
  int filled = percent * width / 100;
  std::string bar(static_cast<size_t>(filled), '#');
  bar += std::string(static_cast<size_t>(width - filled), '-');
  std::fprintf(stderr, "\r%s [%s] %3d%% %-28.28s", this->Task.c_str(), bar.c_str(), percent, stage.c_str());
  std::fflush(stderr);
}

void Progress::Done()
{
  if (this->Enabled && !this->Finished)
  {
    this->Update(1.0, "done");
    std::fprintf(stderr, "\n");
  }
  this->Finished = true;
}
std::string Fixed(double value, int digits)
{
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << value;
  return s.str();
}

namespace
{
std::vector<std::vector<Command> (*)()>& CommandGroups()
{
  // A function-local registry: command files are initialised in any order.
  static std::vector<std::vector<Command> (*)()> groups;
  return groups;
}
} // namespace

CommandGroupRegistration::CommandGroupRegistration(std::vector<Command> (*group)())
{
  CommandGroups().push_back(group);
}

std::vector<Command> RegisteredCommands()
{
  std::vector<Command> all;
  for (auto group : CommandGroups())
  {
    std::vector<Command> commands = group();
    all.insert(all.end(), commands.begin(), commands.end());
  }
  std::sort(all.begin(), all.end(), [](const Command& a, const Command& b) { return a.Name < b.Name; });
  return all;
}
} // namespace cli
} // namespace lapnav
