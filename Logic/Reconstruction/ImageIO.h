// A plain 8-bit image (grey or RGB, rows top to bottom, OpenCV's pixel
// convention) so that headers of the reconstruction and overlay code need no
// OpenCV, and its PNG reading and atomic writing.
#ifndef lapnav_reconstruction_ImageIO_h
#define lapnav_reconstruction_ImageIO_h

#include <cstdint>
#include <string>
#include <vector>

namespace lapnav
{
namespace reconstruction
{
struct Image
{
  int Width = 0;
  int Height = 0;
  int Channels = 0; ///< 1 (grey) or 3 (RGB, in that order)
  std::vector<std::uint8_t> Pixels; ///< Height rows of Width * Channels bytes

  bool Empty() const { return this->Width == 0 || this->Height == 0; }
  std::uint8_t* Row(int y) { return this->Pixels.data() + static_cast<std::size_t>(y) * this->Width * this->Channels; }
  const std::uint8_t* Row(int y) const
  {
    return this->Pixels.data() + static_cast<std::size_t>(y) * this->Width * this->Channels;
  }
};

/// A blank image; throws std::invalid_argument for sizes <= 0, above 20000
/// pixels a side or channels other than 1 or 3.
Image MakeImage(int width, int height, int channels, std::uint8_t value = 0);
/// Throws std::invalid_argument naming `what` unless the image is consistent.
void RequireValidImage(const Image& image, const std::string& what);

/// Reads PNG, JPEG, BMP, ... as RGB (`channels` 3) or grey (1). Throws
/// std::runtime_error "cannot read image" naming the file.
Image ReadImage(const std::string& path, int channels = 3);
/// Writes a PNG (or any format OpenCV knows by the extension) atomically.
void WriteImage(const Image& image, const std::string& path);
/// RGB to grey (ITU-R 601 weights, as OpenCV); grey images are returned as is.
Image ToGrey(const Image& image);
} // namespace reconstruction
} // namespace lapnav

#endif
