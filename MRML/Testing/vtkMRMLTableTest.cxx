// Tables (.tsv/.csv with Slicer's optional schema file) and parameter nodes
// (vtkMRMLScriptedModuleNode in the scene file).
#include "MRMLTestUtilities.h"

#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"
#include "vtkMRMLTableNode.h"
#include "vtkMRMLTableStorageNode.h"

#include <vtkCallbackCommand.h>
#include <vtkDoubleArray.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkStringArray.h>
#include <vtkTable.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace
{
// TRE per virtual target, as the evaluation of a registration writes it.
void FillEvaluationTable(vtkMRMLTableNode* node)
{
  vtkNew<vtkStringArray> target;
  target->SetName("target");
  vtkNew<vtkDoubleArray> tre;
  tre->SetName("TRE (mm)");
  vtkNew<vtkIntArray> points;
  points->SetName("points");
  vtkNew<vtkStringArray> code;
  code->SetName("code");
  const char* targets[] = { "upper pole", "lower pole, medial", "tumour \"T1\"", "line\nbreak", "" };
  const double tres[] = { 2.35, 0.47, 4.23, std::nan(""), -1e-300 };
  const char* codes[] = { "007", "12", "", "x", "1e3" };
  for (int i = 0; i < 5; ++i)
  {
    target->InsertNextValue(targets[i]);
    tre->InsertNextValue(tres[i]);
    points->InsertNextValue(200 + i);
    code->InsertNextValue(codes[i]);
  }
  vtkNew<vtkTable> table;
  table->AddColumn(target);
  table->AddColumn(tre);
  table->AddColumn(points);
  table->AddColumn(code);
  node->SetAndObserveTable(table);
}

void ExpectSameCell(vtkMRMLTableNode* expected, vtkMRMLTableNode* actual, vtkIdType row, int column)
{
  EXPECT_EQ(actual->GetCellText(row, column), expected->GetCellText(row, column))
    << "row " << row << ", column " << expected->GetColumnName(column);
}
} // namespace

TEST(TableNode, ColumnsRowsAndCellsThroughTheNodeApi)
{
  vtkNew<vtkMRMLTableNode> node;
  int modified = 0;
  vtkNew<vtkCallbackCommand> cb;
  cb->SetClientData(&modified);
  cb->SetCallback([](vtkObject*, unsigned long, void* clientData, void*) { ++*static_cast<int*>(clientData); });
  node->AddObserver(vtkCommand::ModifiedEvent, cb);

  EXPECT_FALSE(node->HasDataToStore());
  ASSERT_NE(node->AddColumn("name", false), nullptr);
  ASSERT_NE(node->AddColumn("value", true), nullptr);
  EXPECT_TRUE(node->HasDataToStore());
  EXPECT_EQ(node->AddEmptyRow(), 0);
  EXPECT_EQ(node->AddEmptyRow(), 1);
  EXPECT_EQ(node->GetNumberOfRows(), 2);
  EXPECT_EQ(node->GetCellText(1, 1), ""); // a new numeric cell is NaN, shown empty
  EXPECT_TRUE(std::isnan(vtkDoubleArray::SafeDownCast(node->GetTable()->GetColumn(1))->GetValue(1)));
  EXPECT_TRUE(node->SetCellText(0, 0, "RMS"));
  EXPECT_TRUE(node->SetCellText(0, 1, "2.9"));
  EXPECT_FALSE(node->SetCellText(0, 1, "about three"));
  EXPECT_FALSE(node->SetCellText(5, 0, "out of range"));
  EXPECT_EQ(node->GetCellText(0, 0), "RMS");
  EXPECT_EQ(node->GetCellText(0, 1), "2.9");
  EXPECT_EQ(node->GetColumnIndex("value"), 1);
  EXPECT_EQ(node->GetColumnIndex("nothing"), -1);
  EXPECT_GT(modified, 3);

  // A column added later is padded to the rows.
  vtkNew<vtkDoubleArray> late;
  late->SetName("late");
  ASSERT_NE(node->AddColumn(late), nullptr);
  EXPECT_EQ(late->GetNumberOfTuples(), 2);
  EXPECT_TRUE(node->RemoveColumn(2));
  EXPECT_EQ(node->GetNumberOfColumns(), 2);

  vtkNew<vtkMRMLTableNode> copy;
  copy->Copy(node);
  node->SetCellText(0, 0, "changed");
  EXPECT_EQ(copy->GetCellText(0, 0), "RMS"); // deep copy
}

