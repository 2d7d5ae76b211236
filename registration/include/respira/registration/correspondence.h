#pragma once
// Correspondence estimation and rejection, swappable parts of the
// registration (STYLE.md item 20). Transform estimation is in
// transform_estimation.h. Which estimator a region gets follows its kind
// (registration.h): surfaces with triangles are matched point to surface
// (sim::SurfaceSearch, a BVH, exact closest point), point clouds point to
// point (PointIndex, a nanoflann k-d tree).
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

namespace respira::registration {

// Nearest neighbours in a fixed point set (3 by N, metres): a k-d tree
// (nanoflann, kept inside the .cpp). Queries are exact and deterministic
// (ties: the lower index).
class PointIndex {
 public:
  explicit PointIndex(Eigen::Matrix3Xd points);
  ~PointIndex();
  PointIndex(const PointIndex&) = delete;
  PointIndex& operator=(const PointIndex&) = delete;

  // Index of the nearest point to q and its squared distance (m^2).
  int Nearest(const Eigen::Vector3d& q, double* distance2_m2 = nullptr) const;
  // The k nearest (ascending distance); fewer if the set is smaller.
  void Knn(const Eigen::Vector3d& q, int k, std::vector<int>* indices,
           std::vector<double>* distance2_m2) const;
  const Eigen::Matrix3Xd& points() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Unit normals of a point set from the principal axis of least variance of
// each point's k nearest neighbours (PCA), oriented away from `centre`
// (3 by N).
Eigen::Matrix3Xd EstimateNormals(const PointIndex& index, int k, const Eigen::Vector3d& centre);

// Rejection. A robust scale of distances d (>= 0): 1.4826 * median(|d|)
// (the median absolute value; for 3D Gaussian residuals of per-axis sigma it
// is about 2.3 sigma, so thresholds below are in that unit).
double MedianAbsolute(const std::vector<double>& d);
// keep[i] = d[i] <= threshold (and finite).
std::vector<uint8_t> RejectAbove(const std::vector<double>& d, double threshold);

}  // namespace respira::registration
