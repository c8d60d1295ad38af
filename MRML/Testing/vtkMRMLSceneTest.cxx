// The scene: IDs, lookup, events, references, the transform hierarchy and
// `.mrml` reading and writing of the core nodes.
#include "MRMLTestUtilities.h"

#include "vtkMRMLAtomicFile.h"
#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLScene.h"

#include <vtkCallbackCommand.h>
#include <vtkGeneralTransform.h>
#include <vtkMath.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkTransform.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <vector>

namespace
{
struct EventLog
{
  std::vector<std::pair<unsigned long, std::string>> Events;
  static void Callback(vtkObject*, unsigned long event, void* clientData, void* callData)
  {
    auto* self = static_cast<EventLog*>(clientData);
    auto* node = static_cast<vtkMRMLNode*>(callData);
    self->Events.emplace_back(event, node ? node->GetID() : "");
  }
};

vtkMRMLLinearTransformNode* AddLinear(vtkMRMLScene* scene, const char* name, double tx, double rotZ = 0)
{
  vtkNew<vtkMRMLLinearTransformNode> t;
  t->SetName(name);
  vtkNew<vtkTransform> tr;
  tr->Translate(tx, 0, 0);
  tr->RotateZ(rotZ);
  t->SetMatrixTransformToParent(tr->GetMatrix());
  scene->AddNode(t);
  return t;
}
} // namespace

TEST(Scene, UniqueIDsAndLookup)
{
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLLinearTransformNode> a;
  vtkNew<vtkMRMLLinearTransformNode> b;
  scene->AddNode(a);
  scene->AddNode(b);
  EXPECT_STRNE(a->GetID(), b->GetID());
  EXPECT_EQ(scene->GetNodeByID(a->GetID()), a.GetPointer());
  EXPECT_EQ(scene->GetNumberOfNodes(), 2);
  // Unnamed nodes get distinct names after their tag.
  EXPECT_STRNE(a->GetName(), b->GetName());
  EXPECT_EQ(scene->GetNodesByClass("vtkMRMLTransformNode").size(), 2u);
  EXPECT_EQ(scene->GetNodesByClass("vtkMRMLDisplayNode").size(), 0u);
  EXPECT_EQ(scene->GetFirstNodeByName(b->GetName()), b.GetPointer());

  // A node added with a taken ID is renamed, never replacing the first.
  vtkNew<vtkMRMLLinearTransformNode> c;
  c->SetID(a->GetID());
  scene->AddNode(c);
  EXPECT_STRNE(c->GetID(), a->GetID());
  EXPECT_EQ(scene->GetNodeByID(a->GetID()), a.GetPointer());

  scene->RemoveNode(b);
  EXPECT_EQ(scene->GetNodeByID(b->GetID()), nullptr);
  EXPECT_EQ(scene->GetNumberOfNodes(), 2);
  EXPECT_EQ(b->GetScene(), nullptr);
}

TEST(Scene, CreatesNodesByClassAndTag)
{
  vtkNew<vtkMRMLScene> scene;
  EXPECT_EQ(vtkMRMLScene::GetClassNameByTag("LinearTransform"), "vtkMRMLLinearTransformNode");
  EXPECT_EQ(vtkMRMLScene::GetClassNameByTag("ModelDisplay"), "vtkMRMLModelDisplayNode");
  vtkMRMLNode* n = scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "StylusToTracker");
  ASSERT_NE(n, nullptr);
  EXPECT_STREQ(n->GetName(), "StylusToTracker");
  EXPECT_EQ(scene->AddNewNodeByClass("vtkMRMLNoSuchNode"), nullptr);
  // Names stay unique when asked for twice.
  vtkMRMLNode* m = scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "StylusToTracker");
  EXPECT_STREQ(m->GetName(), "StylusToTracker_1");
}

