// Medical Reality Bundle (.mrb): a zip archive holding one scene folder
// (<name>/<name>.mrml and its data files), as 3D Slicer writes and reads it.
// libzip (Debian's libzip-dev) does the zip work; it checks archive
// consistency, which a hand-written reader would have to re-learn.
#include "vtkMRMLScene.h"

#include "vtkMRMLAtomicFile.h"
#include "vtkMRMLStorageNode.h"

#include <zip.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <vector>

namespace fs = std::filesystem;

namespace
{
// Limits against archive bombs: a scene bundle is a few hundred MiB at most.
constexpr zip_uint64_t MaximumEntrySize = zip_uint64_t(4) << 30;
constexpr zip_uint64_t MaximumTotalSize = zip_uint64_t(8) << 30;
constexpr zip_int64_t MaximumEntries = 100000;

class ScratchFolder
{
public:
  ScratchFolder()
  {
    std::random_device rd;
    this->Path = fs::temp_directory_path() / ("lapnav-mrb-" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(this->Path);
  }
  ~ScratchFolder()
  {
    std::error_code ec;
    fs::remove_all(this->Path, ec);
  }
  fs::path Path;
};

std::string ZipError(zip_t* archive)
{
  return archive ? zip_strerror(archive) : "unknown zip error";
}

// Entry names must stay inside the extraction folder.
bool IsSafeEntryName(const std::string& name)
{
  if (name.empty() || name[0] == '/' || name[0] == '\\' || name.find(':') != std::string::npos)
  {
    return false;
  }
  for (const auto& part : fs::path(name))
  {
    if (part == "..")
    {
      return false;
    }
  }
  return true;
}

void Extract(const std::string& bundle, const fs::path& into)
{
  int errorCode = 0;
  zip_t* archive = zip_open(bundle.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &errorCode);
  if (!archive)
  {
    zip_error_t error;
    zip_error_init_with_code(&error, errorCode);
    std::string message = zip_error_strerror(&error);
    zip_error_fini(&error);
    throw std::runtime_error("'" + bundle + "': not a readable .mrb (zip) bundle: " + message);
  }
  struct Closer
  {
    zip_t* A;
    ~Closer() { zip_discard(A); }
  } closer{ archive };

  zip_int64_t count = zip_get_num_entries(archive, 0);
  if (count < 0 || count > MaximumEntries)
  {
    throw std::runtime_error("'" + bundle + "': implausible number of entries in the bundle");
  }
  zip_uint64_t total = 0;
  std::vector<char> buffer(1 << 16);
  for (zip_int64_t i = 0; i < count; ++i)
  {
    zip_stat_t st;
    if (zip_stat_index(archive, static_cast<zip_uint64_t>(i), 0, &st) != 0 || !(st.valid & ZIP_STAT_NAME))
    {
      throw std::runtime_error("'" + bundle + "': entry " + std::to_string(i) + ": " + ZipError(archive));
    }
    std::string name = st.name;
    if (!IsSafeEntryName(name))
    {
      throw std::runtime_error("'" + bundle + "': entry name '" + name + "' points outside the bundle");
    }
    fs::path target = into / name;
    if (name.back() == '/')
    {
      fs::create_directories(target);
      continue;
    }
    if ((st.valid & ZIP_STAT_SIZE) && (st.size > MaximumEntrySize || (total += st.size) > MaximumTotalSize))
    {
      throw std::runtime_error("'" + bundle + "': entry '" + name + "' is too large to extract");
    }
    fs::create_directories(target.parent_path());
    zip_file_t* file = zip_fopen_index(archive, static_cast<zip_uint64_t>(i), 0);
    if (!file)
    {
      throw std::runtime_error("'" + bundle + "': cannot open entry '" + name + "': " + ZipError(archive));
    }
    std::ofstream out(target, std::ios::binary);
    zip_uint64_t written = 0;
    zip_int64_t n;
    while ((n = zip_fread(file, buffer.data(), buffer.size())) > 0)
    {
      written += static_cast<zip_uint64_t>(n);
      if (written > MaximumEntrySize)
      {
        zip_fclose(file);
        throw std::runtime_error("'" + bundle + "': entry '" + name + "' is larger than it says");
      }
      out.write(buffer.data(), n);
    }
    std::string readError = n < 0 ? zip_file_strerror(file) : "";
    zip_fclose(file);
    if (n < 0)
    {
      throw std::runtime_error("'" + bundle + "': entry '" + name + "' is corrupt: " + readError);
    }
    if (!out)
    {
      throw std::runtime_error("'" + bundle + "': cannot extract '" + name + "'");
    }
  }
}

// The scene file of an extracted bundle: the shallowest .mrml.
fs::path FindSceneFile(const fs::path& folder)
{
  fs::path best;
  size_t bestDepth = 0;
  for (const auto& entry : fs::recursive_directory_iterator(folder))
  {
    if (entry.is_regular_file() && vtkMRMLStorageNode::GetLowercaseExtension(entry.path().string()) == ".mrml")
    {
      size_t depth = static_cast<size_t>(std::distance(entry.path().begin(), entry.path().end()));
      if (best.empty() || depth < bestDepth)
      {
        best = entry.path();
        bestDepth = depth;
      }
    }
  }
  return best;
}

void Compress(const fs::path& folder, const std::string& archivePath)
{
  int errorCode = 0;
  zip_t* archive = zip_open(archivePath.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &errorCode);
  if (!archive)
  {
    throw std::runtime_error("'" + archivePath + "': cannot create the bundle");
  }
  for (const auto& entry : fs::recursive_directory_iterator(folder))
  {
    std::string name = fs::relative(entry.path(), folder.parent_path()).generic_string();
    if (entry.is_directory())
    {
      if (zip_dir_add(archive, name.c_str(), ZIP_FL_ENC_UTF_8) < 0)
      {
        std::string message = ZipError(archive);
        zip_discard(archive);
        throw std::runtime_error("'" + archivePath + "': " + message);
      }
      continue;
    }
    zip_source_t* source = zip_source_file(archive, entry.path().c_str(), 0, -1);
    if (!source || zip_file_add(archive, name.c_str(), source, ZIP_FL_ENC_UTF_8 | ZIP_FL_OVERWRITE) < 0)
    {
      if (source)
      {
        zip_source_free(source);
      }
      std::string message = ZipError(archive);
      zip_discard(archive);
      throw std::runtime_error("'" + archivePath + "': cannot add '" + name + "': " + message);
    }
  }
  if (zip_close(archive) != 0)
  {
    std::string message = ZipError(archive);
    zip_discard(archive);
    throw std::runtime_error("'" + archivePath + "': cannot write the bundle: " + message);
  }
}
} // namespace

bool vtkMRMLScene::CommitBundle(const std::string& fileName)
{
  fs::path bundle = fs::absolute(fileName).lexically_normal();
  std::string sceneName = bundle.stem().string();
  // Saving through a scratch folder moves file names and root there: put
  // them back if the bundle cannot be written.
  std::string oldURL = this->URL;
  std::string oldRoot = this->RootDirectory;
  std::vector<std::pair<vtkMRMLStorageNode*, std::string>> oldNames;
  for (vtkMRMLNode* n : this->GetNodesByClass("vtkMRMLStorageNode"))
  {
    auto* storage = vtkMRMLStorageNode::SafeDownCast(n);
    oldNames.emplace_back(storage, storage->GetFileName());
  }
  auto restore = [&]() {
    for (auto& o : oldNames)
    {
      if (this->IsNodePresent(o.first))
      {
        o.first->SetFileName(o.second);
      }
    }
    this->URL = oldURL;
    this->RootDirectory = oldRoot;
  };
  try
  {
    ScratchFolder scratch;
    fs::path sceneFolder = scratch.Path / sceneName;
    fs::create_directories(sceneFolder);
    if (!this->CommitMRML((sceneFolder / (sceneName + ".mrml")).string()))
    {
      return false;
    }
    vtkMRMLAtomicFileSet files;
    std::string tmp = files.Stage(bundle.string());
    Compress(sceneFolder, tmp);
    std::string error;
    if (!files.Commit(error))
    {
      restore();
      this->ErrorMessage = error;
      return false;
    }
  }
  catch (const std::exception& e)
  {
    restore();
    this->ErrorMessage = e.what();
    return false;
  }
  // The data now live in the bundle: file names relative to its folder, so a
  // later save writes them beside whatever scene file it is given.
  for (vtkMRMLNode* n : this->GetNodesByClass("vtkMRMLStorageNode"))
  {
    auto* storage = vtkMRMLStorageNode::SafeDownCast(n);
    storage->SetFileName(fs::path(storage->GetFileName()).filename().string());
  }
  this->URL = bundle.string();
  this->RootDirectory = bundle.parent_path().string();
  return true;
}

bool vtkMRMLScene::ConnectBundle(const std::string& fileName, bool replace)
{
  fs::path bundle = fs::absolute(fileName).lexically_normal();
  try
  {
    ScratchFolder scratch;
    Extract(bundle.string(), scratch.Path);
    fs::path sceneFile = FindSceneFile(scratch.Path);
    if (sceneFile.empty())
    {
      this->ErrorMessage = "'" + fileName + "': the bundle holds no .mrml scene file";
      return false;
    }
    vtkNew<vtkMRMLScene> loaded;
    try
    {
      loaded->ReadSceneFile(sceneFile.string());
    }
    catch (const std::exception& e)
    {
      // Name the bundle and the file inside it, not the scratch folder.
      std::string what = e.what();
      std::string scratchPrefix = sceneFile.parent_path().string() + "/";
      for (size_t p; (p = what.find(scratchPrefix)) != std::string::npos;)
      {
        what.replace(p, scratchPrefix.size(), fileName + "!");
      }
      this->ErrorMessage = what;
      return false;
    }
    for (vtkMRMLNode* n : loaded->GetNodesByClass("vtkMRMLStorageNode"))
    {
      auto* storage = vtkMRMLStorageNode::SafeDownCast(n);
      storage->SetFileName(fs::path(storage->GetFileName()).filename().string());
    }
    if (replace)
    {
      this->Clear();
    }
    this->LoadWarnings = loaded->LoadWarnings;
    this->InvokeEvent(StartImportEvent);
    this->MoveNodesFrom(loaded);
    if (replace || this->URL.empty())
    {
      this->URL = bundle.string();
      this->RootDirectory = bundle.parent_path().string();
    }
    this->InvokeEvent(EndImportEvent);
  }
  catch (const std::exception& e)
  {
    this->ErrorMessage = e.what();
    return false;
  }
  return true;
}
