// Saving never loses data: an injected write failure or a process killed in
// the middle of a save leaves the previous scene on disk intact, and the
// scene bundle (.mrb) round trip. A small text node with its own storage node
// keeps these tests independent of the real data formats.
#include "MRMLTestUtilities.h"

#include "vtkMRMLAtomicFile.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLStorableNode.h"
#include "vtkMRMLStorageNode.h"

#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>

#include <gtest/gtest.h>

#include <zip.h>

#include <filesystem>
#include <stdexcept>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;

class vtkMRMLTestTextNode : public vtkMRMLStorableNode
{
public:
  static vtkMRMLTestTextNode* New();
  vtkTypeMacro(vtkMRMLTestTextNode, vtkMRMLStorableNode);
  vtkMRMLNode* CreateNodeInstance() override { return vtkMRMLTestTextNode::New(); }
  const char* GetNodeTagName() override { return "TestText"; }
  std::string GetDefaultStorageNodeClassName() const override { return "vtkMRMLTestTextStorageNode"; }
  std::string Text;
};
vtkStandardNewMacro(vtkMRMLTestTextNode);

class vtkMRMLTestTextStorageNode : public vtkMRMLStorageNode
{
public:
  static vtkMRMLTestTextStorageNode* New();
  vtkTypeMacro(vtkMRMLTestTextStorageNode, vtkMRMLStorageNode);
  vtkMRMLNode* CreateNodeInstance() override { return vtkMRMLTestTextStorageNode::New(); }
  const char* GetNodeTagName() override { return "TestTextStorage"; }
  bool CanReadInReferenceNode(vtkMRMLNode* node) override { return vtkMRMLTestTextNode::SafeDownCast(node) != nullptr; }
  std::vector<std::string> GetSupportedReadFileExtensions() const override { return { ".txt" }; }
  std::vector<std::string> GetSupportedWriteFileExtensions() const override { return { ".txt" }; }

protected:
  bool ReadDataInternal(vtkMRMLNode* node, const std::string& path) override
  {
    std::string text = mrmltest::ReadFile(path);
    if (text.rfind("TEXT:", 0) != 0)
    {
      throw std::runtime_error("missing TEXT: header");
    }
    vtkMRMLTestTextNode::SafeDownCast(node)->Text = text.substr(5);
    return true;
  }
  bool WriteDataInternal(vtkMRMLNode* node, const std::string& path) override
  {
    std::string error;
    if (!vtkMRMLAtomicFileSet::WriteTextFile(path, "TEXT:" + vtkMRMLTestTextNode::SafeDownCast(node)->Text, error))
    {
      this->SetErrorMessage(error);
      return false;
    }
    return true;
  }
};
vtkStandardNewMacro(vtkMRMLTestTextStorageNode);

namespace
{
void RegisterTestClasses()
{
  static bool done = false;
  if (!done)
  {
    vtkNew<vtkMRMLTestTextNode> a;
    vtkNew<vtkMRMLTestTextStorageNode> b;
    vtkMRMLScene::RegisterNodeClass(a);
    vtkMRMLScene::RegisterNodeClass(b);
    done = true;
  }
}

// A scene with three text nodes and a transform, saved as version `tag`.
void Fill(vtkMRMLScene* scene, const std::string& tag)
{
  for (const char* name : { "alpha", "beta", "gamma" })
  {
    vtkNew<vtkMRMLTestTextNode> n;
    n->SetName(name);
    n->Text = std::string(name) + " " + tag;
    scene->AddNode(n);
  }
  vtkNew<vtkMRMLLinearTransformNode> t;
  t->SetName("T");
  t->SetAttribute("version", tag);
  scene->AddNode(t);
}

// What a fresh scene reads from `file`: each text node's text, and the transform's version.
std::map<std::string, std::string> Snapshot(const std::string& file)
{
  vtkNew<vtkMRMLScene> scene;
  if (!scene->Connect(file))
  {
    return { { "error", scene->GetErrorMessage() } };
  }
  std::map<std::string, std::string> out;
  for (vtkMRMLNode* n : scene->GetNodesByClass("vtkMRMLTestTextNode"))
  {
    out[n->GetName()] = vtkMRMLTestTextNode::SafeDownCast(n)->Text;
  }
  if (vtkMRMLNode* t = scene->GetFirstNodeByName("T"))
  {
    out["T"] = t->GetAttribute("version") ? t->GetAttribute("version") : "";
  }
  return out;
}

std::map<std::string, std::string> Expected(const std::string& tag)
{
  return { { "alpha", "alpha " + tag }, { "beta", "beta " + tag }, { "gamma", "gamma " + tag }, { "T", tag } };
}

int TemporaryFilesIn(const std::string& dir)
{
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir))
  {
    n += e.path().filename().string().find(".lapnav-tmp") != std::string::npos;
  }
  return n;
}
} // namespace