TEST(Scene, FiresNodeAddedAndRemoved)
{
  vtkNew<vtkMRMLScene> scene;
  EventLog log;
  vtkNew<vtkCallbackCommand> cb;
  cb->SetClientData(&log);
  cb->SetCallback(&EventLog::Callback);
  scene->AddObserver(vtkMRMLScene::NodeAddedEvent, cb);
  scene->AddObserver(vtkMRMLScene::NodeRemovedEvent, cb);
  vtkNew<vtkMRMLLinearTransformNode> a;
  scene->AddNode(a);
  scene->RemoveNode(a);
  ASSERT_EQ(log.Events.size(), 2u);
  EXPECT_EQ(log.Events[0].first, static_cast<unsigned long>(vtkMRMLScene::NodeAddedEvent));
  EXPECT_EQ(log.Events[0].second, a->GetID());
  EXPECT_EQ(log.Events[1].first, static_cast<unsigned long>(vtkMRMLScene::NodeRemovedEvent));
}

TEST(Scene, ReferencesByRoleAreClearedWhenTheTargetGoes)
{
  vtkNew<vtkMRMLScene> scene;
  auto* moving = AddLinear(scene, "moving", 0);
  auto* fixed = AddLinear(scene, "fixed", 0);
  auto* result = AddLinear(scene, "result", 0);
  result->SetNodeReferenceID("spatialRegistrationMoving", moving->GetID());
  result->AddNodeReferenceID("spatialRegistrationFixed", fixed->GetID());
  EXPECT_EQ(result->GetNodeReference("spatialRegistrationMoving"), moving);
  EXPECT_EQ(result->GetNodeReference("spatialRegistrationFixed"), fixed);
  scene->RemoveNode(fixed);
  EXPECT_EQ(result->GetNodeReferenceID("spatialRegistrationFixed"), nullptr);
  EXPECT_STREQ(result->GetNodeReferenceID("spatialRegistrationMoving"), moving->GetID());
}

TEST(TransformHierarchy, ComposesToWorldAndBetweenNodes)
{
  vtkNew<vtkMRMLScene> scene;
  auto* trackerToRas = AddLinear(scene, "TrackerToRas", 10, 90);
  auto* stylusToTracker = AddLinear(scene, "StylusToTracker", 5);
  ASSERT_TRUE(stylusToTracker->SetAndObserveTransformNodeID(trackerToRas->GetID()));

  vtkNew<vtkMatrix4x4> m;
  ASSERT_TRUE(stylusToTracker->GetMatrixTransformToWorld(m));
  // Stylus origin -> (5,0,0) in tracker -> rotate 90 about z -> (0,5,0) -> +10 x.
  double p[4] = { 0, 0, 0, 1 };
  double q[4];
  m->MultiplyPoint(p, q);
  EXPECT_NEAR(q[0], 10, 1e-12);
  EXPECT_NEAR(q[1], 5, 1e-12);
  EXPECT_NEAR(q[2], 0, 1e-12);

  vtkNew<vtkGeneralTransform> general;
  stylusToTracker->GetTransformToWorld(general);
  double g[3];
  general->TransformPoint(p, g);
  EXPECT_NEAR(g[0], 10, 1e-12);
  EXPECT_NEAR(g[1], 5, 1e-12);

  // Between nodes: stylus -> tracker is just the stylus's own transform.
  vtkNew<vtkMatrix4x4> between;
  ASSERT_TRUE(vtkMRMLTransformNode::GetMatrixTransformBetweenNodes(stylusToTracker, trackerToRas, between));
  EXPECT_NEAR(between->GetElement(0, 3), 5, 1e-12);
  EXPECT_NEAR(between->GetElement(1, 3), 0, 1e-12);
}

TEST(TransformHierarchy, RefusesCycles)
{
  vtkNew<vtkMRMLScene> scene;
  auto* a = AddLinear(scene, "a", 1);
  auto* b = AddLinear(scene, "b", 2);
  ASSERT_TRUE(b->SetAndObserveTransformNodeID(a->GetID()));
  vtkNew<vtkCallbackCommand> silence; // the refusal is also reported as a VTK error
  a->AddObserver(vtkCommand::ErrorEvent, silence);
  EXPECT_FALSE(a->SetAndObserveTransformNodeID(b->GetID()));
  EXPECT_FALSE(a->SetAndObserveTransformNodeID(a->GetID()));
  EXPECT_EQ(a->GetParentTransformNode(), nullptr);
}

