// libFuzzer target for every in-memory mesh parser (no VTK). The first byte
// selects the format (modulo the 7 parsable formats), the rest is the file.
// Any exception other than IoError, any crash, sanitizer report or leak is a
// bug; IoError is the expected answer to bad input. Parsed meshes must be
// well-formed: finite V, indices in range (checked below, aborting if not).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "respira/data_io/error.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"

using respira::data_io::MeshFormat;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const MeshFormat kFormats[] = {MeshFormat::kObj,      MeshFormat::kOff,       MeshFormat::kStlAscii,
                                        MeshFormat::kStlBinary, MeshFormat::kPlyAscii, MeshFormat::kPlyBinary,
                                        MeshFormat::kVtkLegacy};
  const MeshFormat format = kFormats[data[0] % 7];
  const std::string bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    const respira::data_io::Mesh m = respira::data_io::ParseMesh(bytes, format, "fuzz");
    if (m.V.rows() > 0 && !m.V.allFinite()) std::abort();
    if (m.F.rows() > 0 && (m.F.minCoeff() < 0 || m.F.maxCoeff() >= m.V.rows())) std::abort();
    // The checks must cope with whatever a parser accepts.
    const respira::data_io::MeshReport r = respira::data_io::CheckMesh(m);
    if (r.triangles != m.F.rows()) std::abort();
    (void)r.Summary();
  } catch (const respira::data_io::IoError&) {
  }
  return 0;
}
