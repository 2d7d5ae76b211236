#pragma once
// Private helpers shared by the NIfTI reader and writer.
#include <cstddef>
#include <cstdint>

#include "respira/data_io/nifti.h"

namespace respira::data_io::nifti_internal {

struct DatatypeInfo {
  int code;
  const char* name;
  int bytes;       // bytes per voxel (0 for the 1-bit type)
  bool supported;  // respira reads it
};

// nullptr for a code that is not a NIfTI datatype.
const DatatypeInfo* FindDatatype(int code);

// Header sizes and the offset at which single-file data may start.
constexpr int kNifti1HeaderBytes = 348;
constexpr int kNifti2HeaderBytes = 540;
constexpr int kNifti1MinSingleOffset = 352;  // header + 4-byte extender
constexpr int kNifti2MinSingleOffset = 544;

// Converts `count` stored voxels at `src` (file byte order; `swap` when it is
// not the host's) to float: out[i] = scale ? raw*slope + inter : raw, computed
// in double. Adds the double values to *sum (NaN skipped) and counts NaN.
void DecodeVoxels(const uint8_t* src, size_t count, const NiftiHeaderInfo& h, bool swap,
                  float* out, double* sum, int64_t* nan_count);

bool HostIsLittleEndian();

}  // namespace respira::data_io::nifti_internal
