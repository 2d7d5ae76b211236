#include "respira/data_io/units.h"

#include <algorithm>
#include <cctype>

namespace respira::data_io {

std::optional<LengthUnit> LengthUnitFromString(const std::string& s) {
  std::string t = s;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "m" || t == "meter" || t == "meters" || t == "metre" || t == "metres") return LengthUnit::kMetre;
  if (t == "mm" || t == "millimeter" || t == "millimeters" || t == "millimetre" || t == "millimetres")
    return LengthUnit::kMillimetre;
  return std::nullopt;
}

const char* LengthUnitToString(LengthUnit u) { return u == LengthUnit::kMetre ? "m" : "mm"; }

double MetresPer(LengthUnit u) { return u == LengthUnit::kMetre ? 1.0 : 1e-3; }

}  // namespace respira::data_io
