#include "vtkMRMLStorageNode.h"

#include "vtkMRMLAtomicFile.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLXMLHelpers.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>

namespace fs = std::filesystem;

namespace
{
// Slicer writes data file names URL-encoded in scene files (space as %20 ...).
std::string URLEncode(const std::string& s)
{
  std::string out;
  for (unsigned char c : s)
  {
    if (c == '%' || c == ' ' || c == '\'' || c == '"' || c == '<' || c == '>' || c < 0x20)
    {
      char buf[4];
      std::snprintf(buf, sizeof(buf), "%%%02X", c);
      out += buf;
    }
    else
    {
      out += static_cast<char>(c);
    }
  }
  return out;
}

std::string URLDecode(const std::string& s)
{
  std::string out;
  for (size_t i = 0; i < s.size(); ++i)
  {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
      std::isxdigit(static_cast<unsigned char>(s[i + 2])))
    {
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    }
    else
    {
      out += s[i];
    }
  }
  return out;
}
} // namespace

void vtkMRMLStorageNode::SetFileName(const std::string& fileName)
{
  if (this->FileName == fileName)
  {
    return;
  }
  this->FileName = fileName;
  this->Modified();
}

std::string vtkMRMLStorageNode::GetAbsoluteFilePath() const
{
  if (this->FileName.empty())
  {
    return "";
  }
  fs::path p(this->FileName);
  if (p.is_absolute() || !this->Scene || this->Scene->GetRootDirectory().empty())
  {
    return p.lexically_normal().string();
  }
  return (fs::path(this->Scene->GetRootDirectory()) / p).lexically_normal().string();
}

bool vtkMRMLStorageNode::ReadData(vtkMRMLNode* node)
{
  return this->ReadDataFromPath(node, this->GetAbsoluteFilePath());
}

bool vtkMRMLStorageNode::ReadDataFromPath(vtkMRMLNode* node, const std::string& path)
{
  this->ErrorMessage.clear();
  if (!node || !this->CanReadInReferenceNode(node))
  {
    this->ErrorMessage = std::string(this->GetClassName()) + " cannot store a " + (node ? node->GetClassName() : "null node");
    return false;
  }
  if (path.empty())
  {
    this->ErrorMessage = std::string("no file name set for node '") + (node->GetName() ? node->GetName() : "") + "'";
    return false;
  }
  std::error_code ec;
  if (!fs::exists(path, ec))
  {
    this->ErrorMessage = "'" + path + "': file does not exist";
    return false;
  }
  if (!this->SupportsReadingFile(path) && !fs::is_directory(path, ec))
  {
    this->ErrorMessage = "'" + path + "': " + this->GetClassName() + " does not read files of type '" +
      GetLowercaseExtension(path) + "'";
    return false;
  }
  try
  {
    if (!this->ReadDataInternal(node, path))
    {
      if (this->ErrorMessage.empty())
      {
        this->ErrorMessage = "failed to read";
      }
      this->ErrorMessage = "'" + path + "': " + this->ErrorMessage;
      return false;
    }
  }
  catch (const std::exception& e)
  {
    this->ErrorMessage = "'" + path + "': " + e.what();
    return false;
  }
  return true;
}

bool vtkMRMLStorageNode::WriteData(vtkMRMLNode* node)
{
  this->ErrorMessage.clear();
  std::string path = this->GetAbsoluteFilePath();
  if (path.empty())
  {
    this->ErrorMessage = "no file name set";
    return false;
  }
  vtkMRMLAtomicFileSet files;
  std::string tmp = files.Stage(path);
  if (!this->WriteDataToPath(node, tmp))
  {
    std::string message = this->ErrorMessage;
    files.Abort();
    this->ErrorMessage = message;
    return false;
  }
  std::string error;
  if (!files.Commit(error))
  {
    this->ErrorMessage = error;
    return false;
  }
  return true;
}

bool vtkMRMLStorageNode::WriteDataToPath(vtkMRMLNode* node, const std::string& path)
{
  this->ErrorMessage.clear();
  if (!node || !this->CanReadInReferenceNode(node))
  {
    this->ErrorMessage = std::string(this->GetClassName()) + " cannot store a " + (node ? node->GetClassName() : "null node");
    return false;
  }
  // The staged temporary name keeps the final extension, so checking `path` is enough.
  if (!this->SupportsWritingFile(path))
  {
    this->ErrorMessage = "'" + path + "': " + this->GetClassName() + " does not write files of type '" +
      GetLowercaseExtension(path) + "'";
    return false;
  }
  try
  {
    if (vtkMRMLAtomicFileSet::ShouldInjectWriteFailure())
    {
      this->ErrorMessage = "'" + path + "': injected write failure (test hook)";
      return false;
    }
    if (!this->WriteDataInternal(node, path))
    {
      if (this->ErrorMessage.empty())
      {
        this->ErrorMessage = "failed to write";
      }
      this->ErrorMessage = "'" + path + "': " + this->ErrorMessage;
      return false;
    }
  }
  catch (const std::exception& e)
  {
    this->ErrorMessage = "'" + path + "': " + e.what();
    return false;
  }
  return true;
}

std::string vtkMRMLStorageNode::GetDefaultWriteFileExtension() const
{
  std::vector<std::string> exts = this->GetSupportedWriteFileExtensions();
  return exts.empty() ? std::string() : exts.front();
}

bool vtkMRMLStorageNode::SupportsReadingFile(const std::string& path) const
{
  return !MatchExtension(path, this->GetSupportedReadFileExtensions()).empty();
}

bool vtkMRMLStorageNode::SupportsWritingFile(const std::string& path) const
{
  return !MatchExtension(path, this->GetSupportedWriteFileExtensions()).empty();
}

std::string vtkMRMLStorageNode::MatchExtension(const std::string& path, const std::vector<std::string>& candidates)
{
  std::string lower = path;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  std::string best;
  for (const std::string& ext : candidates)
  {
    if (lower.size() >= ext.size() && lower.compare(lower.size() - ext.size(), ext.size(), ext) == 0 &&
      ext.size() > best.size())
    {
      best = ext;
    }
  }
  return best;
}

std::string vtkMRMLStorageNode::GetLowercaseExtension(const std::string& path)
{
  static const std::vector<std::string> compound = { ".nii.gz", ".mrk.json", ".seg.nrrd", ".seg.nhdr", ".igs.mha", ".igs.nrrd",
    ".tar.gz" };
  std::string m = MatchExtension(path, compound);
  if (!m.empty())
  {
    return m;
  }
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

void vtkMRMLStorageNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "fileName"))
    {
      this->FileName = URLDecode(a[1]);
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLStorageNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  mrmlxml::WriteAttribute(of, indent, "fileName", URLEncode(this->FileName));
}

void vtkMRMLStorageNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLStorageNode::SafeDownCast(node))
  {
    this->FileName = other->FileName;
  }
  this->EndModify(wasModifying);
}

void vtkMRMLStorageNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FileName: " << this->FileName << "\n";
}
