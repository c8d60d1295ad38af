#include "CalibrationFileUtilities.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <system_error>
#include <unistd.h>

namespace lapnav
{
namespace calibration
{
namespace detail
{
std::string Extension(const std::string& path)
{
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool HasOpenCVStorageExtension(const std::string& path)
{
  const std::string ext = Extension(path);
  return ext == ".yml" || ext == ".yaml" || ext == ".xml" || ext == ".json";
}

void WriteAtomically(const std::string& path, const std::function<void(const std::string&)>& write)
{
  static std::atomic<unsigned> counter{ 0 };
  const std::filesystem::path target(path);
  if (target.filename().empty())
  {
    throw std::invalid_argument("cannot write to '" + path + "': not a file name");
  }
  const std::filesystem::path temporary = target.parent_path() /
    ("." + target.stem().string() + ".tmp" + std::to_string(::getpid()) + "-" + std::to_string(counter++) +
      target.extension().string());
  try
  {
    write(temporary.string());
    std::error_code error;
    std::filesystem::rename(temporary, target, error);
    if (error)
    {
      throw std::runtime_error("cannot write '" + path + "': " + error.message());
    }
  }
  catch (...)
  {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw;
  }
}
} // namespace detail
} // namespace calibration
} // namespace lapnav