TEST(AtomicSave, InjectedWriteFailureLeavesTheOldSceneIntact)
{
  RegisterTestClasses();
  mrmltest::TemporaryDirectory dir;
  std::string file = dir.File("scene.mrml");
  {
    vtkNew<vtkMRMLScene> v1;
    Fill(v1, "v1");
    ASSERT_TRUE(v1->Commit(file)) << v1->GetErrorMessage();
  }
  ASSERT_EQ(Snapshot(file), Expected("v1"));
  // Fail the first, the middle and the last data file of a second save.
  for (int failAt = 0; failAt < 3; ++failAt)
  {
    SCOPED_TRACE(failAt);
    vtkNew<vtkMRMLScene> v2;
    Fill(v2, "v2");
    int before = v2->GetNumberOfNodes();
    vtkMRMLAtomicFileSet::SetInjectWriteFailureAfter(failAt);
    EXPECT_FALSE(v2->Commit(file));
    vtkMRMLAtomicFileSet::SetInjectWriteFailureAfter(-1);
    EXPECT_NE(v2->GetErrorMessage().find("injected write failure"), std::string::npos) << v2->GetErrorMessage();
    EXPECT_NE(v2->GetErrorMessage().find("not changed"), std::string::npos);
    EXPECT_EQ(Snapshot(file), Expected("v1"));
    EXPECT_EQ(TemporaryFilesIn(dir.Path()), 0);
    // The failed save added no storage nodes of its own.
    EXPECT_EQ(v2->GetNumberOfNodes(), before);
  }
}

TEST(AtomicSave, ProcessKilledHalfWayThroughASaveLosesNothing)
{
  RegisterTestClasses();
  // Crash points fall between the data files, after the scene file and between
  // the renames: a reader finds either the whole old scene or the whole new one.
  for (int crashAt = 0; crashAt < 9; ++crashAt)
  {
    SCOPED_TRACE(crashAt);
    mrmltest::TemporaryDirectory dir;
    std::string file = dir.File("scene.mrml");
    {
      vtkNew<vtkMRMLScene> v1;
      Fill(v1, "v1");
      ASSERT_TRUE(v1->Commit(file));
    }
    pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0)
    {
      vtkNew<vtkMRMLScene> v2;
      Fill(v2, "v2");
      vtkMRMLAtomicFileSet::SetCrashAfter(crashAt);
      bool ok = v2->Commit(file);
      _exit(ok ? 0 : 3);
    }
    int status = 0;
    waitpid(child, &status, 0);
    bool killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
    std::map<std::string, std::string> seen = Snapshot(file);
    if (killed)
    {
      EXPECT_TRUE(seen == Expected("v1") || seen == Expected("v2")) << "a mixture was read after a crash";
    }
    else
    {
      // Past the last crash point the save completes.
      EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
      EXPECT_EQ(seen, Expected("v2"));
    }
    EXPECT_FALSE(fs::exists(file + ".lapnav-journal"));
  }
}

TEST(SceneBundle, RoundTripThroughMRB)
{
  RegisterTestClasses();
  mrmltest::TemporaryDirectory dir;
  std::string bundle = dir.File("case 01.mrb");
  vtkNew<vtkMRMLScene> scene;
  Fill(scene, "bundled");
  ASSERT_TRUE(scene->Commit(bundle)) << scene->GetErrorMessage();
  EXPECT_TRUE(fs::exists(bundle));
  // Only the bundle is left beside it.
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir.Path()))
  {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
  EXPECT_EQ(Snapshot(bundle), Expected("bundled"));

  // The scene can be saved again as a plain scene after a bundle save.
  std::string plain = dir.File("plain/scene.mrml");
  ASSERT_TRUE(scene->Commit(plain)) << scene->GetErrorMessage();
  EXPECT_EQ(Snapshot(plain), Expected("bundled"));
}

