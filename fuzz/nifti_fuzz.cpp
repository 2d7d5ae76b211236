// libFuzzer target for the NIfTI header validation and the in-memory read path
// (plain and gzip single-file images). Any input must either parse or throw
// IoError; anything else (a crash, a sanitizer report, another exception) is a
// bug. The cap keeps the voxel buffer small; a header that claims more data
// than the input holds is rejected before allocation (plain) or as soon as the
// stream ends (gzip).
#include <cstddef>
#include <cstdint>

#include "respira/data_io/error.h"
#include "respira/data_io/nifti.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace rd = respira::data_io;
  rd::NiftiReadOptions options;
  options.max_bytes = uint64_t(1) << 24;
  try {
    const rd::NiftiHeaderInfo h = rd::ParseNiftiHeader(data, size, "fuzz.nii", options);
    (void)h;
  } catch (const rd::IoError&) {
  }
  try {
    const rd::NiftiReadResult r = rd::ReadNiftiFromMemory(data, size, "fuzz.nii", options);
    if (r.volume.data.size() != static_cast<size_t>(r.header.VoxelCount())) __builtin_trap();
  } catch (const rd::IoError&) {
  }
  return 0;
}
