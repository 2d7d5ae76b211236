// Decoding and validation of raw NIfTI-1/NIfTI-2 headers. Nothing here trusts a
// header field before checking it; the offsets are checked at compile time
// against nifticlib's own struct definitions.
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>

#include <Eigen/Dense>
#include <nifti1.h>
#include <nifti2.h>

#include "nifti/nifti_internal.h"
#include "respira/data_io/error.h"
#include "respira/data_io/nifti.h"

namespace respira::data_io {
namespace nifti_internal {

namespace {
constexpr DatatypeInfo kDatatypes[] = {
    {1, "binary", 0, false},      {2, "uint8", 1, true},        {4, "int16", 2, true},
    {8, "int32", 4, true},        {16, "float32", 4, true},     {32, "complex64", 8, false},
    {64, "float64", 8, true},     {128, "rgb24", 3, false},     {256, "int8", 1, true},
    {512, "uint16", 2, true},     {768, "uint32", 4, true},     {1024, "int64", 8, true},
    {1280, "uint64", 8, true},    {1536, "float128", 16, false}, {1792, "complex128", 16, false},
    {2048, "complex256", 32, false}, {2304, "rgba32", 4, false},
};
}  // namespace

const DatatypeInfo* FindDatatype(int code) {
  for (const auto& d : kDatatypes)
    if (d.code == code) return &d;
  return nullptr;
}

bool HostIsLittleEndian() {
  const uint16_t one = 1;
  uint8_t b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

}  // namespace nifti_internal

namespace {
using namespace nifti_internal;

// NIfTI-1 field offsets (nifti1.h).
static_assert(sizeof(nifti_1_header) == 348, "nifti_1_header layout");
static_assert(offsetof(nifti_1_header, dim) == 40, "dim");
static_assert(offsetof(nifti_1_header, datatype) == 70, "datatype");
static_assert(offsetof(nifti_1_header, bitpix) == 72, "bitpix");
static_assert(offsetof(nifti_1_header, pixdim) == 76, "pixdim");
static_assert(offsetof(nifti_1_header, vox_offset) == 108, "vox_offset");
static_assert(offsetof(nifti_1_header, scl_slope) == 112, "scl_slope");
static_assert(offsetof(nifti_1_header, xyzt_units) == 123, "xyzt_units");
static_assert(offsetof(nifti_1_header, descrip) == 148, "descrip");
static_assert(offsetof(nifti_1_header, qform_code) == 252, "qform_code");
static_assert(offsetof(nifti_1_header, quatern_b) == 256, "quatern_b");
static_assert(offsetof(nifti_1_header, srow_x) == 280, "srow_x");
static_assert(offsetof(nifti_1_header, magic) == 344, "magic");
// NIfTI-2 field offsets (nifti2.h).
static_assert(sizeof(nifti_2_header) == 540, "nifti_2_header layout");
static_assert(offsetof(nifti_2_header, magic) == 4, "magic");
static_assert(offsetof(nifti_2_header, datatype) == 12, "datatype");
static_assert(offsetof(nifti_2_header, dim) == 16, "dim");
static_assert(offsetof(nifti_2_header, pixdim) == 104, "pixdim");
static_assert(offsetof(nifti_2_header, vox_offset) == 168, "vox_offset");
static_assert(offsetof(nifti_2_header, scl_slope) == 176, "scl_slope");
static_assert(offsetof(nifti_2_header, descrip) == 240, "descrip");
static_assert(offsetof(nifti_2_header, qform_code) == 344, "qform_code");
static_assert(offsetof(nifti_2_header, quatern_b) == 352, "quatern_b");
static_assert(offsetof(nifti_2_header, srow_x) == 400, "srow_x");
static_assert(offsetof(nifti_2_header, xyzt_units) == 500, "xyzt_units");

// Reads little/big-endian scalars at a byte offset of the header.
class FieldReader {
 public:
  FieldReader(const uint8_t* p, bool swap) : p_(p), swap_(swap) {}
  template <typename T>
  T Get(size_t offset) const {
    uint8_t b[sizeof(T)];
    std::memcpy(b, p_ + offset, sizeof(T));
    if (swap_)
      for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
  }
  std::string Text(size_t offset, size_t n) const {
    const char* s = reinterpret_cast<const char*>(p_ + offset);
    size_t len = 0;
    while (len < n && s[len] != '\0') ++len;
    return std::string(s, len);
  }

