// Exact synthetic stereo pairs of a textured plane, for the compositing tests
// (the module logic's and the command line's): each pixel's ray is cast onto
// the plane z = 0 of tracker space and the texture sampled where it lands
// (2x2 samples per pixel), so every reconstructed point's true error is its
// distance |z| to the plane. No display and no library beyond Eigen.
#ifndef lapnav_reconstruction_PlaneStereo_h
#define lapnav_reconstruction_PlaneStereo_h

#include <Eigen/Dense>

#include <cmath>
#include <algorithm>
#include <cstdint>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

namespace planestereo
{
/// A pinhole stereo rig without distortion: both cameras `Focal` pixels,
/// principal point at the centre, the right camera `Baseline` mm to the right.
struct Rig
{
  int Width = 320;
  int Height = 240;
  double Focal = 400.0;
  double Baseline = 6.0;
  Eigen::Matrix3d Intrinsics() const
  {
    Eigen::Matrix3d k;
    k << this->Focal, 0.0, 0.5 * (this->Width - 1), 0.0, this->Focal, 0.5 * (this->Height - 1), 0.0, 0.0, 1.0;
    return k;
  }
  /// Points in left-camera coordinates to right-camera coordinates.
  Eigen::Matrix4d LeftToRight() const
  {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m(0, 3) = -this->Baseline;
    return m;
  }
};

struct Picture
{
  int Width = 0;
  int Height = 0;
  std::vector<std::uint8_t> Rgb; ///< row-major, 3 bytes a pixel
};

/// Value noise in [0, 1] on a lattice of `period` mm (bilinear, smoothstep).
inline double LatticeNoise(double x, double y, double period, std::uint32_t seed)
{
  const double u = x / period;
  const double v = y / period;
  const double fu = std::floor(u);
  const double fv = std::floor(v);
  const auto value = [seed](long i, long j) {
    std::uint32_t h = static_cast<std::uint32_t>(i) * 0x8da6b343u ^ static_cast<std::uint32_t>(j) * 0xd8163841u ^
      seed * 0xcb1ab31fu;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return static_cast<double>(h & 0xffffu) / 65535.0;
  };
  const long i = static_cast<long>(fu);
  const long j = static_cast<long>(fv);
  double a = u - fu;
  double b = v - fv;
  a = a * a * (3.0 - 2.0 * a);
  b = b * b * (3.0 - 2.0 * b);
  return (1 - a) * (1 - b) * value(i, j) + a * (1 - b) * value(i + 1, j) + (1 - a) * b * value(i, j + 1) +
    a * b * value(i + 1, j + 1);
}

/// The plane's texture at (x, y) mm: two octaves, grey levels 20 to 235.
inline double Texture(double x, double y)
{
  const double t = 0.65 * LatticeNoise(x, y, 0.9, 1) + 0.35 * LatticeNoise(x, y, 0.4, 2);
  return 20.0 + 215.0 * t;
}

/// The view of the plane z = 0 by a camera at `cameraToTracker` (OpenCV
/// axes); pixels whose ray misses the plane are black.
inline Picture Render(const Rig& rig, const Eigen::Matrix4d& cameraToTracker)
{
  Picture picture;
  picture.Width = rig.Width;
  picture.Height = rig.Height;
  picture.Rgb.assign(static_cast<std::size_t>(rig.Width) * rig.Height * 3, 0);
  const Eigen::Matrix3d r = cameraToTracker.topLeftCorner<3, 3>();
  const Eigen::Vector3d o = cameraToTracker.topRightCorner<3, 1>();
  const double cx = 0.5 * (rig.Width - 1);
  const double cy = 0.5 * (rig.Height - 1);
  for (int y = 0; y < rig.Height; ++y)
  {
    for (int x = 0; x < rig.Width; ++x)
    {
      double sum = 0.0;
      int hits = 0;
      for (double sy : { -0.25, 0.25 })
      {
        for (double sx : { -0.25, 0.25 })
        {
          const Eigen::Vector3d d = r * Eigen::Vector3d((x + sx - cx) / rig.Focal, (y + sy - cy) / rig.Focal, 1.0);
          if (!(d.z() < 0.0) || !(o.z() > 0.0))
          {
            continue;
          }
          const Eigen::Vector3d p = o + (-o.z() / d.z()) * d;
          sum += Texture(p.x(), p.y());
          ++hits;
        }
      }
      const double grey = hits == 4 ? sum / 4.0 : 0.0;
      std::uint8_t* px = &picture.Rgb[(static_cast<std::size_t>(y) * rig.Width + x) * 3];
      // A tint so that colours are carried, the grey level unchanged enough to match.
      px[0] = static_cast<std::uint8_t>(std::lround(std::min(255.0, grey * 1.05)));
      px[1] = static_cast<std::uint8_t>(std::lround(grey));
      px[2] = static_cast<std::uint8_t>(std::lround(grey * 0.9));
    }
  }
  return picture;
}

/// A camera `height` mm above the plane looking down at (x, y), tilted by
/// `tiltDegrees` about its x axis: CameraToTracker.
inline Eigen::Matrix4d LookingDown(double x, double y, double height, double tiltDegrees)
{
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  // Camera x -> tracker x, camera y (down) -> tracker -y, camera z (forward) -> tracker -z.
  const Eigen::Matrix3d down = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  m.topLeftCorner<3, 3>() = down * Eigen::AngleAxisd(tiltDegrees * M_PI / 180.0, Eigen::Vector3d::UnitX());
  m.topRightCorner<3, 1>() = Eigen::Vector3d(x, y, height);
  return m;
}

/// Both views of the rig whose left camera is at `leftToTracker`.
inline std::pair<Picture, Picture> RenderPair(const Rig& rig, const Eigen::Matrix4d& leftToTracker)
{
  const Eigen::Matrix4d rightToTracker = leftToTracker * rig.LeftToRight().inverse();
  return { Render(rig, leftToTracker), Render(rig, rightToTracker) };
}

/// Binary PPM, which OpenCV reads (the command-line tests' inputs).
inline void WritePpm(const Picture& picture, const std::string& path)
{
  std::ofstream out(path, std::ios::binary);
  out << "P6\n" << picture.Width << " " << picture.Height << "\n255\n";
  out.write(reinterpret_cast<const char*>(picture.Rgb.data()), static_cast<std::streamsize>(picture.Rgb.size()));
}

/// Distinct `cell` mm squares of the plane that hold a point: the area covered.
inline std::size_t CoveredCells(const std::vector<Eigen::Vector3d>& points, double cell)
{
  std::vector<std::pair<long, long>> keys;
  keys.reserve(points.size());
  for (const Eigen::Vector3d& p : points)
  {
    keys.emplace_back(static_cast<long>(std::floor(p.x() / cell)), static_cast<long>(std::floor(p.y() / cell)));
  }
  std::sort(keys.begin(), keys.end());
  return static_cast<std::size_t>(std::unique(keys.begin(), keys.end()) - keys.begin());
}
} // namespace planestereo

#endif
