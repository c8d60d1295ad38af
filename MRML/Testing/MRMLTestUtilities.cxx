#include "MRMLTestUtilities.h"

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace mrmltest
{
TemporaryDirectory::TemporaryDirectory()
{
  std::random_device rd;
  fs::path base = fs::temp_directory_path();
  for (int attempt = 0; attempt < 100; ++attempt)
  {
    fs::path p = base / ("lapnav-test-" + std::to_string(rd()));
    std::error_code ec;
    if (fs::create_directory(p, ec))
    {
      this->Dir = p.string();
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary folder");
}

TemporaryDirectory::~TemporaryDirectory()
{
  std::error_code ec;
  fs::remove_all(this->Dir, ec);
}

std::string SharedDataPath(const std::string& relative)
{
  fs::path p = fs::path(LAPNAV_SHARED_DATA_DIR) / relative;
  std::error_code ec;
  return fs::exists(p, ec) ? p.string() : std::string();
}

std::string ReadFile(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteFile(const std::string& path, const std::string& content)
{
  // Tests write files into folders of their own making ("nocalib/readme.txt").
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty())
  {
    std::filesystem::create_directories(parent);
  }
  std::ofstream out(path, std::ios::binary);
  out << content;
  if (!out)
  {
    throw std::runtime_error("test setup: cannot write " + path);
  }
}
} // namespace mrmltest
