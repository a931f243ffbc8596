// Shell forces: Voigt stretching between neighbours and energy-consistent bending (atan2).
#include <cmath>

#include "forces.hpp"

namespace smatwin {

namespace {
inline Vec2 Perp(const Vec2& d) { return Vec2(-d.y(), d.x()); }
// Hessian of the direction angle atan2(dy, dx) of a vector d.
inline Mat2 AngleHessian(const Vec2& d) {
  double r4 = d.squaredNorm() * d.squaredNorm();
  Mat2 hm;
  hm << 2 * d.x() * d.y(), d.y() * d.y() - d.x() * d.x(), d.y() * d.y() - d.x() * d.x(),
      -2 * d.x() * d.y();
  return hm / r4;
}
}  // namespace

void ShellForces(const Model& m, const Vec& q, const Vec& v, ForceOut& out) {
  Vec& f = *out.f;
  const double h = out.h;
  for (const Spring& s : m.springs) {
    Vec2 d = P(q, s.j) - P(q, s.i);
    double len = d.norm();
    Vec2 e = d / len;
    double rate = (P(v, s.j) - P(v, s.i)).dot(e);
    double T = m.k_stretch * (len - s.rest) + m.b_stretch * rate;  // tension
    f.segment<2>(2 * s.i) += T * e;
    f.segment<2>(2 * s.j) -= T * e;
    if (out.jac) {
      Mat2 ee = e * e.transpose();
      // Geometric stiffness only under tension keeps the Jacobian positive definite.
      Mat2 c = (h * h * m.k_stretch + h * m.b_stretch) * ee +
               h * h * (m.exact_hessian ? T : std::max(T, 0.0)) / len * (Mat2::Identity() - ee);
      AddPairBlock(m, *out.jac, s.i, s.j, c);
    }
  }
  if (m.k_bend == 0.0 && m.b_bend == 0.0) return;
  for (const Bend& b : m.bends) {
    Vec2 d1 = P(q, b.j) - P(q, b.i), d2 = P(q, b.k) - P(q, b.j);
    double cr = d1.x() * d2.y() - d1.y() * d2.x();
    double theta = std::atan2(cr, d1.dot(d2));
    Vec2 gi = Perp(d1) / d1.squaredNorm();  // d(theta)/d(x_i)
    Vec2 gk = Perp(d2) / d2.squaredNorm();  // d(theta)/d(x_k)
    Vec2 gj = -gi - gk;
    double rate = gi.dot(P(v, b.i)) + gj.dot(P(v, b.j)) + gk.dot(P(v, b.k));
    double tau = -m.k_bend * (theta - b.rest) - m.b_bend * rate;  // -dE/dtheta - damping
    f.segment<2>(2 * b.i) += tau * gi;
    f.segment<2>(2 * b.j) += tau * gj;
    f.segment<2>(2 * b.k) += tau * gk;
    if (out.jac) {
      // k g g^T (Gauss-Newton part) plus, with exact_hessian, k (theta - rest) d2theta.
      double c = h * h * m.k_bend + h * m.b_bend;
      const Vec2* g[3] = {&gi, &gj, &gk};
      const int id[3] = {b.i, b.j, b.k};
      Mat2 blocks[3][3];
      for (int r = 0; r < 3; ++r)
        for (int s = 0; s < 3; ++s) blocks[r][s] = c * (*g[r]) * g[s]->transpose();
      if (m.exact_hessian) {
        // theta = phi(d2) - phi(d1), d1 = x_j - x_i, d2 = x_k - x_j.
        double w = h * h * m.k_bend * (theta - b.rest);
        Mat2 h1 = w * AngleHessian(d1), h2 = w * AngleHessian(d2);
        blocks[0][0] -= h1;
        blocks[0][1] += h1;
        blocks[1][0] += h1;
        blocks[1][1] += h2 - h1;
        blocks[1][2] -= h2;
        blocks[2][1] -= h2;
        blocks[2][2] += h2;
      }
      for (int r = 0; r < 3; ++r)
        for (int s = 0; s < 3; ++s) AddBlock(m, *out.jac, id[r], id[s], blocks[r][s]);
    }
  }
}

}  // namespace smatwin
