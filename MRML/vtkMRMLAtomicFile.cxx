#include "vtkMRMLAtomicFile.h"

#include "vtkMRMLStorageNode.h"

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fcntl.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace
{
std::atomic<int> InjectFailureCountdown{ -1 };
std::atomic<int> CrashCountdown{ -1 };
std::atomic<unsigned long> TempCounter{ 0 };

std::string ParentFolder(const std::string& path)
{
  std::string parent = fs::path(path).parent_path().string();
  return parent.empty() ? std::string(".") : parent;
}

bool SyncPath(const std::string& path, bool directory)
{
  int fd = ::open(path.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0)
  {
    return false;
  }
  bool ok = ::fsync(fd) == 0 || errno == EINVAL; // some file systems cannot sync folders
  ::close(fd);
  return ok;
}
} // namespace

vtkMRMLAtomicFileSet::~vtkMRMLAtomicFileSet()
{
  this->Abort();
}

std::string vtkMRMLAtomicFileSet::Stage(const std::string& finalPath)
{
  fs::path p(finalPath);
  std::string ext = vtkMRMLStorageNode::GetLowercaseExtension(finalPath);
  std::string base = p.filename().string();
  std::string stem = base.size() > ext.size() ? base.substr(0, base.size() - ext.size()) : base;
  // Keep the original spelling of the extension (as found in the file name).
  std::string originalExt = base.substr(stem.size());
  std::string tmpName = "." + stem + ".lapnav-tmp" + std::to_string(::getpid()) + "-" + std::to_string(TempCounter++) + originalExt;
  std::string tmp = (p.parent_path() / tmpName).string();
  this->Staged.emplace_back(tmp, finalPath);
  return tmp;
}

bool vtkMRMLAtomicFileSet::Commit(std::string& error, const std::string& journalPath)
{
  for (const auto& s : this->Staged)
  {
    std::error_code ec;
    if (!fs::exists(s.first, ec))
    {
      error = "'" + s.second + "': the temporary file was not written";
      this->Abort();
      return false;
    }
    if (!fs::is_directory(s.first, ec))
    {
      SyncPath(s.first, false);
    }
  }
  if (!journalPath.empty())
  {
    std::string journal;
    for (const auto& s : this->Staged)
    {
      journal += s.first + "\t" + s.second + "\n";
    }
    std::string journalTmp = journalPath + ".tmp";
    if (!WriteTextFile(journalTmp, journal, error))
    {
      this->Abort();
      return false;
    }
    std::error_code ec;
    fs::rename(journalTmp, journalPath, ec);
    if (ec)
    {
      error = "'" + journalPath + "': cannot write the save journal: " + ec.message();
      fs::remove(journalTmp, ec);
      this->Abort();
      return false;
    }
    SyncPath(ParentFolder(journalPath), true);
  }
  for (const auto& s : this->Staged)
  {
    CrashPoint();
    std::error_code ec;
    fs::rename(s.first, s.second, ec);
    if (ec)
    {
      error = "'" + s.second + "': cannot replace the file: " + ec.message();
      if (!journalPath.empty())
      {
        // Some files may already be renamed: the journal lets the next load finish the job.
        this->Staged.clear();
        return false;
      }
      this->Abort();
      return false;
    }
    SyncPath(ParentFolder(s.second), true);
  }
  this->Staged.clear();
  if (!journalPath.empty())
  {
    std::error_code ec;
    fs::remove(journalPath, ec);
    SyncPath(ParentFolder(journalPath), true);
  }
  return true;
}

bool vtkMRMLAtomicFileSet::RecoverJournal(const std::string& journalPath, std::string& error)
{
  std::error_code ec;
  if (!fs::exists(journalPath, ec))
  {
    return true;
  }
  FILE* f = std::fopen(journalPath.c_str(), "rb");
  if (!f)
  {
    error = "'" + journalPath + "': cannot read the save journal";
    return false;
  }
  std::string content;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0)
  {
    content.append(buf, n);
  }
  std::fclose(f);
  size_t pos = 0;
  while (pos < content.size())
  {
    size_t eol = content.find('\n', pos);
    if (eol == std::string::npos)
    {
      error = "'" + journalPath + "': truncated save journal";
      return false;
    }
    std::string line = content.substr(pos, eol - pos);
    pos = eol + 1;
    size_t tab = line.find('\t');
    if (tab == std::string::npos)
    {
      error = "'" + journalPath + "': malformed save journal line";
      return false;
    }
    std::string tmp = line.substr(0, tab);
    std::string final = line.substr(tab + 1);
    if (fs::exists(tmp, ec))
    {
      fs::rename(tmp, final, ec);
      if (ec)
      {
        error = "'" + final + "': cannot complete the interrupted save: " + ec.message();
        return false;
      }
    }
  }
  fs::remove(journalPath, ec);
  return true;
}

void vtkMRMLAtomicFileSet::Abort()
{
  for (const auto& s : this->Staged)
  {
    std::error_code ec;
    fs::remove_all(s.first, ec);
  }
  this->Staged.clear();
}

bool vtkMRMLAtomicFileSet::WriteTextFile(const std::string& path, const std::string& content, std::string& error)
{
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f)
  {
    error = "'" + path + "': cannot open for writing: " + std::strerror(errno);
    return false;
  }
  size_t written = std::fwrite(content.data(), 1, content.size(), f);
  bool ok = written == content.size() && std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  int savedErrno = errno;
  ok = (std::fclose(f) == 0) && ok;
  if (!ok)
  {
    error = "'" + path + "': write failed: " + std::strerror(savedErrno);
  }
  return ok;
}

void vtkMRMLAtomicFileSet::SetInjectWriteFailureAfter(int n)
{
  InjectFailureCountdown = n;
}

bool vtkMRMLAtomicFileSet::ShouldInjectWriteFailure()
{
  int n = InjectFailureCountdown.load();
  if (n < 0)
  {
    return false;
  }
  InjectFailureCountdown = n - 1;
  return n == 0;
}

void vtkMRMLAtomicFileSet::SetCrashAfter(int n)
{
  CrashCountdown = n;
}

void vtkMRMLAtomicFileSet::CrashPoint()
{
  int n = CrashCountdown.load();
  if (n < 0)
  {
    return;
  }
  CrashCountdown = n - 1;
  if (n == 0)
  {
    std::raise(SIGKILL);
  }
}
