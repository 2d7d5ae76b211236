#pragma once
// Extended JSON pointers into a scene (config.h): RFC 6901 plus the array
// segments `name=X` and `*`. Private to calibration.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace respira::calibration {

// The concrete RFC 6901 pointers that `pointer` selects in `scene`, each to a
// number, in document order. An empty result means nothing matched; then
// *why says what was missing (e.g. `no element with "name": "lung" at
// /regions`). A match that is not a number is reported in *why and skipped.
std::vector<std::string> ResolvePointer(const nlohmann::json& scene, const std::string& pointer,
                                        std::string* why);

}  // namespace respira::calibration
