// PLUS sequence files (.igs.mha / .igs.nrrd, also plain .mha / .nrrd): a
// MetaImage or NRRD header whose per-frame fields Seq_FrameNNNN_<Name>Transform,
// ...TransformStatus and ...Timestamp carry tracked poses (PLUS Toolkit,
// "Sequence metafile format", PlusLib vtkPlusSequenceIO). Image data, if any, is ignored.
#ifndef lapnav_tracking_PlusSequenceFile_h
#define lapnav_tracking_PlusSequenceFile_h

#include "TrackedToolSource.h"

#include <map>
#include <string>
#include <vector>

namespace lapnav
{
namespace tracking
{
struct PlusSequence
{
  /// Per frame, seconds.
  std::vector<double> Timestamps;
  /// Transform name without the "Transform" suffix ("StylusToTracker") to one
  /// pose per frame; Valid is false where the status was not OK.
  std::map<std::string, std::vector<ToolPose>> Transforms;
  /// Header fields that are not per-frame (ObjectType, DimSize, ...).
  std::map<std::string, std::string> Header;
  /// Other per-frame fields (ImageStatus, FrameNumber, UnfilteredTimestamp, ...)
  /// by name, one value per frame ("" where a frame lacks it); kept so a
  /// read-write round trip loses nothing.
  std::map<std::string, std::vector<std::string>> FrameFields;

  std::size_t FrameCount() const { return this->Timestamps.size(); }
};

/// Throws std::runtime_error naming the file and line for anything malformed
/// (a matrix without 16 finite numbers, a frame index out of DimSize, missing
/// timestamps, a non-rigid matrix, too many frames).
PlusSequence ReadPlusSequence(const std::string& path);

/// Writes a tracking-only sequence PLUS and Slicer's Sequences module read
/// (.igs.mha); atomic (temporary file, then rename). Numbers are written in
/// their shortest exact form, so reading the file back gives identical doubles.
/// Throws std::invalid_argument for mismatched lengths, non-finite values or a
/// .nrrd path (only MetaImage is written).
void WritePlusSequence(const PlusSequence& sequence, const std::string& path);
} // namespace tracking
} // namespace lapnav

#endif
