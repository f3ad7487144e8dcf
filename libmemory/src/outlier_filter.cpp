// One of the two translation units that include PCL (with box_segmentation.cpp).
#include "pom/memory/outlier_filter.hpp"

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "pom/memory/errors.hpp"

namespace pom {

void remove_statistical_outliers(std::vector<Eigen::Vector3d>& points, int mean_k,
                                 double stddev_mul) {
  if (mean_k < 1) {
    throw InputError("outlier removal: mean_k = " + std::to_string(mean_k) + " must be >= 1");
  }
  if (!std::isfinite(stddev_mul)) {
    throw InputError("outlier removal: stddev_mul is not finite");
  }
  // Non-finite points are outliers by definition (PCL's KdTree would skip them anyway).
  points.erase(std::remove_if(points.begin(), points.end(),
                              [](const Eigen::Vector3d& p) { return !p.allFinite(); }),
               points.end());
  if (points.size() < 3) return;
  // PCL's filter reads mean_k + 1 neighbours per point (itself included) and does not check
  // that there are that many.
  const int k = std::min<int>(mean_k, int(points.size()) - 1);

  // PCL works in float: subtract the centroid first so that world coordinates far from the
  // origin keep their precision. The kept points are copied from the double input.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  c /= double(points.size());
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(points.size());
  for (const auto& p : points) {
    const Eigen::Vector3d q = p - c;
    cloud->push_back(pcl::PointXYZ(float(q.x()), float(q.y()), float(q.z())));
  }
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
  sor.setInputCloud(cloud);
  sor.setMeanK(k);
  sor.setStddevMulThresh(stddev_mul);
  pcl::Indices kept;
  sor.filter(kept);
  std::sort(kept.begin(), kept.end());
  std::size_t w = 0;
  for (const auto i : kept) points[w++] = points[std::size_t(i)];
  points.resize(w);
}

}  // namespace pom
