// Internal helpers of LapNavCalibration: atomic file replacement and
// extension tests shared by the .cxx files (not installed, no OpenCV).
#ifndef lapnav_calibration_CalibrationFileUtilities_h
#define lapnav_calibration_CalibrationFileUtilities_h

#include <functional>
#include <string>

namespace lapnav
{
namespace calibration
{
namespace detail
{
/// Lower-case extension with the dot (".yml"), "" when none.
std::string Extension(const std::string& path);
bool HasOpenCVStorageExtension(const std::string& path);
/// Calls write(temporaryPath) with a name beside `path` that keeps its
/// extension, then renames it over `path`; removes the temporary on failure.
void WriteAtomically(const std::string& path, const std::function<void(const std::string&)>& write);
} // namespace detail
} // namespace calibration
} // namespace lapnav

#endif
