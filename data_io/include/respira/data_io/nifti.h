#pragma once
// NIfTI-1 and NIfTI-2 images: reading (.nii, .nii.gz, .hdr/.img pairs, also
// .hdr.gz/.img.gz, either byte order) and writing (.nii, .nii.gz).
//
// Safety. Every header is decoded and validated by respira itself from its raw
// 348 (NIfTI-1) or 540 (NIfTI-2) bytes before anything is allocated or handed
// to nifticlib: sizeof_hdr (which also gives the version and the byte order),
// magic, dim[0] in 1..7, every used dim >= 1, no overflow in the voxel count,
// the datatype and its bitpix, vox_offset, finite pixdim/scaling and a finite,
// non-singular affine, and the data size against NiftiReadOptions::max_bytes.
// An uncompressed file must hold vox_offset + data bytes. A gzip file cannot
// be bounded exactly by its size, but deflate never expands more than 1032:1,
// so a claim beyond ~1032 x the compressed size is rejected outright (a forged
// .nii.gz claiming 10^12 voxels fails before any allocation); otherwise the
// stream is inflated chunk by chunk into a buffer whose capacity is reserved
// for the validated size but whose memory is touched only as data arrives, and
// a short stream is an error naming how much arrived. nifticlib's znzlib does the file
// I/O (plain and gzip); its own header reader is never used on untrusted input.
// Bad input throws IoError naming the file, the header field and the problem.
//
// World coordinates (the NIfTI rule, as in nifticlib and nibabel):
//   - sform_code > 0: T = [srow_x; srow_y; srow_z; 0 0 0 1]      (AffineSource::kSform)
//   - else qform_code > 0: T = [R * diag(dx, dy, qfac*dz) | qoffset]   (kQform)
//       with a = sqrt(1 - b^2 - c^2 - d^2) and
//       R = [a²+b²-c²-d²  2(bc-ad)      2(bd+ac)   ]
//           [2(bc+ad)     a²+c²-b²-d²   2(cd-ab)   ]
//           [2(bd-ac)     2(cd+ab)      a²+d²-c²-b²],
//       qfac = -1 if pixdim[0] < 0 else +1, dx,dy,dz = |pixdim[1..3]|
//       (a negative pixdim would mirror an axis: its absolute value is used,
//       with a warning, as nibabel does; nifticlib would take 1)
//       (b²+c²+d² may exceed 1 by float rounding, 3 float eps as in nibabel;
//       then a = 0; more is an error).
//   - else (kNone): T = diag(|pixdim[1]|, |pixdim[2]|, |pixdim[3]|, 1): the voxel
//     (0,0,0) sits at the world origin, axes along +x,+y,+z (RAS). This is the
//     ANALYZE-style fallback of the NIfTI standard and of nifticlib. NOTE:
//     nibabel's fallback differs: it centres the volume, i.e. it puts the
//     origin at the voxel ((nx-1)/2, (ny-1)/2, (nz-1)/2) and flips x
//     (diag(-dx, dy, dz) with a matching offset). respira does not centre.
// The matrix is RAS (NIfTI's convention: +x right, +y anterior, +z superior),
// in metres: lengths are converted from xyzt_units (m, mm, um); a space unit
// code of 0 (unknown) is read as mm with a warning. LPS (ITK, 3D Slicer) is RAS
// with x and y negated: Volume::T_lps_from_voxel().
//
// Voxel values: data[i + nx*(j + ny*(k + nz*t))] = raw * scl_slope + scl_inter,
// computed in double and stored as float. A slope of 0 or a non-finite slope
// means no scaling (as nibabel); a finite slope with a non-finite intercept is
// an error. Slope 1 with intercept 0 is skipped as the identity, so float32
// voxels come through bit-exact (-0.0 and NaN payloads included). Only 3D and 4D images are supported (dim[5..7] must be 1); 1D and 2D
// images are read with the missing dims as 1.
#include <array>
#include <functional>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "respira/data_io/volume.h"

