// bench_reconstruction: time per 720x576 stereo pair, rectification to the
// filtered point cloud, against OpenCV's own pipeline measured in the same
// run (remap with the same maps, StereoSGBM with the same parameters,
// reprojectImageTo3D), interleaved with every configuration so that both see
// the same load on a shared machine. Stage times come from the reconstruction's
// progress callback. The pair is synthetic: a random texture and its copy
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
#include <string>
#include <thread>
#include <utility>
#include <vector>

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
  const auto runAnchor = [&] {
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
  };
  // The anchor runs interleaved with every configuration (below), so that on
  // a shared machine both see the same load; this is its total.
  double anchorTotal = 0.0;
  int anchorRuns = 0;
  runAnchor(); // warm up
  const auto timedAnchor = [&] {
    const auto start = std::chrono::steady_clock::now();
    runAnchor();
    anchorTotal += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ++anchorRuns;
  };

  struct Row
  {
    std::string Name;
    double Seconds;
    std::size_t Points;
  };
  std::vector<Row> rows;

  // Stage times of one configuration, through the progress callback's stage
  // boundaries, averaged over the repeats.
  struct Stages
  {
    double Rectification = 0.0, Disparity = 0.0, Triangulation = 0.0, Voxel = 0.0, Outliers = 0.0;
    std::size_t Points = 0, Filtered = 0;
  };
  using Clock = std::chrono::steady_clock;
  const auto seconds = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  const auto runPipeline = [&](rec::DisparityMethod method, const rec::OutlierOptions& outliers, Stages& total) {
    rec::ReconstructionOptions o = options;
    o.Disparity.Method = method;
    Clock::time_point marks[4];
    o.Progress = [&marks](double, const std::string& stage) {
      const int i = stage == "rectification" ? 0 : stage == "disparity" ? 1 : stage == "triangulation" ? 2 : 3;
      marks[i] = Clock::now();
    };
    rec::StereoPatch patch = rec::ReconstructStereoPair(rig, leftImage, rightImage, rec::Image(), o);
    total.Points = patch.PointsInCamera.size();
    const Clock::time_point t0 = Clock::now();
    const rec::ColouredPoints voxels = rec::VoxelGridFilter(rec::ToCloud(std::move(patch)), filter.VoxelSize);
    const Clock::time_point t1 = Clock::now();
    const rec::ColouredPoints cleaned = rec::RemoveStatisticalOutliers(voxels, outliers);
    const Clock::time_point t2 = Clock::now();
    total.Rectification += seconds(marks[0], marks[1]);
    total.Disparity += seconds(marks[1], marks[2]);
    total.Triangulation += seconds(marks[2], t0);
    total.Voxel += seconds(t0, t1);
    total.Outliers += seconds(t1, t2);
    total.Filtered = cleaned.Positions.size();
  };
  struct Config
  {
    std::string Name;
    rec::DisparityMethod Method;
    rec::OutlierOptions Outliers;
  };
  rec::OutlierOptions grid;
  rec::OutlierOptions gridOneThread;
  gridOneThread.Threads = 1;
  rec::OutlierOptions tree;
  tree.Search = rec::NeighbourSearch::KdTree;
  tree.Threads = 1;
  const std::vector<Config> configs = {
    { "LapNav default: SGBM 3-way, voxel 1 mm, outliers (grid, 2 threads)", rec::DisparityMethod::SemiGlobalThreeWay, grid },
    { "  same, outliers on 1 thread", rec::DisparityMethod::SemiGlobalThreeWay, gridOneThread },
    { "  same, outliers by k-d tree, 1 thread (before)", rec::DisparityMethod::SemiGlobalThreeWay, tree },
    { "LapNav SGBM (5 directions), voxel 1 mm, outliers (grid)", rec::DisparityMethod::SemiGlobal, grid },
  };
  std::vector<Stages> stages(configs.size());
  for (std::size_t c = 0; c < configs.size(); ++c)
  {
    Stages warm;
    runPipeline(configs[c].Method, configs[c].Outliers, warm);
    for (int i = 0; i < repeats; ++i)
    {
      timedAnchor();
      runPipeline(configs[c].Method, configs[c].Outliers, stages[c]);
    }
    Stages& s = stages[c];
    for (double* v : { &s.Rectification, &s.Disparity, &s.Triangulation, &s.Voxel, &s.Outliers })
    {
      *v /= repeats;
    }
    s.Points = warm.Points;
    s.Filtered = warm.Filtered;
    rows.push_back({ configs[c].Name, s.Rectification + s.Disparity + s.Triangulation + s.Voxel + s.Outliers,
      s.Filtered });
  }

  const double anchor = anchorTotal / anchorRuns;
  rows.insert(rows.begin(), { "OpenCV: remap + StereoSGBM + reprojectImageTo3D (anchor)", anchor, anchorPoints });

  // The other order, once: outlier removal on every point of the patch, then
  // the voxel grid (what the filtering would cost without the voxel grid first).
  double otherOrder = 0.0;
  std::size_t otherPoints = 0;
  const bool skipOtherOrder = argc > 2 && std::strcmp(argv[2], "--no-other-order") == 0;
  if (!skipOtherOrder)
  {
    rec::ReconstructionOptions o = options;
    o.Disparity.Method = rec::DisparityMethod::SemiGlobalThreeWay;
    const rec::StereoPatch patch = rec::ReconstructStereoPair(rig, leftImage, rightImage, rec::Image(), o);
    const Clock::time_point t0 = Clock::now();
    const rec::ColouredPoints cleaned = rec::RemoveStatisticalOutliers(rec::ToCloud(patch), grid);
    otherPoints = rec::VoxelGridFilter(cleaned, filter.VoxelSize).Positions.size();
    otherOrder = seconds(t0, Clock::now());
  }

  std::printf("bench_reconstruction: 720x576 pair, 64 disparities, block 5, %d repeats, %d OpenCV threads, %u cores\n",
    repeats, cv::getNumThreads(), std::thread::hardware_concurrency());
  std::printf("%-72s %9s %9s %9s %8s\n", "pipeline", "ms/pair", "pairs/s", "x anchor", "points");
  for (const Row& row : rows)
  {
    std::printf("%-72s %9.1f %9.1f %9.2f %8zu\n", row.Name.c_str(), 1000.0 * row.Seconds, 1.0 / row.Seconds,
      row.Seconds / anchor, row.Points);
  }
  std::printf("\nstage times, ms per pair (x anchor)\n");
  std::printf("%-72s %13s %13s %13s %13s %13s\n", "pipeline", "rectify", "match", "triangulate", "voxel grid",
    "outliers");
  for (std::size_t c = 0; c < configs.size(); ++c)
  {
    const Stages& s = stages[c];
    std::printf("%-72s", configs[c].Name.c_str());
    for (double v : { s.Rectification, s.Disparity, s.Triangulation, s.Voxel, s.Outliers })
    {
      std::printf(" %6.1f (%.2f)", 1000.0 * v, v / anchor);
    }
    std::printf("\n");
  }
  std::printf("patch %zu points -> voxel means -> %zu after outlier removal\n", stages[0].Points, stages[0].Filtered);
  if (!skipOtherOrder)
  {
    std::printf("other order (outliers on all %zu points, then voxel grid): filtering %.1f ms (%.2f x anchor), %zu "
                "points\n",
      stages[0].Points, 1000.0 * otherOrder, otherOrder / anchor, otherPoints);
  }
  const double best = rows[1].Seconds;
  // The goal is absolute (10 pairs/s on this 2-core machine); the ratio is
  // what stays comparable when the machine is busy: at the goal rate the
  // pipeline may take (anchor rate / 10) times the anchor's time.
  std::printf("default pipeline: %.1f pairs/s here, %.2f x the anchor's time (goal 10 pairs/s: at most %.2f x "
              "anchor at this anchor rate)\n",
    1.0 / best, best / anchor, (1.0 / anchor) / 10.0);
  return 0;
}
