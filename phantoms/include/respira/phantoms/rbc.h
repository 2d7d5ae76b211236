#pragma once
// The red blood cell phantom (`respira phantom rbc`): a cell stretched by
// optical tweezers (Mills et al. 2004 style). One elastic region with the
// Evans-Fung biconcave rest shape (rbc_shapes.h, MakeEvansFungCell), its
// volume kept by a compartment, and equal and opposite forces along x on two
// contact patches where the silica beads of the experiment hold the cell
// (Mills et al. 2004: beads 4.12 um across): the nodes within
// bead_diameter_m / 2 of the rim points (+-D/2, 0, 0), the same number on
// each side (the mesh is symmetric under x -> -x), each patch pulled by the
// level's total force, shared equally by its nodes. The force follows a staircase: each level of force_pN is
// held for hold_s after a linear ramp of ramp_s from the previous one; the
// side file protocol.json lists the plateaus. Tracked elements at
// (+-D/2, 0, 0) and (0, +-D/2, 0) give the axial and transverse diameters.
//
// Units: SI throughout (m, N, kg, s): 1 um = 1e-6 m, 1 pN = 1e-12 N.
// Quasi-statics: the equilibrium under a constant force does not depend on
// the mass or the damping, so the mass is scaled up (default 1e-6 kg, ~1e7
// times a real cell's ~1e-13 kg) so that the critical time step allows
// 1e-4 s (the step chosen at 642 nodes), and the damping per node (2.5e-7
// N s/m, about a tenth of critical for one node on its shape memory) was
// tuned at 642 nodes so that the slow whole-cell stretching mode settles
// (measured: diameters change < 1e-3 um over the last 0.05 s of a 0.3 s
// plateau). The shape memory resists in-plane stretching only weakly, so
// the default stiffness gives ~0.5 um of axial extension at 200 pN (642
// nodes, 4 um beads), less than a real cell's ~7.5 um: the calibration fits
// k (examples/calibration/rbc_mills2004.json).
// The plateau's end is the equilibrium that a calibration should read.
#include <string>
#include <vector>

#include "respira/phantoms/phantom.h"

namespace respira::phantoms {

struct RbcOptions {
  int nodes = 642;  // 10 * 4^k + 2, k >= 1
  double diameter_m = 7.8e-6;
  std::vector<double> force_pN = {0, 50, 100, 150, 200};  // staircase levels, each pulls both ends
  double mass_kg = 1e-6;                                  // scaled up for numerical convenience
  double k_elasticity_N_per_m = 2e-2;                     // shape memory per node
  // Strain stiffening of the shape memory (scene key stiffening_strain,
  // sim/shape_memory_stiffening.h): k(e) = k (1 + (e / e0)^2); 0: linear.
  double stiffening_strain = 0.0;
  // A membrane law beside the shape memory (scene key "membrane",
  // sim/membrane.h): surface Young's modulus times thickness (N/m) and
  // Poisson ratio; 0: none. Its in-plane shear and area elasticity is what
  // makes a stretched cell narrow (Mills et al. 2004).
  double membrane_youngs_modulus_times_thickness_N_per_m = 0.0;
  double membrane_poisson_ratio = 0.5;
  double bead_diameter_m = 4e-6;  // contact patch diameter (a bead's), m
  double damping_N_s_per_m = 2.5e-7;                      // per node
  double hold_s = 0.3;                                    // plateau of each level
  double ramp_s = 0.01;                                   // ramp between levels
  double time_step_s = 0.0;   // 0: half the critical time step, rounded down to 1, 2 or 5 x 10^k
  ProgressCallback progress;  // optional

  bool IsValid(std::string* error) const;  // *error = "field: problem"
};

// The scene in memory (cell.ply; side file protocol.json). Throws OptionError.
PhantomScene MakeRbcPhantom(const RbcOptions& options);
PhantomScene WriteRbcPhantom(const RbcOptions& options, const std::string& dir);

}  // namespace respira::phantoms
