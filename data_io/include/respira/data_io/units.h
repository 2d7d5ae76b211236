#pragma once
// Length units at the file boundary. Inside respira every length is in metres
// (SI); files in millimetres are converted when read and written.
#include <optional>
#include <string>

namespace respira::data_io {

enum class LengthUnit { kMetre, kMillimetre };

// "m" / "mm" (also accepts "meter(s)", "metre(s)", "millimeter(s)", ...).
std::optional<LengthUnit> LengthUnitFromString(const std::string& s);
const char* LengthUnitToString(LengthUnit u);  // "m" or "mm"
// Factor that converts a length in `u` to metres (1 or 1e-3).
double MetresPer(LengthUnit u);

}  // namespace respira::data_io