 private:
  const uint8_t* p_;
  bool swap_;
};

std::string Num(double v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

std::string Printable(const uint8_t* p, size_t n) {
  std::string s;
  for (size_t i = 0; i < n; ++i) {
    const unsigned c = p[i];
    if (c >= 32 && c < 127) {
      s += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      s += buf;
    }
  }
  return s;
}

// The raw fields that matter, in host order and widened.
struct Raw {
  int version = 1;
  bool swapped = false;
  bool single_file = true;
  int64_t dim[8] = {};
  double pixdim[8] = {};
  int datatype = 0;
  int bitpix = 0;
  double vox_offset = 0;  // float in NIfTI-1, int64 in NIfTI-2
  double scl_slope = 0, scl_inter = 0;
  int xyzt_units = 0;
  int qform_code = 0, sform_code = 0;
  double quatern[3] = {}, qoffset[3] = {};
  double srow[3][4] = {};
  std::string descrip;
};

Raw Decode(const uint8_t* bytes, size_t size, const std::string& name) {
  if (bytes == nullptr || size < 4)
    throw IoError(name, "sizeof_hdr", "file too short for a NIfTI header (" + std::to_string(size) +
                                          " bytes, need at least 348)");
  int32_t sizeof_hdr;
  std::memcpy(&sizeof_hdr, bytes, 4);
  int32_t swapped_size = static_cast<int32_t>(__builtin_bswap32(static_cast<uint32_t>(sizeof_hdr)));
  Raw r;
  if (sizeof_hdr == kNifti1HeaderBytes || sizeof_hdr == kNifti2HeaderBytes) {
    r.swapped = false;
  } else if (swapped_size == kNifti1HeaderBytes || swapped_size == kNifti2HeaderBytes) {
    r.swapped = true;
    sizeof_hdr = swapped_size;
  } else {
    throw IoError(name, "sizeof_hdr",
                  "is " + std::to_string(sizeof_hdr) + " (byte-swapped " + std::to_string(swapped_size) +
                      "), expected 348 (NIfTI-1) or 540 (NIfTI-2): not a NIfTI file");
  }
  r.version = sizeof_hdr == kNifti1HeaderBytes ? 1 : 2;
  if (size < static_cast<size_t>(sizeof_hdr))
    throw IoError(name, "header",
                  "truncated: " + std::to_string(size) + " bytes, a NIfTI-" + std::to_string(r.version) +
                      " header needs " + std::to_string(sizeof_hdr));
  const FieldReader f(bytes, r.swapped);
  if (r.version == 1) {
    const uint8_t* m = bytes + 344;
    if (std::memcmp(m, "n+1\0", 4) == 0) {
      r.single_file = true;
    } else if (std::memcmp(m, "ni1\0", 4) == 0) {
      r.single_file = false;
    } else {
      throw IoError(name, "magic",
                    "is \"" + Printable(m, 4) +
                        "\", expected \"n+1\" or \"ni1\" (an ANALYZE 7.5 header without NIfTI magic is not supported)");
    }
    for (int i = 0; i < 8; ++i) r.dim[i] = f.Get<int16_t>(40 + 2 * i);
    r.datatype = f.Get<int16_t>(70);
    r.bitpix = f.Get<int16_t>(72);
    for (int i = 0; i < 8; ++i) r.pixdim[i] = f.Get<float>(76 + 4 * i);
    r.vox_offset = f.Get<float>(108);
    r.scl_slope = f.Get<float>(112);
    r.scl_inter = f.Get<float>(116);
    r.xyzt_units = bytes[123];
    r.descrip = f.Text(148, 80);
    r.qform_code = f.Get<int16_t>(252);
    r.sform_code = f.Get<int16_t>(254);
    for (int i = 0; i < 3; ++i) r.quatern[i] = f.Get<float>(256 + 4 * i);
    for (int i = 0; i < 3; ++i) r.qoffset[i] = f.Get<float>(268 + 4 * i);
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 4; ++c) r.srow[row][c] = f.Get<float>(280 + 16 * row + 4 * c);
  } else {
    const uint8_t* m = bytes + 4;
    static const uint8_t kTail[4] = {'\r', '\n', 0x1a, '\n'};
    if (std::memcmp(m, "n+2\0", 4) == 0) {
      r.single_file = true;
    } else if (std::memcmp(m, "ni2\0", 4) == 0) {
      r.single_file = false;
    } else {
      throw IoError(name, "magic", "is \"" + Printable(m, 8) + "\", expected \"n+2\" or \"ni2\" (NIfTI-2)");
    }
    if (std::memcmp(m + 4, kTail, 4) != 0)
      throw IoError(name, "magic",
                    "bytes 4..7 are \"" + Printable(m + 4, 4) +
                        "\", expected \\r\\n\\x1a\\n (the file was altered by a text-mode transfer?)");
    r.datatype = f.Get<int16_t>(12);
    r.bitpix = f.Get<int16_t>(14);
    for (int i = 0; i < 8; ++i) r.dim[i] = f.Get<int64_t>(16 + 8 * i);
    for (int i = 0; i < 8; ++i) r.pixdim[i] = f.Get<double>(104 + 8 * i);
    r.vox_offset = static_cast<double>(f.Get<int64_t>(168));
    r.scl_slope = f.Get<double>(176);
    r.scl_inter = f.Get<double>(184);
    r.descrip = f.Text(240, 80);
    r.qform_code = f.Get<int32_t>(344);
    r.sform_code = f.Get<int32_t>(348);
    for (int i = 0; i < 3; ++i) r.quatern[i] = f.Get<double>(352 + 8 * i);
    for (int i = 0; i < 3; ++i) r.qoffset[i] = f.Get<double>(376 + 8 * i);
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 4; ++c) r.srow[row][c] = f.Get<double>(400 + 32 * row + 8 * c);
    r.xyzt_units = f.Get<int32_t>(500);
  }
  return r;
}

// Rejects NaN/inf entries and (near-)singular linear parts.
void CheckAffine(const Eigen::Matrix4d& T, const std::string& name, const std::string& field) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c)
      if (!std::isfinite(T(r, c)))
        throw IoError(name, field,
                      "affine entry (" + std::to_string(r) + "," + std::to_string(c) + ") is " + Num(T(r, c)));
  const Eigen::Matrix3d A = T.topLeftCorner<3, 3>();
  const double norms = A.col(0).norm() * A.col(1).norm() * A.col(2).norm();
  const double det = A.determinant();
  // |det| / product of column norms is 1 for orthogonal axes and 0 for
  // degenerate ones; below 1e-6 the voxel axes are (nearly) coplanar.
  if (!(norms > 0) || !(std::abs(det) > 1e-6 * norms))
    throw IoError(name, field, "affine is singular (determinant " + Num(det) + "): voxel axes are degenerate");
}

}  // namespace

