#pragma once
// Lanes of first-order Jets for the vectorised kernels (issue 13,
// derivatives): JetPack<N> holds kPackLanes Jets of N tangents as structure
// of arrays, one Pack for the values and one per tangent, so that a kernel
// written for internal::Pack (kPackLanes nodes at once) runs on Jets with the
// same vector instructions: the value lanes are the double kernel's, the
// tangent lanes its linearisation (forward mode). A scalar ceres::Jet works
// on one node at a time with its value in a scalar register.
//
// sim/ does not include Ceres: JetTraits recognises a Jet by its public
// members `a` (double) and `v` (an Eigen vector of N doubles).
#include <type_traits>
#include <utility>

#include "respira/sim/shape_memory.h"

namespace respira::sim::internal {

template <typename T, typename = void>
struct JetTraits {
  static constexpr bool kIsJet = false;
  static constexpr int kN = 0;
};
template <typename T>
struct JetTraits<T, std::void_t<decltype(std::declval<T>().a), decltype(std::declval<T>().v)>> {
  static constexpr bool kIsJet = std::is_same_v<std::decay_t<decltype(std::declval<T>().a)>, double>;
  static constexpr int kN = std::decay_t<decltype(std::declval<T>().v)>::RowsAtCompileTime;
};

// Whether every tangent of the Jets in `values` is zero: the field is a
// constant of the run (no parameter flows into it), so kernels may take its
// values as doubles. Always true for double.
template <typename T>
bool TangentsAreZero(const std::vector<T>& values) {
  if constexpr (JetTraits<T>::kIsJet) {
    for (const T& x : values)
      for (int s = 0; s < JetTraits<T>::kN; ++s)
        if (x.v[s] != 0.0) return false;
  }
  return true;
}

// The kernels call these in long chains; GCC declines to inline the larger
// ones (N = 4, 8) and then passes every JetPack through memory.
#define RESPIRA_JET_INLINE inline __attribute__((always_inline))

template <int N>
struct JetPack {
  Pack a;
  Pack v[N];
  JetPack() = default;
  JetPack(double s) : a(s) {  // NOLINT: a constant, like a scalar literal
    for (Pack& t : v) t = Pack(0.0);
  }
  JetPack(const Pack& s) : a(s) {  // NOLINT: constant lanes
    for (Pack& t : v) t = Pack(0.0);
  }
  RESPIRA_JET_INLINE JetPack operator+(const JetPack& o) const {
    JetPack r;
    r.a = a + o.a;
    for (int s = 0; s < N; ++s) r.v[s] = v[s] + o.v[s];
    return r;
  }
  RESPIRA_JET_INLINE JetPack operator-(const JetPack& o) const {
    JetPack r;
    r.a = a - o.a;
    for (int s = 0; s < N; ++s) r.v[s] = v[s] - o.v[s];
    return r;
  }
  RESPIRA_JET_INLINE JetPack operator*(const JetPack& o) const {
    JetPack r;
    r.a = a * o.a;
    for (int s = 0; s < N; ++s) r.v[s] = a * o.v[s] + v[s] * o.a;
    return r;
  }
  // By constant lanes (rest data): no tangent of the factor.
  RESPIRA_JET_INLINE JetPack operator*(const Pack& c) const {
    JetPack r;
    r.a = a * c;
    for (int s = 0; s < N; ++s) r.v[s] = v[s] * c;
    return r;
  }
  RESPIRA_JET_INLINE JetPack operator/(const JetPack& o) const {
    const Pack inv = Pack(1.0) / o.a;
    JetPack r;
    r.a = a * inv;
    for (int s = 0; s < N; ++s) r.v[s] = (v[s] - r.a * o.v[s]) * inv;
    return r;
  }
  RESPIRA_JET_INLINE JetPack& operator+=(const JetPack& o) { return *this = *this + o; }
  RESPIRA_JET_INLINE JetPack& operator-=(const JetPack& o) { return *this = *this - o; }
};

template <int N>
RESPIRA_JET_INLINE JetPack<N> Sqrt(const JetPack<N>& x) {
  JetPack<N> r;
  r.a = Sqrt(x.a);
  const Pack h = Pack(1.0) / (Pack(2.0) * r.a);
  for (int s = 0; s < N; ++s) r.v[s] = x.v[s] * h;
  return r;
}

// S3 of JetPacks: S3's operations (shape_memory.h), forced inline (a call per
// cross product cost a fifth of the Jet kernel's time). A specialisation, so
// the double kernels' code, and their results, stay as they are.
template <int N>
struct S3<JetPack<N>> {
  using T = JetPack<N>;
  T x, y, z;
  RESPIRA_JET_INLINE S3 operator+(const S3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  RESPIRA_JET_INLINE S3 operator-(const S3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  template <typename S>
  RESPIRA_JET_INLINE S3 operator*(const S& s) const {
    return {x * s, y * s, z * s};
  }
  RESPIRA_JET_INLINE S3& operator+=(const S3& o) { return *this = *this + o; }
  RESPIRA_JET_INLINE S3& operator-=(const S3& o) { return *this = *this - o; }
  RESPIRA_JET_INLINE T dot(const S3& o) const { return x * o.x + y * o.y + z * o.z; }
  RESPIRA_JET_INLINE S3 cross(const S3& o) const {
    return {y * o.z - z * o.y, z * o.x - x * o.z, x * o.y - y * o.x};
  }
};

// Lane access, the same for double packs and Jet packs (the kernels' gather
// and scatter).
inline void SetLane(Pack* p, int i, double x) { (*p)[i] = x; }
template <typename Scalar>
double GetLane(const Pack& p, int i) {
  return p[i];
}
template <int N, typename Jet>
void SetLane(JetPack<N>* p, int i, const Jet& x) {
  p->a[i] = x.a;
  for (int s = 0; s < N; ++s) p->v[s][i] = x.v[s];
}
template <typename Jet, int N>
Jet GetLane(const JetPack<N>& p, int i) {
  Jet x;
  x.a = p.a[i];
  for (int s = 0; s < N; ++s) x.v[s] = p.v[s][i];
  return x;
}

// The lane type of the vectorised kernels for scalar T: Pack for double,
// JetPack<N> for a Jet of N tangents.
template <typename T, typename = void>
struct LaneOf {
  using type = Pack;
};
template <typename T>
struct LaneOf<T, std::enable_if_t<JetTraits<T>::kIsJet>> {
  using type = JetPack<JetTraits<T>::kN>;
};

}  // namespace respira::sim::internal
