// bench_reconstruction: time per 720x576 stereo pair, rectification to the
// filtered point cloud, against OpenCV's own pipeline measured in the same
// run (remap with the same maps, StereoSGBM with the same parameters,
// reprojectImageTo3D). The pair is synthetic: a random texture and its copy
// shifted by a smooth disparity field (no display needed). Goal of the issue:
// at least 10 pairs per second on this machine.
#include "PointCloudFilters.h"
#include "StereoReconstruction.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>

namespace rec = lapnav::reconstruction;

namespace
{
const int W = 720;
const int H = 576;

rec::Image FromMat(const cv::Mat& m)
{
  rec::Image image = rec::MakeImage(m.cols, m.rows, 3);
  for (int y = 0; y < m.rows; ++y)
  {
    std::memcpy(image.Row(y), m.ptr(y), static_cast<std::size_t>(m.cols) * 3);
  }
  return image;
}

double SecondsPerCall(const std::function<void()>& f, int repeats)
{
  f(); // warm up
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < repeats; ++i)
  {
    f();
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / repeats;
}
} // namespace

int main(int argc, char** argv)
{
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 10;
  cv::setNumThreads(cv::getNumberOfCPUs());

  // Texture: noise blurred at two scales, in colour.
  std::mt19937 random(11);
  cv::Mat noise(H, W, CV_8UC3);
  cv::randu(noise, 0, 255);
  cv::Mat coarse;
  cv::GaussianBlur(noise, coarse, cv::Size(0, 0), 3.0);
  cv::Mat left;
  cv::addWeighted(noise, 0.5, coarse, 1.5, -64.0, left);
  // Disparity 20 to 44 px over the image (a tilted, curved surface).
  cv::Mat mapX(H, W, CV_32F), mapY(H, W, CV_32F);
  for (int y = 0; y < H; ++y)
  {
    for (int x = 0; x < W; ++x)
    {
      const double d = 20.0 + 16.0 * x / W + 8.0 * std::sin(3.0 * y / H);
      mapX.at<float>(y, x) = static_cast<float>(x + d);
      mapY.at<float>(y, x) = static_cast<float>(y);
    }
  }
  cv::Mat right;
  cv::remap(left, right, mapX, mapY, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  const rec::Image leftImage = FromMat(left);
  const rec::Image rightImage = FromMat(right);

  lapnav::calibration::StereoCalibration stereo;
  for (lapnav::calibration::CameraModel* c : { &stereo.Left, &stereo.Right })
  {
    c->Intrinsics << 800.0, 0.0, W / 2.0, 0.0, 800.0, H / 2.0, 0.0, 0.0, 1.0;
    c->Distortion = { -0.1, 0.01, 0.0, 0.0, 0.0 };
  }
  stereo.LeftToRight(0, 3) = -5.0;
  const rec::StereoRectification rig(stereo, W, H, 0.0);

  rec::ReconstructionOptions options;
  options.Disparity.NumDisparities = 64;
  options.Disparity.BlockSize = 5;
  options.MaximumDepth = 1000.0;
  rec::CloudFilterOptions filter;
  filter.VoxelSize = 1.0;

  // Anchor: OpenCV alone.
  cv::Mat k = (cv::Mat_<double>(3, 3) << 800.0, 0.0, W / 2.0, 0.0, 800.0, H / 2.0, 0.0, 0.0, 1.0);
  cv::Mat d = (cv::Mat_<double>(1, 5) << -0.1, 0.01, 0.0, 0.0, 0.0);
  cv::Mat r = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat t = (cv::Mat_<double>(3, 1) << -5.0, 0.0, 0.0);
  cv::Mat r1, r2, p1, p2, q, lm1, lm2, rm1, rm2;
  cv::stereoRectify(k, d, k, d, cv::Size(W, H), r, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0.0);
  cv::initUndistortRectifyMap(k, d, r1, p1, cv::Size(W, H), CV_16SC2, lm1, lm2);
  cv::initUndistortRectifyMap(k, d, r2, p2, cv::Size(W, H), CV_16SC2, rm1, rm2);
  const int area = options.Disparity.BlockSize * options.Disparity.BlockSize;
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, 64, 5, 8 * area, 32 * area, 1, 63, 10, 100, 2,
    cv::StereoSGBM::MODE_SGBM);
  std::size_t anchorPoints = 0;
  const double anchor = SecondsPerCall(
    [&] {
      cv::Mat lr, rr, lg, rg, disparity, cloud;
      cv::remap(left, lr, lm1, lm2, cv::INTER_LINEAR);
      cv::remap(right, rr, rm1, rm2, cv::INTER_LINEAR);
      cv::cvtColor(lr, lg, cv::COLOR_RGB2GRAY);
      cv::cvtColor(rr, rg, cv::COLOR_RGB2GRAY);
      sgbm->compute(lg, rg, disparity);
      cv::Mat disparityFloat;
      disparity.convertTo(disparityFloat, CV_32F, 1.0 / 16.0);
      cv::reprojectImageTo3D(disparityFloat, cloud, q, true, CV_32F);
      anchorPoints = static_cast<std::size_t>(cv::countNonZero(disparityFloat > 0.0f));
    },
    repeats);

  struct Row
  {
    const char* Name;
    double Seconds;
    std::size_t Points;
  };
  std::vector<Row> rows;
  rows.push_back({ "OpenCV: remap + StereoSGBM + reprojectImageTo3D (anchor)", anchor, anchorPoints });
  for (rec::DisparityMethod method : { rec::DisparityMethod::SemiGlobal, rec::DisparityMethod::SemiGlobalThreeWay })
  {
    options.Disparity.Method = method;
    const bool threeWay = method == rec::DisparityMethod::SemiGlobalThreeWay;
    std::size_t points = 0;
    const double reconstruct = SecondsPerCall(
      [&] { points = rec::ReconstructStereoPair(rig, leftImage, rightImage, rec::Image(), options).PointsInCamera.size(); },
      repeats);
    rows.push_back({ threeWay ? "LapNav reconstruction, SGBM 3-way, midpoint" : "LapNav reconstruction, SGBM, midpoint",
      reconstruct, points });
    std::size_t filtered = 0;
    const double withFilter = SecondsPerCall(
      [&] {
        const rec::StereoPatch patch = rec::ReconstructStereoPair(rig, leftImage, rightImage, rec::Image(), options);
        filtered = rec::FilterCloud(rec::ToCloud(patch), filter).Positions.size();
      },
      repeats);
    rows.push_back({ threeWay ? "LapNav + voxel 1 mm + outlier removal, SGBM 3-way"
                              : "LapNav + voxel 1 mm + outlier removal, SGBM",
      withFilter, filtered });
  }
  std::printf("bench_reconstruction: 720x576 pair, 64 disparities, block 5, %d repeats, %d threads\n", repeats,
    cv::getNumThreads());
  std::printf("%-58s %10s %10s %10s %10s\n", "pipeline", "ms/pair", "pairs/s", "x anchor", "points");
  for (const Row& row : rows)
  {
    std::printf("%-58s %10.1f %10.1f %10.2f %10zu\n", row.Name, 1000.0 * row.Seconds, 1.0 / row.Seconds,
      row.Seconds / anchor, row.Points);
  }
  const double best = std::min(rows[4].Seconds, rows[2].Seconds);
  std::printf("goal >= 10 pairs/s with filtering: %s (%.1f pairs/s)\n", 1.0 / best >= 10.0 ? "met" : "NOT met",
    1.0 / best);
  return 0;
}