const char* NiftiByteOrderToString(NiftiByteOrder b) {
  return b == NiftiByteOrder::kLittleEndian ? "little" : "big";
}

Eigen::Matrix4d NiftiHeaderInfo::T_lps_from_voxel() const {
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip(0, 0) = -1;
  flip(1, 1) = -1;
  return flip * T_ras_from_voxel;
}

NiftiHeaderInfo ParseNiftiHeader(const uint8_t* bytes, size_t size, const std::string& name,
                                 const NiftiReadOptions& options) {
  const Raw r = Decode(bytes, size, name);
  NiftiHeaderInfo h;
  h.version = r.version;
  h.single_file = r.single_file;
  const bool host_le = HostIsLittleEndian();
  h.byte_order = (host_le != r.swapped) ? NiftiByteOrder::kLittleEndian : NiftiByteOrder::kBigEndian;

  // --- dimensions
  for (int i = 0; i < 8; ++i) h.dim[static_cast<size_t>(i)] = r.dim[i];
  const int64_t ndim = r.dim[0];
  if (ndim < 1 || ndim > 7)
    throw IoError(name, "dim[0]", "is " + std::to_string(ndim) + ", expected 1..7");
  for (int i = 1; i <= ndim; ++i)
    if (r.dim[i] < 1)
      throw IoError(name, "dim[" + std::to_string(i) + "]",
                    "is " + std::to_string(r.dim[i]) + ", expected >= 1");
  for (int i = 5; i <= ndim; ++i)
    if (r.dim[i] != 1)
      throw IoError(name, "dim[" + std::to_string(i) + "]",
                    "is " + std::to_string(r.dim[i]) + ": only 3D and 4D images are supported (dims 5..7 must be 1)");
  for (int i = 0; i < 4; ++i) h.dims[static_cast<size_t>(i)] = (i + 1 <= ndim) ? r.dim[i + 1] : 1;

  // --- datatype
  h.datatype = r.datatype;
  const DatatypeInfo* dt = FindDatatype(r.datatype);
  if (dt == nullptr)
    throw IoError(name, "datatype", "code " + std::to_string(r.datatype) + " is not a NIfTI datatype");
  h.datatype_name = dt->name;
  if (!dt->supported)
    throw IoError(name, "datatype",
                  std::string(dt->name) + " (code " + std::to_string(r.datatype) +
                      ") is not supported; respira reads uint8, int8, int16, uint16, int32, uint32, int64, "
                      "uint64, float32 and float64");
  h.bytes_per_voxel = dt->bytes;
  h.bitpix = r.bitpix;
  if (r.bitpix != 8 * dt->bytes)
    throw IoError(name, "bitpix",
                  "is " + std::to_string(r.bitpix) + " but datatype " + dt->name + " has " +
                      std::to_string(8 * dt->bytes) + " bits per voxel");

  // --- size guard: voxel count without overflow, then against the cap
  uint64_t nvox = 1;
  for (int i = 0; i < 4; ++i) {
    const uint64_t d = static_cast<uint64_t>(h.dims[static_cast<size_t>(i)]);
    if (__builtin_mul_overflow(nvox, d, &nvox))
      throw IoError(name, "dim", "the voxel count overflows 64 bits");
  }
  const uint64_t per_voxel_mem = static_cast<uint64_t>(std::max(dt->bytes, 4));
  uint64_t mem_bytes = 0, file_bytes = 0;
  if (__builtin_mul_overflow(nvox, per_voxel_mem, &mem_bytes) ||
      __builtin_mul_overflow(nvox, static_cast<uint64_t>(dt->bytes), &file_bytes))
    throw IoError(name, "dim", "the data size overflows 64 bits (" + std::to_string(nvox) + " voxels)");
  if (mem_bytes > options.max_bytes)
    throw IoError(name, "dim",
                  std::to_string(h.dims[0]) + "x" + std::to_string(h.dims[1]) + "x" + std::to_string(h.dims[2]) +
                      "x" + std::to_string(h.dims[3]) + " " + dt->name + " voxels need " +
                      std::to_string(mem_bytes) + " bytes, more than the limit of " +
                      std::to_string(options.max_bytes) + " bytes (NiftiReadOptions::max_bytes)");
  h.data_bytes = file_bytes;

  // --- vox_offset
  if (!std::isfinite(r.vox_offset) || r.vox_offset < 0 || r.vox_offset != std::floor(r.vox_offset) ||
      r.vox_offset > 9.0e15)
    throw IoError(name, "vox_offset", "is " + Num(r.vox_offset) + ", expected a non-negative whole byte offset");
  h.vox_offset = static_cast<int64_t>(r.vox_offset);
  if (r.single_file) {
    const int64_t min_off = r.version == 1 ? kNifti1MinSingleOffset : kNifti2MinSingleOffset;
    if (h.vox_offset < min_off)
      throw IoError(name, "vox_offset",
                    "is " + std::to_string(h.vox_offset) + ", inside the header: a single-file NIfTI-" +
                        std::to_string(r.version) + " needs at least " + std::to_string(min_off));
  }

  // --- scaling
  h.scl_slope = r.scl_slope;
  h.scl_inter = r.scl_inter;
  // Slope 1 with intercept 0 is the identity: skipping it keeps float32 voxels
  // bit-exact (-0.0 and NaN payloads would not survive raw * 1 + 0).
  h.scaling_applied = std::isfinite(r.scl_slope) && r.scl_slope != 0.0 && !(r.scl_slope == 1.0 && r.scl_inter == 0.0);
  if (h.scaling_applied && !std::isfinite(r.scl_inter))
    throw IoError(name, "scl_inter", "is " + Num(r.scl_inter) + " while scl_slope is " + Num(r.scl_slope));

  // --- units
  h.xyzt_units = r.xyzt_units;
  const int space = r.xyzt_units & 0x07;
  const int time = r.xyzt_units & 0x38;
  switch (space) {
    case 0:
      h.space_unit = "unknown (read as mm)";
      h.metres_per_space_unit = 1e-3;
      h.warnings.push_back(name + ": xyzt_units: space unit code 0 (unknown); lengths read as mm");
      break;
    case 1: h.space_unit = "m"; h.metres_per_space_unit = 1.0; break;
    case 2: h.space_unit = "mm"; h.metres_per_space_unit = 1e-3; break;
    case 3: h.space_unit = "um"; h.metres_per_space_unit = 1e-6; break;
    default:
      throw IoError(name, "xyzt_units", "space unit code " + std::to_string(space) + " is not 0..3 (unknown/m/mm/um)");
  }
  double seconds_per_time_unit = 0.0;
  switch (time) {
    case 0: h.time_unit = "unknown"; break;
    case 8: h.time_unit = "s"; seconds_per_time_unit = 1.0; break;
    case 16: h.time_unit = "ms"; seconds_per_time_unit = 1e-3; break;
    case 24: h.time_unit = "us"; seconds_per_time_unit = 1e-6; break;
    case 32: h.time_unit = "Hz"; break;
    case 40: h.time_unit = "ppm"; break;
    case 48: h.time_unit = "rad/s"; break;
    default: h.time_unit = "unknown"; break;
  }

  // --- pixdim, voxel size, frame interval
  for (int i = 0; i < 8; ++i) h.pixdim[static_cast<size_t>(i)] = r.pixdim[i];
  for (int i = 1; i <= 3; ++i)
    if (!std::isfinite(r.pixdim[i]))
      throw IoError(name, "pixdim[" + std::to_string(i) + "]", "is " + Num(r.pixdim[i]));
  // A negative voxel size would mirror the qform's axis. nibabel takes the
  // absolute value (with a warning), nifticlib falls back to 1: follow nibabel,
  // so that respira and the tool users check it against agree.
  if (r.pixdim[1] < 0 || r.pixdim[2] < 0 || r.pixdim[3] < 0)
    h.warnings.push_back(name + ": pixdim[1..3] = " + Num(r.pixdim[1]) + ", " + Num(r.pixdim[2]) + ", " +
                         Num(r.pixdim[3]) + ": a voxel size should be positive; the absolute values are used "
                         "(as nibabel does)");
  for (int i = 0; i < 3; ++i) {
    double d = std::abs(r.pixdim[i + 1]);
    // Unused axes of 1D/2D images often carry pixdim 0: take one unit there.
    if (d == 0.0 && i + 1 > ndim) d = 1.0;
    h.voxel_size_m[i] = d * h.metres_per_space_unit;
  }
  if (h.dims[3] > 1) {
    if (seconds_per_time_unit > 0 && std::isfinite(r.pixdim[4]) && r.pixdim[4] > 0)
      h.frame_interval_s = r.pixdim[4] * seconds_per_time_unit;
    else
      h.warnings.push_back(name + ": pixdim[4]/xyzt_units: no frame interval in s, ms or us; frame_interval_s = 0");
  }

  // --- affine
  h.qform_code = r.qform_code;
  h.sform_code = r.sform_code;
  for (const auto& [code, field] : {std::pair<int, const char*>{r.sform_code, "sform_code"},
                                    std::pair<int, const char*>{r.qform_code, "qform_code"}})
    if (code < 0 || code > 5)
      h.warnings.push_back(name + ": " + field + ": " + std::to_string(code) +
                           " is not a NIfTI xform code (0..5); the rule 'code > 0 means set' is applied");
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  std::string field;
  if (r.sform_code > 0) {
    h.affine_source = AffineSource::kSform;
    field = "srow_x/srow_y/srow_z";
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 4; ++c) T(row, c) = r.srow[row][c];
  } else if (r.qform_code > 0) {
    h.affine_source = AffineSource::kQform;
    field = "quatern_b/c/d";
    const double b = r.quatern[0], c = r.quatern[1], d = r.quatern[2];
    for (double q : {b, c, d, r.qoffset[0], r.qoffset[1], r.qoffset[2]})
      if (!std::isfinite(q)) throw IoError(name, "quatern/qoffset", "a qform parameter is " + Num(q));
    double a2 = 1.0 - (b * b + c * c + d * d);
    // nibabel's tolerance: 3 float32 epsilons of rounding in b, c, d.
    if (a2 < -3.0 * std::numeric_limits<float>::epsilon())
      throw IoError(name, field, "b^2 + c^2 + d^2 = " + Num(1.0 - a2) + " exceeds 1: not a unit quaternion");
    const double a = a2 > 0 ? std::sqrt(a2) : 0.0;
    Eigen::Matrix3d R;
    R << a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c),  //
        2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b),   //
        2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b;
    const double qfac = r.pixdim[0] < 0 ? -1.0 : 1.0;
    const Eigen::Vector3d zoom(std::abs(r.pixdim[1]), std::abs(r.pixdim[2]), qfac * std::abs(r.pixdim[3]));
    T.topLeftCorner<3, 3>() = R * zoom.asDiagonal();
    for (int i = 0; i < 3; ++i) T(i, 3) = r.qoffset[i];
  } else {
    h.affine_source = AffineSource::kNone;
    field = "pixdim";
    for (int i = 0; i < 3; ++i) T(i, i) = h.voxel_size_m[i] / h.metres_per_space_unit;
  }
  CheckAffine(T, name, field);
  T.topRows<3>() *= h.metres_per_space_unit;
  h.T_ras_from_voxel = T;
  return h;
}

}  // namespace respira::data_io
