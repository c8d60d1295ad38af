// Internal to the .cxx files of LapNavReconstruction and LapNavProjection
// (it includes OpenCV): views of an Image as a cv::Mat and back.
#ifndef lapnav_reconstruction_OpenCVImage_h
#define lapnav_reconstruction_OpenCVImage_h

#include "ImageIO.h"

#include <opencv2/core.hpp>

#include <cstring>
#include <stdexcept>

namespace lapnav
{
namespace reconstruction
{
namespace detail
{
/// A cv::Mat that shares the image's bytes (no copy).
inline cv::Mat ToMat(const Image& image)
{
  return cv::Mat(image.Height, image.Width, image.Channels == 1 ? CV_8UC1 : CV_8UC3,
    const_cast<std::uint8_t*>(image.Pixels.data()));
}

/// A copy of an 8-bit 1- or 3-channel matrix.
inline Image FromMat(const cv::Mat& m)
{
  if (m.depth() != CV_8U || (m.channels() != 1 && m.channels() != 3))
  {
    throw std::invalid_argument("only 8-bit grey or RGB images are supported");
  }
  Image image = MakeImage(m.cols, m.rows, m.channels());
  const std::size_t rowBytes = static_cast<std::size_t>(m.cols) * m.channels();
  for (int y = 0; y < m.rows; ++y)
  {
    std::memcpy(image.Row(y), m.ptr(y), rowBytes);
  }
  return image;
}
} // namespace detail
} // namespace reconstruction
} // namespace lapnav

#endif
