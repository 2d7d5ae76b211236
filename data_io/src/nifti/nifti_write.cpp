// Writing NIfTI-1 single files (.nii, .nii.gz). nifticlib supplies the header
// struct, the qform decomposition and the (gzip) file I/O; the file is written
// to a temporary name and renamed into place.
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#define HAVE_ZLIB 1
#include <nifti1_io.h>

#include <Eigen/Dense>

#include "nifti/nifti_internal.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/nifti.h"

namespace respira::data_io {
namespace {

bool EndsWithNoCase(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  for (size_t i = 0; i < suffix.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + i])) != suffix[i]) return false;
  return true;
}

template <typename T>
void CheckIntegral(const std::vector<float>& data, const std::string& path, const char* type_name) {
  const double lo = static_cast<double>(std::numeric_limits<T>::min());
  const double hi = static_cast<double>(std::numeric_limits<T>::max());
  for (size_t i = 0; i < data.size(); ++i) {
    const double v = data[i];
    if (!(v >= lo && v <= hi) || v != std::floor(v))
      throw IoError(path, "datatype",
                    std::string("voxel ") + std::to_string(i) + " has value " + std::to_string(v) +
                        ", which is not a " + type_name + " integer (write as float32, or round first)");
  }
}

template <typename T>
void AppendConverted(const float* src, size_t n, std::vector<uint8_t>* out) {
  out->resize(n * sizeof(T));
  for (size_t i = 0; i < n; ++i) {
    const T v = static_cast<T>(src[i]);
    std::memcpy(out->data() + i * sizeof(T), &v, sizeof(T));
  }
}

}  // namespace

