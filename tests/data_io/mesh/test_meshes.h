#pragma once
// Small meshes with known, analytic properties for the mesh tests (also used
// by tests/data_io/vtk). Every closed one is oriented counter-clockwise seen
// from outside (positive volume).
#include <algorithm>
#include <array>
#include <functional>
#include <initializer_list>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include "respira/data_io/error.h"
#include "respira/data_io/mesh.h"

namespace respira::data_io::testing {

// Unit cube [0,1]^3: 8 vertices, 12 triangles, volume 1, area 6.
inline Mesh UnitCube() {
  Mesh m;
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.V.row(i) << (i & 1), (i >> 1) & 1, (i >> 2) & 1;
  m.F.resize(12, 3);
  m.F << 0, 2, 1, 1, 2, 3,  // z = 0, normal -z
      4, 5, 6, 5, 7, 6,     // z = 1, normal +z
      0, 1, 4, 1, 5, 4,     // y = 0, normal -y
      2, 6, 3, 3, 6, 7,     // y = 1, normal +y
      0, 4, 2, 2, 4, 6,     // x = 0, normal -x
      1, 3, 5, 3, 7, 5;     // x = 1, normal +x
  return m;
}

// Regular tetrahedron on alternate cube corners (+-1): edge 2 sqrt 2,
// volume 8/3, area 8 sqrt 3.
inline Mesh Tetrahedron() {
  Mesh m;
  m.V.resize(4, 3);
  m.V << 1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1;
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2;
  return m;
}

// Regular icosahedron with vertices (0, +-1, +-phi) and cyclic permutations:
// edge a = 2, volume 5/12 (3 + sqrt 5) a^3, area 5 sqrt 3 a^2. Irrational
// coordinates exercise exact decimal round trips.
inline Mesh Icosahedron() {
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  Mesh m;
  m.V.resize(12, 3);
  int i = 0;
  for (double s1 : {-1.0, 1.0})
    for (double s2 : {-phi, phi}) {
      m.V.row(i++) << 0, s1, s2;
      m.V.row(i++) << s1, s2, 0;
      m.V.row(i++) << s2, 0, s1;
    }
  std::vector<std::array<int, 3>> f;
  auto adjacent = [&](int a, int b) { return std::abs((m.V.row(a) - m.V.row(b)).norm() - 2.0) < 1e-9; };
  for (int a = 0; a < 12; ++a)
    for (int b = a + 1; b < 12; ++b)
      for (int c = b + 1; c < 12; ++c)
        if (adjacent(a, b) && adjacent(b, c) && adjacent(a, c)) {
          const Eigen::Vector3d pa = m.V.row(a), pb = m.V.row(b), pc = m.V.row(c);
          if ((pb - pa).cross(pc - pa).dot(pa + pb + pc) > 0) f.push_back({a, b, c});
          else f.push_back({a, c, b});
        }
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t k = 0; k < f.size(); ++k) m.F.row(static_cast<Eigen::Index>(k)) << f[k][0], f[k][1], f[k][2];
  return m;
}
inline double IcosahedronVolume() { return 5.0 / 12.0 * (3.0 + std::sqrt(5.0)) * 8.0; }
inline double IcosahedronArea() { return 5.0 * std::sqrt(3.0) * 4.0; }

// Little helpers to write binary test inputs by hand.
template <typename T>
inline void Put(std::string& s, T v, bool big_endian = false) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian) std::reverse(b, b + sizeof(T));
  s.append(reinterpret_cast<const char*>(b), sizeof(T));
}

// Runs f, expects an IoError whose message contains every one of `parts`.
inline void ExpectIoError(const std::function<void()>& f, std::initializer_list<const char*> parts) {
  try {
    f();
    ADD_FAILURE() << "expected IoError, nothing thrown";
  } catch (const IoError& e) {
    const std::string what = e.what();
    for (const char* p : parts) EXPECT_NE(what.find(p), std::string::npos) << "'" << p << "' not in: " << what;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected IoError, got another exception: " << e.what();
  }
}

}  // namespace respira::data_io::testing
