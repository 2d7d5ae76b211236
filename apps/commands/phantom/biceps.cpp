// respira phantom biceps: not written yet (placeholder so that the registry links).
#include "commands/phantom/phantom.h"

namespace respira::apps::phantom {

void AddBicepsPhantom(CLI::App& /*phantom*/, CommandRunner& /*run*/) {}

}  // namespace respira::apps::phantom
