// A seeded random source whose sequence is the same on every platform: the
// 64-bit Mersenne Twister (Matsumoto and Nishimura 1998, fixed by the C++
// standard) with our own uniform and Box-Muller normal draws, because the
// standard library's distributions differ between implementations and the
// regression baselines must not.
#ifndef lapnav_simulation_Random_h
#define lapnav_simulation_Random_h

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <random>

namespace lapnav
{
namespace simulation
{
class Random
{
public:
  explicit Random(std::uint64_t seed) : Engine(seed) {}

  /// Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(this->Engine() >> 11) * (1.0 / 9007199254740992.0); }
  double Uniform(double low, double high) { return low + (high - low) * this->Uniform(); }

  /// Standard normal (Box and Muller 1958), one value per call.
  double Normal()
  {
    if (this->HasSpare)
    {
      this->HasSpare = false;
      return this->Spare;
    }
    double u = 0.0;
    while (u <= 0.0)
    {
      u = this->Uniform();
    }
    const double v = this->Uniform();
    const double r = std::sqrt(-2.0 * std::log(u));
    const double twoPi = 6.283185307179586476925;
    this->Spare = r * std::sin(twoPi * v);
    this->HasSpare = true;
    return r * std::cos(twoPi * v);
  }

  /// Isotropic Gaussian vector, standard deviation `sigma` on each axis.
  Eigen::Vector3d Normal3(double sigma) { return sigma * Eigen::Vector3d(this->Normal(), this->Normal(), this->Normal()); }

  /// A unit vector uniform on the sphere.
  Eigen::Vector3d UnitVector()
  {
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    while (v.norm() < 1e-9)
    {
      v = this->Normal3(1.0);
    }
    return v.normalized();
  }

  /// A rotation about a uniform random axis by an angle uniform in [0, maxDegrees].
  Eigen::Matrix3d SmallRotation(double maxDegrees)
  {
    const double angle = this->Uniform(0.0, maxDegrees) * 3.14159265358979323846 / 180.0;
    return Eigen::AngleAxisd(angle, this->UnitVector()).toRotationMatrix();
  }

  std::uint64_t Next() { return this->Engine(); }

private:
  std::mt19937_64 Engine;
  double Spare = 0.0;
  bool HasSpare = false;
};
} // namespace simulation
} // namespace lapnav

#endif