TEST(TableStorage, RoundTripsTsvAndCsvWithTypedColumns)
{
  for (const char* ext : { ".tsv", ".csv" })
  {
    SCOPED_TRACE(ext);
    mrmltest::TemporaryDirectory dir;
    vtkNew<vtkMRMLTableNode> node;
    FillEvaluationTable(node);
    vtkNew<vtkMRMLTableStorageNode> storage;
    storage->SetFileName(dir.File(std::string("tre") + ext));
    ASSERT_TRUE(storage->WriteData(node)) << storage->GetErrorMessage();

    vtkNew<vtkMRMLTableNode> read;
    ASSERT_TRUE(storage->ReadData(read)) << storage->GetErrorMessage();
    ASSERT_EQ(read->GetNumberOfColumns(), 4);
    ASSERT_EQ(read->GetNumberOfRows(), 5);
    EXPECT_EQ(read->GetColumnName(1), "TRE (mm)");
    EXPECT_NE(vtkStringArray::SafeDownCast(read->GetTable()->GetColumn(0)), nullptr);
    auto* tre = vtkDoubleArray::SafeDownCast(read->GetTable()->GetColumn(1));
    ASSERT_NE(tre, nullptr);
    EXPECT_EQ(tre->GetValue(0), 2.35); // full precision
    EXPECT_TRUE(std::isnan(tre->GetValue(3)));
    EXPECT_EQ(tre->GetValue(4), -1e-300);
    EXPECT_NE(vtkDoubleArray::SafeDownCast(read->GetTable()->GetColumn(2)), nullptr); // integers read as double
    for (vtkIdType r = 0; r < 5; ++r)
    {
      for (int c = 0; c < 3; ++c)
      {
        ExpectSameCell(node, read, r, c);
      }
    }
    if (std::string(ext) == ".csv")
    {
      // Text cells are quoted, as Slicer writes them, so "007" stays text.
      ASSERT_NE(vtkStringArray::SafeDownCast(read->GetTable()->GetColumn(3)), nullptr);
      for (vtkIdType r = 0; r < 5; ++r)
      {
        ExpectSameCell(node, read, r, 3);
      }
    }
  }
}

TEST(TableStorage, ReadsSlicerCsvAndTsvWithSchema)
{
  mrmltest::TemporaryDirectory dir;
  // Slicer's .csv: text quoted, numbers not.
  mrmltest::WriteFile(dir.File("slicer.csv"),
    "\"Segment\",\"Volume mm3\",\"Voxel count\"\n\"kidney_left\",154321.5,5716\n\"tumour, upper\",9876.25,366\n");
  vtkNew<vtkMRMLTableNode> node;
  vtkNew<vtkMRMLTableStorageNode> storage;
  storage->SetFileName(dir.File("slicer.csv"));
  ASSERT_TRUE(storage->ReadData(node)) << storage->GetErrorMessage();
  ASSERT_EQ(node->GetNumberOfRows(), 2);
  EXPECT_EQ(node->GetCellText(1, 0), "tumour, upper");
  ASSERT_NE(vtkDoubleArray::SafeDownCast(node->GetTable()->GetColumn(1)), nullptr);
  EXPECT_EQ(vtkDoubleArray::SafeDownCast(node->GetTable()->GetColumn(1))->GetValue(0), 154321.5);

  // A .tsv with Slicer's schema file: "id" stays text although it holds numbers.
  mrmltest::WriteFile(dir.File("fiducials.tsv"), "id\terror\n1\t0.5\n2\t1.25\n");
  mrmltest::WriteFile(dir.File("fiducials.schema.tsv"), "columnName\ttype\tcomponentNames\nid\tstring\t\nerror\tdouble\t\n");
  EXPECT_EQ(vtkMRMLTableStorageNode::GetSchemaFileName(dir.File("fiducials.tsv")), dir.File("fiducials.schema.tsv"));
  vtkNew<vtkMRMLTableNode> typed;
  storage->SetFileName(dir.File("fiducials.tsv"));
  ASSERT_TRUE(storage->ReadData(typed)) << storage->GetErrorMessage();
  EXPECT_NE(vtkStringArray::SafeDownCast(typed->GetTable()->GetColumn(0)), nullptr);
  ASSERT_NE(vtkDoubleArray::SafeDownCast(typed->GetTable()->GetColumn(1)), nullptr);
  EXPECT_EQ(vtkDoubleArray::SafeDownCast(typed->GetTable()->GetColumn(1))->GetValue(1), 1.25);
}