void WriteNifti(const std::string& path, const Volume& volume, const NiftiWriteOptions& options) {
  bool gz;
  if (EndsWithNoCase(path, ".nii.gz"))
    gz = true;
  else if (EndsWithNoCase(path, ".nii"))
    gz = false;
  else
    throw IoError(path, "", "cannot write NIfTI here: the file name must end in .nii or .nii.gz");

  // --- what is written must itself be a valid image
  for (int i = 0; i < 4; ++i)
    if (volume.dims[static_cast<size_t>(i)] < 1 || volume.dims[static_cast<size_t>(i)] > 32767)
      throw IoError(path, "dim[" + std::to_string(i + 1) + "]",
                    "is " + std::to_string(volume.dims[static_cast<size_t>(i)]) +
                        ", expected 1..32767 (the NIfTI-1 limit)");
  const uint64_t nvox = static_cast<uint64_t>(volume.nx() * volume.ny() * volume.nz() * volume.nt());
  if (volume.data.size() != nvox)
    throw IoError(path, "data",
                  "holds " + std::to_string(volume.data.size()) + " values, dims say " + std::to_string(nvox));
  const Eigen::Matrix4d& T = volume.T_ras_from_voxel;
  if (!T.allFinite()) throw IoError(path, "T_ras_from_voxel", "has a non-finite entry");
  if (T(3, 0) != 0 || T(3, 1) != 0 || T(3, 2) != 0 || T(3, 3) != 1)
    throw IoError(path, "T_ras_from_voxel", "bottom row must be 0 0 0 1");
  {
    const Eigen::Matrix3d A = T.topLeftCorner<3, 3>();
    const double norms = A.col(0).norm() * A.col(1).norm() * A.col(2).norm();
    if (!(norms > 0) || !(std::abs(A.determinant()) > 1e-6 * norms))
      throw IoError(path, "T_ras_from_voxel", "is singular");
  }
  if (options.xform_code != 1 && options.xform_code != 2)
    throw IoError(path, "xform_code", "must be 1 (scanner) or 2 (aligned), got " + std::to_string(options.xform_code));

  int datatype = options.datatype;
  if (datatype == 0)
    datatype = (volume.datatype == DT_UINT8 || volume.datatype == DT_INT16 || volume.datatype == DT_FLOAT32)
                   ? volume.datatype
                   : DT_FLOAT32;
  int bytes;
  switch (datatype) {
    case DT_UINT8: bytes = 1; CheckIntegral<uint8_t>(volume.data, path, "uint8"); break;
    case DT_INT16: bytes = 2; CheckIntegral<int16_t>(volume.data, path, "int16"); break;
    case DT_FLOAT32: bytes = 4; break;
    default:
      throw IoError(path, "datatype",
                    "code " + std::to_string(datatype) + " cannot be written; use 2 (uint8), 4 (int16) or 16 (float32)");
  }

  // --- header, in mm (NIFTI_UNITS_MM) and s
  nifti_1_header h;
  std::memset(&h, 0, sizeof h);
  h.sizeof_hdr = 348;
  h.dim[0] = static_cast<short>(volume.nt() > 1 ? 4 : 3);
  for (int i = 0; i < 4; ++i) h.dim[i + 1] = static_cast<short>(volume.dims[static_cast<size_t>(i)]);
  for (int i = 5; i < 8; ++i) h.dim[i] = 1;
  h.datatype = static_cast<short>(datatype);
  h.bitpix = static_cast<short>(8 * bytes);
  const Eigen::Matrix4d T_mm = [&] {
    Eigen::Matrix4d M = T;
    M.topRows<3>() *= 1e3;
    return M;
  }();
  mat44 m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.m[r][c] = static_cast<float>(T_mm(r, c));
  float qb, qc, qd, qx, qy, qz, dx, dy, dz, qfac;
  nifti_mat44_to_quatern(m, &qb, &qc, &qd, &qx, &qy, &qz, &dx, &dy, &dz, &qfac);
  h.pixdim[0] = qfac;
  h.pixdim[1] = dx;
  h.pixdim[2] = dy;
  h.pixdim[3] = dz;
  h.pixdim[4] = volume.nt() > 1 ? static_cast<float>(volume.frame_interval_s) : 0.0f;
  for (int i = 5; i < 8; ++i) h.pixdim[i] = 1.0f;
  h.vox_offset = 352.0f;
  h.scl_slope = 1.0f;
  h.scl_inter = 0.0f;
  h.xyzt_units = static_cast<char>(NIFTI_UNITS_MM | NIFTI_UNITS_SEC);
  std::strncpy(h.descrip, options.descrip.c_str(), sizeof h.descrip - 1);
  h.qform_code = static_cast<short>(options.xform_code);
  h.sform_code = static_cast<short>(options.xform_code);
  h.quatern_b = qb;
  h.quatern_c = qc;
  h.quatern_d = qd;
  h.qoffset_x = qx;
  h.qoffset_y = qy;
  h.qoffset_z = qz;
  for (int c = 0; c < 4; ++c) {
    h.srow_x[c] = m.m[0][c];
    h.srow_y[c] = m.m[1][c];
    h.srow_z[c] = m.m[2][c];
  }
  std::memcpy(h.magic, "n+1\0", 4);

  WriteAtomically(path, [&](const std::string& tmp) {
    znzFile fp = znzopen(tmp.c_str(), "wb", gz ? 1 : 0);
    if (znz_isnull(fp)) throw IoError(path, "", std::string("cannot open for writing: ") + std::strerror(errno));
    bool ok = znzwrite(&h, 1, sizeof h, fp) == sizeof h;
    const uint8_t extender[4] = {0, 0, 0, 0};  // no extensions
    ok = ok && znzwrite(extender, 1, 4, fp) == 4;
    std::vector<uint8_t> buf;
    constexpr size_t kChunk = size_t(1) << 18;
    for (size_t i = 0; ok && i < volume.data.size(); i += kChunk) {
      const size_t n = std::min(kChunk, volume.data.size() - i);
      const float* src = volume.data.data() + i;
      switch (datatype) {
        case DT_UINT8: AppendConverted<uint8_t>(src, n, &buf); break;
        case DT_INT16: AppendConverted<int16_t>(src, n, &buf); break;
        default:  // float32: a plain byte copy keeps every bit (NaN payloads too)
          buf.resize(n * 4);
          std::memcpy(buf.data(), src, n * 4);
          break;
      }
      ok = znzwrite(buf.data(), 1, buf.size(), fp) == buf.size();
    }
    const int close_rc = znzclose(fp);
    if (!ok || close_rc != 0) throw IoError(path, "", "write failed (disk full?)");
  });
}

}  // namespace respira::data_io
