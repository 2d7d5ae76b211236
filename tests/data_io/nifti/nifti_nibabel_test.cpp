// WriteNifti against nibabel (Debian's python3-nibabel) as the reference
// reader: a 4D label map with an oblique affine and anisotropic voxels, as the
// demo's synthetic MRI. nibabel must read the same sform, the same qform (a
// rigid rotation with zooms, so the quaternion is exact), the same shape and
// the same voxels.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "respira/data_io/nifti.h"

namespace rd = respira::data_io;

namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("respira_nifti_nibabel_" + std::to_string(static_cast<long>(::getpid())) + "_" + name))
      .string();
}

// Runs a command, returns its stdout (and the exit status in *rc).
std::string RunCommand(const std::string& command, int* rc) {
  std::string out;
  FILE* p = ::popen(command.c_str(), "r");
  if (p == nullptr) {
    *rc = -1;
    return out;
  }
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  *rc = ::pclose(p);
  return out;
}

// The oblique affine: rotated 20 degrees about an oblique axis, voxels of
// 2.5 x 3 x 4.5 mm, origin off the centre (metres).
Eigen::Matrix4d ObliqueAffine() {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(20 * M_PI / 180, Eigen::Vector3d(0.2, 0.4, 0.9).normalized()).toRotationMatrix();
  T.topLeftCorner<3, 3>() = R * Eigen::Vector3d(2.5e-3, 3e-3, 4.5e-3).asDiagonal();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(-0.12, 0.031, -0.2);
  return T;
}

class NiftiNibabel : public ::testing::TestWithParam<int> {};

TEST_P(NiftiNibabel, FourDimensionalObliqueLabelMapReadsTheSame) {
  const int datatype = GetParam();
  rd::Volume v;
  v.dims = {23, 17, 11, 4};
  v.T_ras_from_voxel = ObliqueAffine();
  v.frame_interval_s = 0.75;
  v.data.resize(23 * 17 * 11 * 4);
  // Two labels, 1 inside an ellipsoid that moves with the frame, 2 below it.
  for (int t = 0; t < 4; ++t)
    for (int k = 0; k < 11; ++k)
      for (int j = 0; j < 17; ++j)
        for (int i = 0; i < 23; ++i) {
          const double x = (i - 11.0) / 9, y = (j - 8.0) / 7, z = (k - 4.0 - 0.5 * t) / 4;
          const float label = x * x + y * y + z * z < 1 ? 1.0f : (k < 3 ? 2.0f : 0.0f);
          v.data[i + 23 * (j + 17 * (k + 11 * t))] = label;
        }
  rd::NiftiWriteOptions o;
  o.datatype = datatype;
  const std::string path = TempPath("labels_" + std::to_string(datatype) + ".nii.gz");
  rd::WriteNifti(path, v, o);
  const std::string script =
      "import nibabel as nib, numpy as np\n"
      "img = nib.load('" +
      path +
      "')\n"
      "d = np.asanyarray(img.dataobj)\n"
      "print(img.header.get_data_dtype().name)\n"
      "print(' '.join(str(x) for x in d.shape))\n"
      "print(' '.join(repr(float(x)) for x in img.get_sform().ravel()))\n"
      "print(' '.join(repr(float(x)) for x in img.get_qform().ravel()))\n"
      "print(int(img.header['sform_code']), int(img.header['qform_code']))\n"
      "print(' '.join(str(int((d[..., t] == l).sum())) for t in range(d.shape[3]) for l in (0, 1, 2)))\n"
      "print(repr(float(d.astype(np.float64).sum())), int(d[11, 8, 4, 0]), int(d[0, 0, 0, 3]), int(d[11, 8, "
      "1, 2]))\n";
  const std::string script_path = TempPath("read.py");
  std::ofstream(script_path) << script;
  int rc = 0;
  const std::string out = RunCommand("/usr/bin/python3 '" + script_path + "' 2>&1", &rc);
  std::filesystem::remove(script_path);
  std::filesystem::remove(path);
  ASSERT_EQ(rc, 0) << "nibabel (python3-nibabel, scripts/setup.sh) could not read the file:\n" << out;
  std::istringstream in(out);
  std::string dtype;
  in >> dtype;
  EXPECT_EQ(dtype, datatype == 2 ? "uint8" : "int16");
  int shape[4];
  for (int& s : shape) in >> s;
  EXPECT_EQ(shape[0], 23);
  EXPECT_EQ(shape[1], 17);
  EXPECT_EQ(shape[2], 11);
  EXPECT_EQ(shape[3], 4);
  const Eigen::Matrix4d T_mm = [] {
    Eigen::Matrix4d T = ObliqueAffine();
    T.topRows<3>() *= 1e3;
    return T;
  }();
  for (const char* which : {"sform", "qform"}) {
    Eigen::Matrix4d A;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) in >> A(r, c);
    // float32 storage of millimetres: ~1e-5 mm.
    EXPECT_LT((A - T_mm).cwiseAbs().maxCoeff(), 1e-4) << which << "\n" << A << "\nexpected\n" << T_mm;
  }
  int sform_code, qform_code;
  in >> sform_code >> qform_code;
  EXPECT_EQ(sform_code, 2);
  EXPECT_EQ(qform_code, 2);
  for (int t = 0; t < 4; ++t)
    for (int l = 0; l < 3; ++l) {
      int64_t n = 0;
      in >> n;
      int64_t expected = 0;
      for (int64_t q = 0; q < 23 * 17 * 11; ++q) expected += v.data[q + 23 * 17 * 11 * t] == l;
      EXPECT_EQ(n, expected) << "frame " << t << " label " << l;
    }
  double sum;
  int centre, corner, below;
  in >> sum >> centre >> corner >> below;
  ASSERT_FALSE(in.fail()) << out;
  EXPECT_DOUBLE_EQ(sum, rd::SumIgnoringNaN(v));
  EXPECT_EQ(centre, 1);
  EXPECT_EQ(corner, 2);
  EXPECT_EQ(below, 2);
  EXPECT_EQ(v.at(11, 8, 1, 2), 2.0f);
}

INSTANTIATE_TEST_SUITE_P(Uint8AndInt16, NiftiNibabel, ::testing::Values(2, 4));

}  // namespace