TEST(TransformHierarchy, ChildHearsAChangeHighAbove)
{
  vtkNew<vtkMRMLScene> scene;
  auto* top = AddLinear(scene, "top", 1);
  auto* middle = AddLinear(scene, "middle", 2);
  auto* bottom = AddLinear(scene, "bottom", 3);
  middle->SetAndObserveTransformNodeID(top->GetID());
  bottom->SetAndObserveTransformNodeID(middle->GetID());
  EventLog log;
  vtkNew<vtkCallbackCommand> cb;
  cb->SetClientData(&log);
  cb->SetCallback([](vtkObject*, unsigned long event, void* clientData, void*) {
    static_cast<EventLog*>(clientData)->Events.emplace_back(event, "");
  });
  bottom->AddObserver(vtkMRMLTransformableNode::TransformModifiedEvent, cb);
  vtkNew<vtkMatrix4x4> m;
  m->SetElement(2, 3, 7);
  top->SetMatrixTransformToParent(m);
  EXPECT_FALSE(log.Events.empty());
  vtkNew<vtkMatrix4x4> w;
  bottom->GetMatrixTransformToWorld(w);
  EXPECT_NEAR(w->GetElement(0, 3), 5, 1e-12);
  EXPECT_NEAR(w->GetElement(2, 3), 7, 1e-12);
}

TEST(TransformHierarchy, HardeningALinearTransformKeepsWorldPosition)
{
  vtkNew<vtkMRMLScene> scene;
  auto* parent = AddLinear(scene, "parent", 4, 30);
  auto* child = AddLinear(scene, "child", 1, 10);
  child->SetAndObserveTransformNodeID(parent->GetID());
  vtkNew<vtkMatrix4x4> before;
  child->GetMatrixTransformToWorld(before);
  ASSERT_TRUE(child->HardenTransform());
  EXPECT_EQ(child->GetParentTransformNode(), nullptr);
  vtkNew<vtkMatrix4x4> after;
  child->GetMatrixTransformToWorld(after);
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      EXPECT_NEAR(before->GetElement(i, j), after->GetElement(i, j), 1e-12);
    }
  }
}

TEST(SceneFile, CoreNodesRoundTrip)
{
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  auto* parent = AddLinear(scene, "TrackerToRas", 12.5, 33);
  auto* child = AddLinear(scene, "StylusToTracker", -3.25, 7);
  child->SetAndObserveTransformNodeID(parent->GetID());
  child->SetAttribute("Tracking.Tool", "Stylus;with:odd%chars");
  child->SetDescription("a <quoted> \"description\" & more");
  vtkNew<vtkMRMLModelDisplayNode> display;
  display->SetColor(0.9, 0.2, 0.1);
  display->SetOpacity(0.35);
  display->SetVisibility(false);
  scene->AddNode(display);

  std::string file = dir.File("core.mrml");
  ASSERT_TRUE(scene->Commit(file)) << scene->GetErrorMessage();

  vtkNew<vtkMRMLScene> loaded;
  ASSERT_TRUE(loaded->Connect(file)) << loaded->GetErrorMessage();
  EXPECT_EQ(loaded->GetNumberOfNodes(), scene->GetNumberOfNodes()); // storage nodes were added by the save
  auto* lchild = vtkMRMLLinearTransformNode::SafeDownCast(loaded->GetNodeByID(child->GetID()));
  ASSERT_NE(lchild, nullptr);
  EXPECT_STREQ(lchild->GetAttribute("Tracking.Tool"), "Stylus;with:odd%chars");
  EXPECT_STREQ(lchild->GetDescription(), "a <quoted> \"description\" & more");
  ASSERT_NE(lchild->GetParentTransformNode(), nullptr);
  EXPECT_STREQ(lchild->GetParentTransformNode()->GetName(), "TrackerToRas");
  vtkNew<vtkMatrix4x4> a, b;
  child->GetMatrixTransformToWorld(a);
  lchild->GetMatrixTransformToWorld(b);
  for (int i = 0; i < 16; ++i)
  {
    // The matrix goes through the ITK file (inverted there and back, as Slicer stores it).
    EXPECT_NEAR(a->GetData()[i], b->GetData()[i], 1e-12);
  }
  auto* ldisplay = vtkMRMLModelDisplayNode::SafeDownCast(loaded->GetNodeByID(display->GetID()));
  ASSERT_NE(ldisplay, nullptr);
  EXPECT_DOUBLE_EQ(ldisplay->GetOpacity(), 0.35);
  EXPECT_DOUBLE_EQ(ldisplay->GetColor()[0], 0.9);
  EXPECT_FALSE(ldisplay->GetVisibility());
}

