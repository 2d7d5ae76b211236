// libFuzzer target for the marker parsers: C3D (binary), and the TRC, marker
// CSV and curve CSV text parsers on the same bytes. Bad input must end in an
// IoError; anything else (a crash, a sanitizer report, another exception) is
// a bug. Seeds: fuzz/corpus/c3d/.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "respira/data_io/curve.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"

namespace rd = respira::data_io;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    std::vector<std::string> warnings;
    rd::C3dReadResult r;
    const rd::MarkerTrajectories m = rd::ParseC3d(bytes, "fuzz.c3d", &warnings, &r);
    // The contract: sizes agree and missing samples are NaN.
    if (m.valid.rows() != m.positions_m.rows() || 3 * m.valid.cols() != m.positions_m.cols() ||
        static_cast<int>(m.labels.size()) != m.valid.cols())
      std::abort();
    for (int f = 0; f < m.frames(); ++f)
      for (int p = 0; p < m.points(); ++p)
        if (m.valid(f, p) != std::isfinite(m.positions_m(f, 3 * p))) std::abort();
    (void)m.ValidSumM();
  } catch (const rd::IoError&) {
  }
  try {
    (void)rd::ParseTrc(bytes, "fuzz.trc");
  } catch (const rd::IoError&) {
  }
  try {
    (void)rd::ParseMarkerCsv(bytes, "fuzz.csv");
  } catch (const rd::IoError&) {
  }
  try {
    (void)rd::ParseCurveCsv(bytes, "fuzz_curve.csv");
  } catch (const rd::IoError&) {
  }
  return 0;
}
