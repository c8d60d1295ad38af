// Helpers for the tracking tests: a temporary folder removed at the end, the
// shared data folder, small file helpers. No MRML (the Logic layer's tests
// must not need the scene library).
#ifndef lapnav_tracking_TrackingTestUtilities_h
#define lapnav_tracking_TrackingTestUtilities_h

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace trackingtest
{
class TemporaryDirectory
{
public:
  TemporaryDirectory()
  {
    std::string pattern = (std::filesystem::temp_directory_path() / "lapnav-tracking-XXXXXX").string();
    if (!::mkdtemp(pattern.data()))
    {
      throw std::runtime_error("cannot create a temporary directory");
    }
    this->Dir = pattern;
  }
  ~TemporaryDirectory()
  {
    std::error_code ignored;
    std::filesystem::remove_all(this->Dir, ignored);
  }
  TemporaryDirectory(const TemporaryDirectory&) = delete;
  TemporaryDirectory& operator=(const TemporaryDirectory&) = delete;
  const std::string& Path() const { return this->Dir; }
  std::string File(const std::string& name) const { return this->Dir + "/" + name; }

private:
  std::string Dir;
};

inline std::string SharedDataPath(const std::string& relative)
{
  const std::string path = std::string(LAPNAV_SHARED_DATA_DIR) + "/" + relative;
  return std::filesystem::exists(path) ? path : std::string();
}

inline std::string ReadText(const std::string& path)
{
  std::ifstream file(path, std::ios::binary);
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

inline void WriteText(const std::string& path, const std::string& text)
{
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file << text;
}
} // namespace trackingtest

#define LAPNAV_TRACKING_REQUIRE_DATA(var, relative)                                                          \
  const std::string var = trackingtest::SharedDataPath(relative);                                            \
  if (var.empty())                                                                                           \
  {                                                                                                          \
    GTEST_SKIP() << "shared data set missing: ../shared/data/" << relative << " (see ../shared/data/README.md)"; \
  }

/// Asserts that `statement` throws `type` with `phrase` in its message.
#define EXPECT_THROW_WITH(statement, type, phrase)                                                           \
  do                                                                                                         \
  {                                                                                                          \
    bool thrown = false;                                                                                     \
    try                                                                                                      \
    {                                                                                                        \
      statement;                                                                                             \
    }                                                                                                        \
    catch (const type& error)                                                                                \
    {                                                                                                        \
      thrown = true;                                                                                         \
      EXPECT_NE(std::string(error.what()).find(phrase), std::string::npos)                                   \
        << "message '" << error.what() << "' lacks '" << (phrase) << "'";                                    \
    }                                                                                                        \
    EXPECT_TRUE(thrown) << #statement " did not throw " #type;                                               \
  } while (false)

#endif
