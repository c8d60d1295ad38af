// Shared helpers of the scene library's tests.
#ifndef MRMLTestUtilities_h
#define MRMLTestUtilities_h

#include <string>

namespace mrmltest
{
/// A fresh, empty temporary folder, removed by the destructor.
class TemporaryDirectory
{
public:
  TemporaryDirectory();
  ~TemporaryDirectory();
  TemporaryDirectory(const TemporaryDirectory&) = delete;
  TemporaryDirectory& operator=(const TemporaryDirectory&) = delete;
  const std::string& Path() const { return this->Dir; }
  std::string File(const std::string& name) const { return this->Dir + "/" + name; }

private:
  std::string Dir;
};

/// ../shared/data/<relative>, or "" (and the test should GTEST_SKIP) when absent.
std::string SharedDataPath(const std::string& relative);
std::string ReadFile(const std::string& path);
void WriteFile(const std::string& path, const std::string& content);
} // namespace mrmltest

#define LAPNAV_REQUIRE_SHARED_DATA(var, relative)                                                            \
  std::string var = mrmltest::SharedDataPath(relative);                                                    \
  if (var.empty())                                                                                           \
  {                                                                                                          \
    GTEST_SKIP() << "shared data set missing: ../shared/data/" << relative << " (see ../shared/data/README.md)"; \
  }

#endif
