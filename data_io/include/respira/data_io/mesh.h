#pragma once
// A triangle mesh as a small value type: {V, F} plus the unit of V.
//   V: #V by 3 vertex positions, in `unit`
//   F: #F by 3 vertex indices (0-based), counter-clockwise seen from outside
// Readers keep the file's unit (so a mesh can be written back unchanged):
// the unit the file declares (respira states it in every mesh file it writes,
// see mesh_io.h), else the one the caller gives. InMetres() converts for the
// simulator, which works in SI.
#include <Eigen/Core>

#include "respira/data_io/units.h"

namespace respira::data_io {

struct Mesh {
  Eigen::MatrixX3d V;
  Eigen::Matrix<int, Eigen::Dynamic, 3> F;
  LengthUnit unit = LengthUnit::kMetre;
  // True when `unit` was read from the file itself, false when it is the
  // caller's assumption (a file that states no unit) or the mesh was built.
  bool unit_declared = false;

  // The same mesh with V in metres.
  Mesh InMetres() const {
    Mesh m = *this;
    m.V *= MetresPer(unit);
    m.unit = LengthUnit::kMetre;
    return m;
  }

  // This RAS mesh (any unit) in LPS millimetres, the convention 3D Slicer
  // assumes for model files that carry no coordinate-system tag: x and y
  // negated (a rotation by 180 degrees about z, so triangles keep their
  // orientation), lengths in mm.
  Mesh InLpsMillimetres() const {
    Mesh m = *this;
    m.V *= MetresPer(unit) * 1e3;
    m.V.col(0) *= -1.0;
    m.V.col(1) *= -1.0;
    m.unit = LengthUnit::kMillimetre;
    return m;
  }
};

}  // namespace respira::data_io