TEST(SceneBundle, CorruptOrHostileBundlesAreRefused)
{
  RegisterTestClasses();
  mrmltest::TemporaryDirectory dir;
  std::string notZip = dir.File("junk.mrb");
  mrmltest::WriteFile(notZip, "this is not a zip file");
  vtkNew<vtkMRMLScene> scene;
  EXPECT_FALSE(scene->Connect(notZip));
  EXPECT_NE(scene->GetErrorMessage().find("not a readable .mrb"), std::string::npos) << scene->GetErrorMessage();

  // An entry that climbs out of the extraction folder.
  std::string evil = dir.File("evil.mrb");
  int err = 0;
  zip_t* z = zip_open(evil.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  ASSERT_NE(z, nullptr);
  static const char payload[] = "<MRML></MRML>";
  zip_source_t* src = zip_source_buffer(z, payload, sizeof(payload) - 1, 0);
  ASSERT_GE(zip_file_add(z, "../../escaped.mrml", src, ZIP_FL_OVERWRITE), 0);
  ASSERT_EQ(zip_close(z), 0);
  EXPECT_FALSE(scene->Connect(evil));
  EXPECT_NE(scene->GetErrorMessage().find("points outside the bundle"), std::string::npos) << scene->GetErrorMessage();

  // A bundle without a scene file.
  std::string empty = dir.File("empty.mrb");
  z = zip_open(empty.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  src = zip_source_buffer(z, payload, sizeof(payload) - 1, 0);
  ASSERT_GE(zip_file_add(z, "readme.txt", src, ZIP_FL_OVERWRITE), 0);
  ASSERT_EQ(zip_close(z), 0);
  EXPECT_FALSE(scene->Connect(empty));
  EXPECT_NE(scene->GetErrorMessage().find("no .mrml scene file"), std::string::npos) << scene->GetErrorMessage();
  EXPECT_EQ(scene->GetNumberOfNodes(), 0);
}

TEST(SceneFile, DataFileNamesAreURLEncodedAsInSlicer)
{
  RegisterTestClasses();
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLTestTextNode> n;
  n->SetName("left kidney 50%");
  n->Text = "x";
  scene->AddNode(n);
  std::string file = dir.File("scene.mrml");
  ASSERT_TRUE(scene->Commit(file)) << scene->GetErrorMessage();
  std::string xml = mrmltest::ReadFile(file);
  // Spaces in file names are sanitised away, '%' too; a hand-made Slicer name is decoded.
  EXPECT_EQ(xml.find("fileName=\"left kidney"), std::string::npos);
  std::string text = mrmltest::ReadFile(file);
  mrmltest::WriteFile(dir.File("my data.txt"), "TEXT:spaced");
  size_t p = text.find("fileName=\"");
  ASSERT_NE(p, std::string::npos);
  size_t q = text.find('"', p + 10);
  text.replace(p, q - p + 1, "fileName=\"my%20data.txt\"");
  mrmltest::WriteFile(file, text);
  EXPECT_EQ(Snapshot(file)["left kidney 50%"], "spaced");
}

TEST(Scene, SetIDKeepsLookupAndReferencesInStep)
{
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLLinearTransformNode> a;
  vtkNew<vtkMRMLLinearTransformNode> b;
  scene->AddNode(a);
  scene->AddNode(b);
  b->SetAndObserveTransformNodeID(a->GetID());
  std::string old = a->GetID();
  a->SetID("TrackerToRas");
  EXPECT_EQ(scene->GetNodeByID("TrackerToRas"), a.GetPointer());
  EXPECT_EQ(scene->GetNodeByID(old), nullptr);
  EXPECT_EQ(b->GetParentTransformNode(), a.GetPointer());
}

TEST(AtomicSave, ACopiedNodeSharingItsSourcesStorageNodeKeepsBothDataSets)
{
  RegisterTestClasses();
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLTestTextNode> source;
  source->SetName("source");
  source->Text = "original";
  scene->AddNode(source);
  std::string file = dir.File("scene.mrml");
  ASSERT_TRUE(scene->Commit(file)) << scene->GetErrorMessage();
  // Copy keeps the references, the storage node among them.
  vtkNew<vtkMRMLTestTextNode> copy;
  copy->Copy(source);
  copy->SetName("copy");
  copy->Text = "edited copy";
  scene->AddNode(copy);
  ASSERT_STREQ(copy->GetNodeReferenceID("storage"), source->GetNodeReferenceID("storage"));
  ASSERT_TRUE(scene->Commit(file)) << scene->GetErrorMessage();
  std::map<std::string, std::string> seen = Snapshot(file);
  EXPECT_EQ(seen["source"], "original");
  EXPECT_EQ(seen["copy"], "edited copy");
}