// A table of broken scene files: each must be refused with a message that
// names the file, the line and the problem, and leave the scene as it was.
TEST(SceneFile, BrokenFilesAreRefusedAndTheSceneIsUnchanged)
{
  struct Case
  {
    const char* Name;
    const char* Content;
    const char* ExpectedInMessage;
  };
  const Case cases[] = {
    { "bad XML", "<MRML>\n <LinearTransform id=\"a\"\n</MRML>", "XML error" },
    { "wrong root", "<Scene></Scene>", "root element" },
    { "unknown class", "<MRML>\n <Bogus id=\"x\"></Bogus>\n</MRML>", "unknown node type <Bogus>" },
    { "NaN matrix", "<MRML>\n <LinearTransform id=\"t\" matrixTransformToParent=\"nan 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\"></LinearTransform>\n</MRML>",
      "not finite" },
    { "short matrix", "<MRML>\n <LinearTransform id=\"t\" matrixTransformToParent=\"1 0 0\"></LinearTransform>\n</MRML>",
      "expected 16 numbers" },
    { "dangling reference",
      "<MRML>\n <LinearTransform id=\"t\" references=\"transform:nowhere;\"></LinearTransform>\n</MRML>",
      "not in the scene" },
    { "cycle",
      "<MRML>\n <LinearTransform id=\"a\" references=\"transform:b;\"></LinearTransform>\n"
      " <LinearTransform id=\"b\" references=\"transform:a;\"></LinearTransform>\n</MRML>",
      "cycle" },
    { "duplicate id", "<MRML>\n <LinearTransform id=\"a\"></LinearTransform>\n <LinearTransform id=\"a\"></LinearTransform>\n</MRML>",
      "used twice" },
    { "opacity out of range", "<MRML>\n <ModelDisplay id=\"d\" opacity=\"7\"></ModelDisplay>\n</MRML>", "opacity" },
    { "empty file", "", "XML error" },
  };
  mrmltest::TemporaryDirectory dir;
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Name);
    vtkNew<vtkMRMLScene> scene;
    AddLinear(scene, "keep", 1);
    std::string file = dir.File("broken.mrml");
    mrmltest::WriteFile(file, c.Content);
    EXPECT_FALSE(scene->Connect(file));
    EXPECT_NE(scene->GetErrorMessage().find("broken.mrml"), std::string::npos) << scene->GetErrorMessage();
    EXPECT_NE(scene->GetErrorMessage().find(c.ExpectedInMessage), std::string::npos) << scene->GetErrorMessage();
    ASSERT_EQ(scene->GetNumberOfNodes(), 1);
    EXPECT_STREQ(scene->GetNthNode(0)->GetName(), "keep");
  }
}

TEST(SceneFile, ErrorNamesTheLine)
{
  mrmltest::TemporaryDirectory dir;
  std::string file = dir.File("lines.mrml");
  mrmltest::WriteFile(file, "<MRML>\n <LinearTransform id=\"a\"></LinearTransform>\n\n <LinearTransform id=\"b\" "
                            "matrixTransformToParent=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 x\"></LinearTransform>\n</MRML>\n");
  vtkNew<vtkMRMLScene> scene;
  EXPECT_FALSE(scene->Connect(file));
  EXPECT_NE(scene->GetErrorMessage().find("lines.mrml:4:"), std::string::npos) << scene->GetErrorMessage();
}

