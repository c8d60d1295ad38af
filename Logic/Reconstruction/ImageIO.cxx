#include "ImageIO.h"

#include "OpenCVImage.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace lapnav
{
namespace reconstruction
{
Image MakeImage(int width, int height, int channels, std::uint8_t value)
{
  if (width <= 0 || height <= 0 || width > 20000 || height > 20000)
  {
    throw std::invalid_argument("image size " + std::to_string(width) + "x" + std::to_string(height) +
      " is out of range (1 to 20000 pixels a side)");
  }
  if (channels != 1 && channels != 3)
  {
    throw std::invalid_argument("image channels must be 1 or 3, not " + std::to_string(channels));
  }
  Image image;
  image.Width = width;
  image.Height = height;
  image.Channels = channels;
  image.Pixels.assign(static_cast<std::size_t>(width) * height * channels, value);
  return image;
}

void RequireValidImage(const Image& image, const std::string& what)
{
  if (image.Empty())
  {
    throw std::invalid_argument(what + " is empty (0 pixels)");
  }
  if ((image.Channels != 1 && image.Channels != 3) ||
    image.Pixels.size() != static_cast<std::size_t>(image.Width) * image.Height * image.Channels)
  {
    throw std::invalid_argument(what + " is inconsistent: " + std::to_string(image.Width) + "x" +
      std::to_string(image.Height) + "x" + std::to_string(image.Channels) + " with " +
      std::to_string(image.Pixels.size()) + " bytes");
  }
}

Image ReadImage(const std::string& path, int channels)
{
  if (channels != 1 && channels != 3)
  {
    throw std::invalid_argument("image channels must be 1 or 3, not " + std::to_string(channels));
  }
  if (!std::filesystem::is_regular_file(path))
  {
    throw std::runtime_error("cannot read image '" + path + "': file does not exist");
  }
  cv::Mat m = cv::imread(path, channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
  if (m.empty())
  {
    throw std::runtime_error("cannot read image '" + path + "': not an image OpenCV can decode");
  }
  if (channels == 3)
  {
    cv::cvtColor(m, m, cv::COLOR_BGR2RGB);
  }
  return detail::FromMat(m);
}

void WriteImage(const Image& image, const std::string& path)
{
  RequireValidImage(image, "image to write");
  cv::Mat m = detail::ToMat(image).clone();
  if (image.Channels == 3)
  {
    cv::cvtColor(m, m, cv::COLOR_RGB2BGR);
  }
  const std::filesystem::path target(path);
  const std::filesystem::path temporary =
    target.parent_path() / (".tmp-" + target.stem().string() + "-write" + target.extension().string());
  bool written = false;
  try
  {
    written = cv::imwrite(temporary.string(), m);
  }
  catch (const cv::Exception& e)
  {
    std::filesystem::remove(temporary);
    throw std::runtime_error("cannot write image '" + path + "': " + e.what());
  }
  if (!written)
  {
    std::filesystem::remove(temporary);
    throw std::runtime_error("cannot write image '" + path + "': OpenCV refused the file name or format");
  }
  std::error_code error;
  std::filesystem::rename(temporary, target, error);
  if (error)
  {
    std::filesystem::remove(temporary);
    throw std::runtime_error("cannot write image '" + path + "': " + error.message());
  }
}

Image ToGrey(const Image& image)
{
  RequireValidImage(image, "image");
  if (image.Channels == 1)
  {
    return image;
  }
  cv::Mat grey;
  cv::cvtColor(detail::ToMat(image), grey, cv::COLOR_RGB2GRAY);
  return detail::FromMat(grey);
}
} // namespace reconstruction
} // namespace lapnav