namespace respira::data_io {

struct NiftiReadOptions {
  // Upper bound on the voxel data, checked against the header before any
  // allocation: max(bytes per stored voxel, 4) * voxel count (the 4 is the
  // float that respira keeps per voxel). Default 4 GiB.
  uint64_t max_bytes = 4ull << 30;
  // false: validate and return the header only (Volume::data stays empty).
  bool read_data = true;
  // Called as the voxel data is read, with the bytes of voxel data read so
  // far and the total (the header's voxel count x bytes per voxel): once per
  // MiB and once at the end. For progress on a terminal (a large .nii.gz
  // takes tens of seconds); empty: not called.
  std::function<void(uint64_t done_bytes, uint64_t total_bytes)> progress;
};

enum class NiftiByteOrder { kLittleEndian, kBigEndian };
const char* NiftiByteOrderToString(NiftiByteOrder b);  // "little" / "big"

// The validated header, as stored plus what respira derives from it.
struct NiftiHeaderInfo {
  int version = 1;           // 1 (NIfTI-1, 348-byte header) or 2 (NIfTI-2, 540)
  bool single_file = true;   // magic n+1/n+2 (.nii) vs ni1/ni2 (.hdr + .img)
  NiftiByteOrder byte_order = NiftiByteOrder::kLittleEndian;
  std::array<int64_t, 8> dim{};         // raw dim[0..7]
  std::array<int64_t, 4> dims{0, 0, 0, 1};  // nx, ny, nz, nt (1 where absent)
  int datatype = 0;                     // NIfTI code (2 uint8, 4 int16, ...)
  std::string datatype_name;            // "uint8", "int16", "float32", ...
  int bitpix = 0;
  int bytes_per_voxel = 0;
  std::array<double, 8> pixdim{};       // raw pixdim[0..7], in the file's units
  int xyzt_units = 0;                   // raw code
  std::string space_unit;               // "m", "mm", "um", "unknown (read as mm)"
  std::string time_unit;                // "s", "ms", "us", "Hz", "ppm", "rad/s", "unknown"
  double metres_per_space_unit = 1e-3;
  int qform_code = 0;
  int sform_code = 0;
  double scl_slope = 0.0;               // raw
  double scl_inter = 0.0;               // raw
  bool scaling_applied = false;         // slope finite, nonzero, and not the identity (1, 0)
  std::string descrip;
  int64_t vox_offset = 0;               // byte offset of the data in its file
  uint64_t data_bytes = 0;              // voxel count * bytes_per_voxel
  AffineSource affine_source = AffineSource::kNone;
  Eigen::Matrix4d T_ras_from_voxel = Eigen::Matrix4d::Identity();  // metres
  Eigen::Vector3d voxel_size_m = Eigen::Vector3d::Ones();          // |pixdim[1..3]| in m
  double frame_interval_s = 0.0;        // pixdim[4] in s when the time unit is s/ms/us
  std::vector<std::string> warnings;    // e.g. unknown space unit read as mm

  int64_t VoxelCount() const { return dims[0] * dims[1] * dims[2] * dims[3]; }
  Eigen::Matrix4d T_lps_from_voxel() const;
};

// Validates a header held in memory: `bytes` starts at the header (not
// gzip-compressed); `size` is how many bytes are available (>= 348 or 540).
// `name` only labels errors. Checks everything that does not need the file:
// the data size against options.max_bytes, but not the file length.
NiftiHeaderInfo ParseNiftiHeader(const uint8_t* bytes, size_t size, const std::string& name,
                                 const NiftiReadOptions& options = {});

// Reads and validates the header of a file (.nii, .nii.gz, .hdr, .hdr.gz, or
// the .img of a pair); for uncompressed data also checks the data file is
// long enough.
NiftiHeaderInfo ReadNiftiHeader(const std::string& path, const NiftiReadOptions& options = {});

// Everything a read produces. scaled_sum is accumulated in double from the
// double-precision scaled values (before they are rounded to float), ignoring
// NaN; it is what nibabel's get_fdata().sum() reports (NaN ignored).
struct NiftiReadResult {
  NiftiHeaderInfo header;
  Volume volume;
  double scaled_sum = 0.0;
  int64_t nan_count = 0;
  std::vector<std::string> warnings;  // same as header.warnings (+ read-time ones)
};

NiftiReadResult ReadNiftiWithInfo(const std::string& path, const NiftiReadOptions& options = {});

// ReadNiftiWithInfo(path, options).volume; warnings appended if non-null.
Volume ReadNifti(const std::string& path, const NiftiReadOptions& options = {},
                 std::vector<std::string>* warnings = nullptr);

// The same read from bytes in memory: a single-file image (n+1/n+2), plain or
// gzip-compressed (detected from the gzip magic). Used by the fuzzer.
NiftiReadResult ReadNiftiFromMemory(const uint8_t* bytes, size_t size, const std::string& name,
                                    const NiftiReadOptions& options = {});

struct NiftiWriteOptions {
  // NIfTI datatype code of the stored voxels: 2 (uint8), 4 (int16) or 16
  // (float32); 0 = Volume::datatype if it is one of these, else float32.
  // Integer types require every value to be an integer in range (no silent
  // rounding or clamping; NaN is an error).
  int datatype = 0;
  // sform_code and qform_code written: 1 (scanner) or 2 (aligned).
  int xform_code = 2;
  std::string descrip = "respira";  // at most 79 characters are kept
};

// Writes a NIfTI-1 single file, .nii or .nii.gz (by the extension), in the host
// byte order, atomically. Header: sform = T_ras_from_voxel in mm (float32),
// qform = its rotation/zoom decomposition (nifticlib's nifti_mat44_to_quatern;
// exact for rigid+zoom affines, an approximation under shear), pixdim[1..3] =
// the column norms in mm, pixdim[4] = frame_interval_s, xyzt_units = mm + s,
// scl_slope 1, scl_inter 0, vox_offset 352. Voxels round-trip bit-exactly
// (float32 including NaN payloads; integer types exactly).
void WriteNifti(const std::string& path, const Volume& volume, const NiftiWriteOptions& options = {});

// Sum of the voxel values (in double) ignoring NaN, and the NaN count.
double SumIgnoringNaN(const Volume& volume);
int64_t CountNaN(const Volume& volume);

}  // namespace respira::data_io
