#pragma once
// The sphere phantom (`respira phantom sphere`): an elastic, incompressible
// icosphere falling under gravity in a viscous medium, pushed sideways on a
// patch around (R, 0, 0). The push ramps up from 0.1 s to 0.3 s, holds until
// 0.6 s and is released by 0.8 s, so a run shows loading, holding and
// recovery. Mesh: sphere.ply, metres.
//
// Resolution: the total mass and the viscous time constant tau = m_i / c_i
// are the same for every node count (c_i = (mass / nodes) / tau), so gravity
// only translates the body (terminal velocity g tau). The shape-memory
// stiffness k is per node; at a fixed k the body's stiffness against a broad
// push falls roughly as 1 / nodes (measured: the indentation grows about 4x
// from 642 to 2562 nodes), so the default push is 0.2 N * 642 / nodes, which
// keeps the indentation of the same order at every resolution. (Scaling k
// with the node count instead would shrink the stable time step as 1 / nodes.)
#include <string>

#include "respira/phantoms/phantom.h"

namespace respira::phantoms {

struct SphereOptions {
  int nodes = 642;  // 10 * 4^k + 2
  double radius_m = 0.05;
  double mass_kg = 0.1;
  double k_elasticity_N_per_m = 1000.0;  // shape memory per node
  double damping_time_s = 0.05;          // viscous time constant m_i / c_i
  double push_N = 0.0;                   // 0: 0.2 N * 642 / nodes
  double duration_s = 1.0;
  double time_step_s = 0.0;   // 0: half the critical time step, rounded down to 1, 2 or 5 x 10^k
  ProgressCallback progress;  // optional

  // False (and *error = "field: problem") if an option is out of range.
  bool IsValid(std::string* error) const;
};

// The scene in memory. Throws OptionError for bad options.
PhantomScene MakeSpherePhantom(const SphereOptions& options);
// MakeSpherePhantom, then WritePhantomScene(dir); returns the scene.
PhantomScene WriteSpherePhantom(const SphereOptions& options, const std::string& dir);

}  // namespace respira::phantoms
