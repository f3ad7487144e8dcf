#pragma once
// PCL's statistical outlier removal on a plain point vector (kept out of the public headers so
// that only one translation unit includes PCL).

#include <Eigen/Core>
#include <vector>

namespace pom {

//! Removes points whose mean distance to their `mean_k` nearest neighbours is more than
//! `stddev_mul` standard deviations above the average (pcl::StatisticalOutlierRemoval).
void remove_statistical_outliers(std::vector<Eigen::Vector3d>& points, int mean_k,
                                 double stddev_mul);

}  // namespace pom
