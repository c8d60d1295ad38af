// Readers and writers of the surface-mesh and point files that model and
// point-cloud storage nodes use: legacy VTK (.vtk), VTK XML poly data (.vtp),
// STL, PLY, Wavefront OBJ and plain-text points (.xyz/.txt).
//
// Formats followed: "VTK File Formats" (VTK User's Guide, legacy 4.2/5.1 and
// XML PolyData); STL as in 3D Systems' StereoLithography Interface
// Specification (binary 80-byte header + uint32 count, ASCII solid/facet);
// PLY as in Greg Turk's "The PLY Polygon File Format"; Wavefront OBJ
// (Appendix B1 of the Advanced Visualizer manual). The coordinate-system
// marker follows 3D Slicer's vtkMRMLModelStorageNode: `SPACE=LPS` or
// `SPACE=RAS` in the legacy VTK title line, the STL header, a PLY comment or
// a leading OBJ comment, and a string field-data array `SPACE` in `.vtp`.
//
// These functions never convert coordinates: they return and take the data as
// they are in the file. Every reader refuses hostile input with a
// std::runtime_error saying what was wrong (counts checked against the file
// size before anything is allocated, NaN/inf coordinates, cell indices out of
// range, truncation); VTK reader and writer errors are captured, never printed.
// Where VTK trusts sizes in the file (legacy and XML readers), the file's
// structure is checked first; string arrays in .vtp and VTK's cached
// information keys (.vtk METADATA, .vtp InformationKey) are not kept.
#ifndef vtkMRMLModelFileFormats_h
#define vtkMRMLModelFileFormats_h

#include <vtkSmartPointer.h>
#include <vtkType.h>

#include <string>
#include <vector>

class vtkPolyData;
class vtkUnsignedCharArray;

namespace mrmlmodelio
{
/// Values as Slicer's vtkMRMLStorageNode::CoordinateSystemType.
enum CoordinateSystemType
{
  CoordinateSystemUnknown = -1,
  CoordinateSystemRAS = 0,
  CoordinateSystemLPS = 1,
};

/// Beyond these a file is refused as absurd, even when compressed data could
/// claim it in a small file (a dense intra-operative cloud has ~10^6 points).
constexpr vtkIdType MaximumNumberOfPoints = 50000000;
constexpr vtkIdType MaximumNumberOfCells = 100000000;

/// What a reader found: the data in file coordinates and the file's marker.
struct ReadResult
{
  vtkSmartPointer<vtkPolyData> PolyData;
  int MarkedCoordinateSystem = CoordinateSystemUnknown;
};

struct WriteOptions
{
  /// Written as the file's `SPACE=` marker; the data must already be in it.
  int CoordinateSystem = CoordinateSystemLPS;
  /// Binary (and compressed for .vtp) when true, text otherwise.
  bool Binary = true;
};

/// "RAS", "LPS" (or "" for unknown) and back (-1 when neither).
const char* GetCoordinateSystemAsString(int system);
int GetCoordinateSystemFromString(const std::string& name);
/// Slicer's rule: the first of `SPACE=RAS` / `SPACE=LPS` found in `text`.
int FindCoordinateSystemMarker(const std::string& text);

/// By lower-case extension (".vtk", ".vtp", ".stl", ".ply", ".obj", ".xyz", ".txt").
ReadResult ReadFile(const std::string& path, const std::string& extension);
void WriteFile(
  vtkPolyData* polyData, const std::string& path, const std::string& extension, const WriteOptions& options);

ReadResult ReadLegacyVTK(const std::string& path);
ReadResult ReadVTP(const std::string& path);
ReadResult ReadSTL(const std::string& path);
ReadResult ReadPLY(const std::string& path);
ReadResult ReadOBJ(const std::string& path);
/// "x y z" or "x y z nx ny nz" per line, '#' comments; one vertex cell per point.
ReadResult ReadPointText(const std::string& path);

void WriteLegacyVTK(vtkPolyData* polyData, const std::string& path, const WriteOptions& options);
void WriteVTP(vtkPolyData* polyData, const std::string& path, const WriteOptions& options);
/// Triangles only (polygons and strips are triangulated); refuses a model without any.
void WriteSTL(vtkPolyData* polyData, const std::string& path, const WriteOptions& options);
/// Vertices (with normals, RGB(A) colours and a `timestamp` property when
/// present) and faces; lines are not written.
void WritePLY(vtkPolyData* polyData, const std::string& path, const WriteOptions& options);
void WriteOBJ(vtkPolyData* polyData, const std::string& path, const WriteOptions& options);
void WritePointText(vtkPolyData* polyData, const std::string& path, const WriteOptions& options);

/// The points and point data of `polyData` with one vertex cell per point;
/// other cells, cell data and field data are dropped.
vtkSmartPointer<vtkPolyData> ToPointCloud(vtkPolyData* polyData);

/// A copy with x and y negated (RAS <-> LPS); normals and vectors follow.
vtkSmartPointer<vtkPolyData> ConvertBetweenRASAndLPS(vtkPolyData* polyData);

/// Throws std::runtime_error when the data hold no points, a non-finite
/// coordinate, a cell index out of range, too many points or cells, or a
/// point/cell data array whose length does not match.
void ValidatePolyData(vtkPolyData* polyData);

/// The per-point colour array: the point scalars, else an array named "RGB"
/// or "RGBA", when unsigned char with 3 or 4 components; nullptr otherwise.
vtkUnsignedCharArray* FindColorArray(vtkPolyData* polyData);
/// The name under which per-point timestamps (seconds) are kept.
inline const char* TimestampArrayName() { return "Timestamp"; }
} // namespace mrmlmodelio

#endif
