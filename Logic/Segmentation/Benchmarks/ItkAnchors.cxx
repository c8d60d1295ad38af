#include "ItkAnchors.h"

#include <itkConnectedThresholdImageFilter.h>
#include <itkImage.h>
#include <itkImageFileReader.h>
#include <itkNiftiImageIOFactory.h>

#include <algorithm>
#include <chrono>
#include <mutex>

namespace benchanchors
{
namespace
{
using ShortImage = itk::Image<short, 3>;

void RegisterIo()
{
  static std::once_flag once;
  std::call_once(once, [] { itk::NiftiImageIOFactory::RegisterOneFactory(); });
}

template <typename F>
double Median(int runs, F&& work)
{
  std::vector<double> times;
  for (int r = 0; r < runs; ++r)
  {
    const auto start = std::chrono::steady_clock::now();
    work();
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(times.begin(), times.end());
  return times[times.size() / 2];
}

ShortImage::Pointer Read(const std::string& path)
{
  auto reader = itk::ImageFileReader<ShortImage>::New();
  reader->SetFileName(path);
  reader->Update();
  return reader->GetOutput();
}
} // namespace

double ItkReadSeconds(const std::string& path, int runs)
{
  RegisterIo();
  return Median(runs, [&] { Read(path); });
}

std::vector<short> ItkConnectedThreshold(const std::string& path, const std::vector<std::array<long, 3>>& seeds,
  short lower, short upper, const std::array<int, 6>& roi, int runs, double& seconds, std::array<int, 3>& dims)
{
  RegisterIo();
  ShortImage::Pointer image = Read(path);
  const auto full = image->GetLargestPossibleRegion().GetSize();
  short* voxels = image->GetBufferPointer();
  for (long k = 0; k < static_cast<long>(full[2]); ++k)
    for (long j = 0; j < static_cast<long>(full[1]); ++j)
      for (long i = 0; i < static_cast<long>(full[0]); ++i)
        if (i < roi[0] || i > roi[1] || j < roi[2] || j > roi[3] || k < roi[4] || k > roi[5])
          voxels[(k * full[1] + j) * full[0] + i] = -1000;
  using Grow = itk::ConnectedThresholdImageFilter<ShortImage, ShortImage>;
  Grow::Pointer grow;
  seconds = Median(runs, [&] {
    grow = Grow::New();
    grow->SetInput(image);
    grow->SetLower(lower);
    grow->SetUpper(upper);
    grow->SetReplaceValue(1);
    for (const auto& s : seeds)
    {
      ShortImage::IndexType index = { { s[0], s[1], s[2] } };
      grow->AddSeed(index);
    }
    grow->Update();
  });
  const auto size = grow->GetOutput()->GetLargestPossibleRegion().GetSize();
  for (int a = 0; a < 3; ++a)
    dims[a] = static_cast<int>(size[a]);
  const short* buffer = grow->GetOutput()->GetBufferPointer();
  return std::vector<short>(buffer, buffer + size[0] * size[1] * size[2]);
}
} // namespace benchanchors