TEST(SceneFile, ImportRenamesClashingIDsAndKeepsReferences)
{
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  auto* parent = AddLinear(scene, "parent", 1);
  auto* child = AddLinear(scene, "child", 2);
  child->SetAndObserveTransformNodeID(parent->GetID());
  std::string file = dir.File("a.mrml");
  ASSERT_TRUE(scene->Commit(file)) << scene->GetErrorMessage();

  ASSERT_TRUE(scene->Import(file)) << scene->GetErrorMessage();
  EXPECT_EQ(scene->GetNodesByClass("vtkMRMLTransformNode").size(), 4u);
  auto children = scene->GetNodesByName("child");
  ASSERT_EQ(children.size(), 2u);
  auto* imported = vtkMRMLLinearTransformNode::SafeDownCast(children[1]);
  ASSERT_NE(imported->GetParentTransformNode(), nullptr);
  EXPECT_NE(imported->GetParentTransformNode(), parent);
  EXPECT_STREQ(imported->GetParentTransformNode()->GetName(), "parent");
}

TEST(AtomicSave, InterruptedCommitIsRolledForwardOnLoad)
{
  // A crash during the renames leaves a journal; the next load completes it.
  mrmltest::TemporaryDirectory dir;
  std::string a = dir.File("a.txt");
  std::string b = dir.File("b.txt");
  mrmltest::WriteFile(a, "old a");
  mrmltest::WriteFile(b, "old b");
  vtkMRMLAtomicFileSet files;
  std::string ta = files.Stage(a);
  std::string tb = files.Stage(b);
  std::string error;
  ASSERT_TRUE(vtkMRMLAtomicFileSet::WriteTextFile(ta, "new a", error));
  ASSERT_TRUE(vtkMRMLAtomicFileSet::WriteTextFile(tb, "new b", error));
  // Simulate: journal written, first rename done, then the process died.
  std::string journal = dir.File("scene.mrml.lapnav-journal");
  ASSERT_TRUE(vtkMRMLAtomicFileSet::WriteTextFile(journal, ta + "\t" + a + "\n" + tb + "\t" + b + "\n", error));
  std::filesystem::rename(ta, a);
  EXPECT_EQ(mrmltest::ReadFile(a), "new a");
  EXPECT_EQ(mrmltest::ReadFile(b), "old b");
  ASSERT_TRUE(vtkMRMLAtomicFileSet::RecoverJournal(journal, error)) << error;
  EXPECT_EQ(mrmltest::ReadFile(a), "new a");
  EXPECT_EQ(mrmltest::ReadFile(b), "new b");
  EXPECT_FALSE(std::filesystem::exists(journal));
  files.Abort(); // nothing left to remove
}

TEST(SceneFile, SlicerBuiltInReferencesAndGuiNodesAreSkippedWithWarnings)
{
  // Slicer writes view state, and references its built-in colour tables
  // without writing them; such a scene loads, saying what it skipped.
  mrmltest::TemporaryDirectory dir;
  std::string file = dir.File("slicer.mrml");
  mrmltest::WriteFile(file, "<MRML version=\"Slicer5.6.1\">\n"
                            " <View id=\"vtkMRMLViewNode1\" name=\"View1\"></View>\n"
                            " <ModelDisplay id=\"d\" references=\"colorNodeID:vtkMRMLColorTableNodeGrey;view:vtkMRMLViewNode1;\"></ModelDisplay>\n"
                            "</MRML>\n");
  vtkNew<vtkMRMLScene> scene;
  ASSERT_TRUE(scene->Connect(file)) << scene->GetErrorMessage();
  EXPECT_EQ(scene->GetNumberOfNodes(), 1);
  ASSERT_EQ(scene->GetLoadWarnings().size(), 2u);
  EXPECT_NE(scene->GetLoadWarnings()[0].find("skipped <View"), std::string::npos) << scene->GetLoadWarnings()[0];
  EXPECT_NE(scene->GetLoadWarnings()[1].find("dropped reference 'colorNodeID'"), std::string::npos)
    << scene->GetLoadWarnings()[1];
  EXPECT_EQ(scene->GetNthNode(0)->GetNodeReferenceID("view"), nullptr);
}
