// The `lapnav` command line: subcommands, their options, exit codes and the
// shared output conventions (text or --json on stdout, progress on stderr).
#ifndef lapnavCLI_h
#define lapnavCLI_h

#include <nlohmann/json.hpp>

#include <functional>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace lapnav
{
namespace cli
{
/// Exit codes, documented in the user guide.
enum ExitCode
{
  ExitSuccess = 0,
  ExitFailure = 1, ///< the input was read but refused, or processing failed
  ExitUsage = 2,   ///< the command line itself was wrong
};

/// A problem with the command line: printed with the command's usage, exit 2.
struct UsageError : std::runtime_error
{
  using std::runtime_error::runtime_error;
};
/// A problem with the input or the work: printed as "lapnav: error: ...", exit 1.
struct Failure : std::runtime_error
{
  using std::runtime_error::runtime_error;
};

/// Parsed arguments: `--name value` options (repeatable), `--flag`s and positionals.
class Arguments
{
public:
  /// `valueOptions` take a value; `flags` do not. Anything else starting
  /// with "--" is a usage error naming it.
  Arguments(const std::vector<std::string>& args, const std::set<std::string>& valueOptions,
    const std::set<std::string>& flags);

  bool Has(const std::string& name) const;
  bool Flag(const std::string& name) const { return this->Flags.count(name) > 0; }
  /// The last value given for the option, or `fallback`.
  std::string Get(const std::string& name, const std::string& fallback = std::string()) const;
  std::string Required(const std::string& name) const;
  std::vector<std::string> GetAll(const std::string& name) const;
  double GetDouble(const std::string& name, double fallback) const;
  int GetInt(const std::string& name, int fallback) const;
  const std::vector<std::string>& Positionals() const { return this->Positional; }

private:
  std::map<std::string, std::vector<std::string>> Values;
  std::set<std::string> Flags;
  std::vector<std::string> Positional;
};

/// What a subcommand prints: a JSON document when --json was given, else text.
class Output
{
public:
  explicit Output(bool json) : Json(json) {}
  bool IsJson() const { return this->Json; }
  /// Text lines are printed at once in text mode and dropped in JSON mode.
  void Line(const std::string& text) const;
  nlohmann::json& Document() { return this->Doc; }
  /// Prints the JSON document (JSON mode only).
  void Finish() const;

private:
  bool Json;
  nlohmann::json Doc = nlohmann::json::object();
};

/// A progress bar on stderr (only when stderr is a terminal or LAPNAV_PROGRESS=1,
/// so that logs and tests stay clean).
class Progress
{
public:
  explicit Progress(const std::string& task);
  ~Progress();
  /// fraction in [0, 1], with an optional word on the current stage.
  void Update(double fraction, const std::string& stage = std::string());
  void Done();

private:
  std::string Task;
  bool Enabled;
  bool Finished = false;
  int LastPercent = -1;
};

struct Command
{
  std::string Name;     ///< "scene info", "convert", ...
  std::string Synopsis; ///< one line, shown by `lapnav --help`
  std::string Usage;    ///< full usage text, shown by `lapnav <command> --help`
  std::function<int(const std::vector<std::string>& args)> Run;
};

/// `value` with a fixed number of decimals ("1.250"), for the text output.
std::string Fixed(double value, int digits);

/// Each area's lapnav<Area>Commands.cxx registers its group of commands at
/// static-initialisation time, so that a new area never edits lapnav.cxx.
struct CommandGroupRegistration
{
  explicit CommandGroupRegistration(std::vector<Command> (*group)());
};
/// Every registered subcommand, sorted by name.
std::vector<Command> RegisteredCommands();
} // namespace cli
} // namespace lapnav

/// In a lapnav<Area>Commands.cxx, after defining `std::vector<Command> Fn()`:
/// LAPNAV_REGISTER_COMMANDS(Fn);
#define LAPNAV_REGISTER_COMMANDS(fn)                                                                                   \
  static const ::lapnav::cli::CommandGroupRegistration lapnavCommandGroup_##fn(&fn)

#endif
