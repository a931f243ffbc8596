// Ring bending kernel: in-plane and out-of-plane turn at a joint and their gradients.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace smatwin {
namespace sphere {

// Joint j between neighbours i and k; a and b are the ring points a quarter ring before and
// after j, o the point opposite j. They fix the ring's local plane, normal n = N / |N| with
//   N = (xj - xa) x (xb - xj) + kMix (xb - xa) x (xo - xj).
// The first term survives the flat and slightly concave shapes a contracted coil pulls into
// the ring (the binormal d1 x d2 of the joint itself flips there) but passes through zero when
// j is pulled inward past the chord a-b, as the jump squash does to the bottom pole: theta
// then flipped sign, a spurious snap. The second term (the chord across j crossed with the
// diameter through j, twice the first on a circle) keeps N away from zero until j nearly
// reaches its opposite point, which the hub contact prevents (sphere_selfcontact.cpp). The
// second term alone gives a weaker out-of-plane response in which the all-coils drop test
// crushes the rings; the sum keeps both.
//   theta = atan2(n . (d1 x d2), d1 . d2)   signed in-plane turn (2-D twin's angle)
//   psi   = n . (d2/|d2| - d1/|d1|)          out-of-plane turn (0 for any planar shape and any
//                                            rigid motion)
// with d1 = xj - xi, d2 = xk - xj. Gradients in the particle order a, i, j, k, b, o.
constexpr double kMix = 0.5;  // weight of the chord x diameter normal (see above)

struct HingeEval {
  double theta = 0, psi = 0;
  Eigen::Vector3d gt[8], gp[8];  // a, i, j, k, b, o, then the axis poles p, m (rings.normal_axis)
};

inline HingeEval EvalHinge(const Eigen::Vector3d& xa, const Eigen::Vector3d& xi,
                           const Eigen::Vector3d& xj, const Eigen::Vector3d& xk,
                           const Eigen::Vector3d& xb, const Eigen::Vector3d& xo, bool grad,
                           const Eigen::Vector3d* xp = nullptr, const Eigen::Vector3d* xm = nullptr,
                           double c_axis = 0.0) {
  using V = Eigen::Vector3d;
  HingeEval h;
  const V A1 = xj - xa, B1 = xb - xj, A = xb - xa, B = xo - xj, d1 = xj - xi, d2 = xk - xj;
  V Nv = A1.cross(B1) + kMix * A.cross(B);
  // rings.normal_axis: plus c (x_p - x_m), the diameter between the two axial points off this
  // ring (the ring's normal at rest): a term the ring's own crumpling cannot make vanish.
  const bool axis = c_axis != 0.0 && xp != nullptr && xm != nullptr;
  if (axis) Nv += c_axis * (*xp - *xm);
  const double nl = Nv.norm();
  const V n = Nv / nl;
  const V w = d1.cross(d2);
  const double s = n.dot(w), c = d1.dot(d2);
  h.theta = std::atan2(s, c);
  const double l1 = d1.norm(), l2 = d2.norm();
  const V e1 = d1 / l1, e2 = d2 / l2, u = e2 - e1;
  h.psi = n.dot(u);
  if (!grad) return h;
  const double q = 1.0 / (s * s + c * c), ts = c * q, tc = -s * q;
  // theta: through d1, d2 and the normal (d(A x B) . g = dA . (B x g) + dB . (g x A))
  V gd1 = ts * d2.cross(n) + tc * d2;
  V gd2 = ts * n.cross(d1) + tc * d1;
  V gN = ts * (w - n * n.dot(w)) / nl;
  V gA1 = B1.cross(gN), gB1 = gN.cross(A1), gA = kMix * B.cross(gN), gB = kMix * gN.cross(A);
  h.gt[0] = -gA1 - gA;
  h.gt[1] = -gd1;
  h.gt[2] = gd1 - gd2 + gA1 - gB1 - gB;
  h.gt[3] = gd2;
  h.gt[4] = gB1 + gA;
  h.gt[5] = gB;
  h.gt[6] = axis ? V(c_axis * gN) : V::Zero();
  h.gt[7] = -h.gt[6];
  // psi
  V pd1 = -(n - e1 * e1.dot(n)) / l1;
  V pd2 = (n - e2 * e2.dot(n)) / l2;
  V pN = (u - n * n.dot(u)) / nl;
  V pA1 = B1.cross(pN), pB1 = pN.cross(A1), pA = kMix * B.cross(pN), pB = kMix * pN.cross(A);
  h.gp[0] = -pA1 - pA;
  h.gp[1] = -pd1;
  h.gp[2] = pd1 - pd2 + pA1 - pB1 - pB;
  h.gp[3] = pd2;
  h.gp[4] = pB1 + pA;
  h.gp[5] = pB;
  h.gp[6] = axis ? V(c_axis * pN) : V::Zero();
  h.gp[7] = -h.gp[6];
  return h;
}

}  // namespace sphere
}  // namespace smatwin
