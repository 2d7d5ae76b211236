#pragma once
// An image volume as a small value type: voxels plus the voxel-to-world affine.
// 3D or 4D (a dynamic MRI series: one 3D volume per respiratory phase).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace respira::data_io {

// Where the voxel-to-world affine came from (NIfTI's rule, as in nifticlib and
// nibabel): the sform when sform_code > 0, else the qform when qform_code > 0,
// else none (pixdim scaling with a zero origin).
enum class AffineSource { kSform, kQform, kNone };
const char* AffineSourceToString(AffineSource s);  // "sform", "qform", "none"

struct Volume {
  // Number of voxels along i, j, k and the number of frames t (1 for 3D).
  std::array<int64_t, 4> dims{0, 0, 0, 1};
  // Voxel values after scl_slope/scl_inter, x fastest, then y, z, t:
  // value(i,j,k,t) = data[i + nx*(j + ny*(k + nz*t))].
  std::vector<float> data;
  // Voxel (i, j, k, 1) to RAS world position in metres (NIfTI convention).
  Eigen::Matrix4d T_ras_from_voxel = Eigen::Matrix4d::Identity();
  AffineSource affine_source = AffineSource::kNone;
  // Voxel edge lengths in metres along i, j, k, and the frame interval in s
  // (0 when unknown or 3D).
  Eigen::Vector3d voxel_size_m = Eigen::Vector3d::Ones();
  double frame_interval_s = 0.0;
  // NIfTI datatype code of the stored data (2 uint8, 4 int16, 8 int32,
  // 16 float32, 64 float64, ...), kept for reports.
  int datatype = 0;

  int64_t nx() const { return dims[0]; }
  int64_t ny() const { return dims[1]; }
  int64_t nz() const { return dims[2]; }
  int64_t nt() const { return dims[3]; }
  int64_t VoxelsPerFrame() const { return dims[0] * dims[1] * dims[2]; }
  float at(int64_t i, int64_t j, int64_t k, int64_t t = 0) const {
    return data[static_cast<size_t>(i + dims[0] * (j + dims[1] * (k + dims[2] * t)))];
  }
  // LPS (ITK, 3D Slicer) world from voxel: RAS with x and y negated.
  Eigen::Matrix4d T_lps_from_voxel() const {
    Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
    flip(0, 0) = -1;
    flip(1, 1) = -1;
    return flip * T_ras_from_voxel;
  }
};

}  // namespace respira::data_io