TEST(TableStorage, BrokenFilesAreRefusedAndTheNodeIsUnchanged)
{
  struct Case
  {
    const char* Name;
    const char* File;
    const char* Content;
    const char* Schema; // nullptr: no schema file
    const char* Phrase;
  };
  const Case cases[] = {
    { "short row", "t.tsv", "a\tb\tc\n1\t2\t3\n4\t5\n", nullptr, "line 3: 2 fields, but the header has 3" },
    { "long row", "t.csv", "a,b\n1,2\n3,4,5\n", nullptr, "line 3: 3 fields, but the header has 2" },
    { "row after a multi-line cell", "t.csv", "a,b\n\"x\ny\",1\n2\n", nullptr, "line 4: 1 fields" },
    { "unclosed quote", "t.csv", "a,b\n1,\"open\n2,3\n", nullptr, "line 2: a quoted field is not closed" },
    { "empty file", "t.tsv", "", nullptr, "no header line" },
    { "duplicate column", "t.tsv", "x\tx\n1\t2\n", nullptr, "column name 'x' is used twice" },
    { "nameless column", "t.csv", "a,,c\n1,2,3\n", nullptr, "column 2 has no name" },
    { "schema says double", "t.tsv", "id\tvalue\n1\tabc\n", "columnName\ttype\nvalue\tdouble\n",
      "line 2, column 'value': 'abc' is not a number" },
    { "schema without columnName", "t.tsv", "a\n1\n", "name\ttype\na\tdouble\n", "no 'columnName' column" },
  };
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLTableNode> node;
  FillEvaluationTable(node);
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Name);
    std::string file = dir.File(c.File);
    mrmltest::WriteFile(file, c.Content);
    std::string schema = vtkMRMLTableStorageNode::GetSchemaFileName(file);
    std::filesystem::remove(schema);
    if (c.Schema)
    {
      mrmltest::WriteFile(schema, c.Schema);
    }
    vtkNew<vtkMRMLTableStorageNode> storage;
    storage->SetFileName(file);
    EXPECT_FALSE(storage->ReadData(node));
    EXPECT_NE(storage->GetErrorMessage().find(c.File), std::string::npos) << storage->GetErrorMessage();
    EXPECT_NE(storage->GetErrorMessage().find(c.Phrase), std::string::npos) << storage->GetErrorMessage();
    ASSERT_EQ(node->GetNumberOfColumns(), 4);
    ASSERT_EQ(node->GetNumberOfRows(), 5);
    EXPECT_EQ(node->GetCellText(0, 0), "upper pole");
  }
}

TEST(TableStorage, TablesSurviveSaveAndLoadOfTheScene)
{
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLTableNode> node;
  node->SetName("TRE");
  FillEvaluationTable(node);
  node->SetLocked(true);
  node->SetUseFirstColumnAsRowHeader(true);
  scene->AddNode(node);
  vtkNew<vtkMRMLTableNode> empty; // no columns: no file
  empty->SetName("Empty");
  scene->AddNode(empty);
  std::string file = dir.File("evaluation.mrml");
  ASSERT_TRUE(scene->Commit(file)) << scene->GetErrorMessage();
  EXPECT_TRUE(std::filesystem::exists(dir.File("TRE.tsv")));
  EXPECT_FALSE(std::filesystem::exists(dir.File("Empty.tsv")));

  vtkNew<vtkMRMLScene> loaded;
  ASSERT_TRUE(loaded->Connect(file)) << loaded->GetErrorMessage();
  auto* read = vtkMRMLTableNode::SafeDownCast(loaded->GetFirstNodeByName("TRE"));
  ASSERT_NE(read, nullptr);
  EXPECT_TRUE(read->GetLocked());
  EXPECT_TRUE(read->GetUseFirstColumnAsRowHeader());
  ASSERT_EQ(read->GetNumberOfRows(), 5);
  EXPECT_EQ(read->GetContentSummary(), "5 rows x 4 columns");
  for (vtkIdType r = 0; r < 5; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      ExpectSameCell(node, read, r, c);
    }
  }
}

// --- parameter nodes ---

TEST(ScriptedModuleNode, ParametersSetGetAndUnset)
{
  vtkNew<vtkMRMLScriptedModuleNode> node;
  EXPECT_TRUE(node->GetHideFromEditors());
  EXPECT_EQ(node->GetParameter("Iterations"), nullptr);
  int modified = 0;
  vtkNew<vtkCallbackCommand> cb;
  cb->SetClientData(&modified);
  cb->SetCallback([](vtkObject*, unsigned long, void* clientData, void*) { ++*static_cast<int*>(clientData); });
  node->AddObserver(vtkCommand::ModifiedEvent, cb);
  node->SetParameter("Iterations", "1000");
  node->SetParameter("Iterations", "1000"); // unchanged: no event
  node->SetParameter("Empty", "");
  EXPECT_EQ(modified, 2);
  ASSERT_NE(node->GetParameter("Iterations"), nullptr);
  EXPECT_STREQ(node->GetParameter("Iterations"), "1000");
  ASSERT_NE(node->GetParameter("Empty"), nullptr); // set to "", not unset
  EXPECT_STREQ(node->GetParameter("Empty"), "");
  EXPECT_EQ(node->GetParameterNames(), (std::vector<std::string>{ "Empty", "Iterations" }));
  node->UnsetParameter("Empty");
  EXPECT_EQ(node->GetParameter("Empty"), nullptr);
  EXPECT_EQ(node->GetParameterCount(), 1);
  EXPECT_EQ(modified, 3);
}

