// respira phantom complex_object: not written yet (placeholder so that the registry links).
#include "commands/phantom/phantom.h"

namespace respira::apps::phantom {

void AddComplexObjectPhantom(CLI::App& /*phantom*/, CommandRunner& /*run*/) {}

}  // namespace respira::apps::phantom
