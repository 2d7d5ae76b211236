#pragma once
// A triangle mesh as a small value type: {V, F} plus the unit of V.
//   V: #V by 3 vertex positions, in `unit`
//   F: #F by 3 vertex indices (0-based), counter-clockwise seen from outside
// Readers keep the file's unit (so a mesh can be written back unchanged);
// InMetres() converts for the simulator, which works in SI.
#include <Eigen/Core>

#include "respira/data_io/units.h"

namespace respira::data_io {

struct Mesh {
  Eigen::MatrixX3d V;
  Eigen::Matrix<int, Eigen::Dynamic, 3> F;
  LengthUnit unit = LengthUnit::kMetre;

  // The same mesh with V in metres.
  Mesh InMetres() const {
    Mesh m = *this;
    m.V *= MetresPer(unit);
    m.unit = LengthUnit::kMetre;
    return m;
  }
};

}  // namespace respira::data_io