TEST(ScriptedModuleNode, ParametersSurviveSaveAndLoadAsSlicerWritesThem)
{
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLScriptedModuleNode> node;
  node->SetName("RegistrationParameters");
  node->SetModuleName("TwoStepRegistration");
  const std::vector<std::pair<std::string, std::string>> parameters = {
    { "Grid spacing", "extent/15" },
    { "100%", "a|b:c;d" },
    { "MovingModel", "vtkMRMLModelNode1" },
    { "Note", "first line\nsecond <line> & \"quotes\" %20 " },
    { "Empty", "" },
  };
  for (const auto& p : parameters)
  {
    node->SetParameter(p.first, p.second);
  }
  scene->AddNode(node);
  std::string file = dir.File("parameters.mrml");
  ASSERT_TRUE(scene->Commit(file)) << scene->GetErrorMessage();
  std::string xml = mrmltest::ReadFile(file);
  EXPECT_NE(xml.find("<ScriptedModule"), std::string::npos);
  EXPECT_NE(xml.find("ModuleName=\"TwoStepRegistration\""), std::string::npos) << xml;
  EXPECT_NE(xml.find("=\"Grid%20spacing extent/15\""), std::string::npos) << xml;
  EXPECT_NE(xml.find("=\"100%25 a|b:c;d\""), std::string::npos) << xml;

  vtkNew<vtkMRMLScene> loaded;
  ASSERT_TRUE(loaded->Connect(file)) << loaded->GetErrorMessage();
  auto* read = vtkMRMLScriptedModuleNode::SafeDownCast(loaded->GetFirstNodeByName("RegistrationParameters"));
  ASSERT_NE(read, nullptr);
  EXPECT_STREQ(read->GetModuleName(), "TwoStepRegistration");
  EXPECT_EQ(read->GetContentSummary(), "TwoStepRegistration: 5 parameters");
  EXPECT_EQ(read->GetParameterCount(), static_cast<int>(parameters.size()));
  for (const auto& p : parameters)
  {
    SCOPED_TRACE(p.first);
    ASSERT_NE(read->GetParameter(p.first), nullptr);
    EXPECT_EQ(read->GetParameter(p.first), p.second);
  }
}

TEST(ScriptedModuleNode, ReadsASlicerSceneAndRefusesAMalformedParameter)
{
  mrmltest::TemporaryDirectory dir;
  // As Slicer 5 writes it (note the blanks around '=').
  std::string file = dir.File("slicer.mrml");
  mrmltest::WriteFile(file, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
                            "<MRML  version=\"Slicer4.4.0\" userTags=\"\">\n"
                            " <ScriptedModule\n  id=\"vtkMRMLScriptedModuleNode1\"  name=\"SegmentEditor\"  "
                            "hideFromEditors=\"true\"  selectable=\"true\"  selected=\"false\"  ModuleName =\"SegmentEditor\"  "
                            "parameter0= \"BrushSphere 0\"  parameter1= \"Effect%20Name Paint brush\"  ></ScriptedModule>\n"
                            "</MRML>\n");
  vtkNew<vtkMRMLScene> scene;
  ASSERT_TRUE(scene->Connect(file)) << scene->GetErrorMessage();
  auto* node = vtkMRMLScriptedModuleNode::SafeDownCast(scene->GetNodeByID("vtkMRMLScriptedModuleNode1"));
  ASSERT_NE(node, nullptr);
  EXPECT_STREQ(node->GetModuleName(), "SegmentEditor");
  ASSERT_NE(node->GetParameter("Effect Name"), nullptr);
  EXPECT_STREQ(node->GetParameter("Effect Name"), "Paint brush");
  EXPECT_STREQ(node->GetParameter("BrushSphere"), "0");

  mrmltest::WriteFile(file, "<MRML>\n <ScriptedModule id=\"p\" parameter0=\"nospace\"></ScriptedModule>\n</MRML>\n");
  vtkNew<vtkMRMLScene> broken;
  EXPECT_FALSE(broken->Connect(file));
  EXPECT_NE(broken->GetErrorMessage().find("slicer.mrml:2:"), std::string::npos) << broken->GetErrorMessage();
  EXPECT_NE(broken->GetErrorMessage().find("expected \"name value\""), std::string::npos) << broken->GetErrorMessage();
}
