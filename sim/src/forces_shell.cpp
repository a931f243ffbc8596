// Shell forces: Voigt stretching between neighbours and energy-consistent bending (atan2).
#include <cmath>

#include "forces.hpp"

namespace smatwin {

void AddBlock(const Model& m, std::vector<double>& jac, int row_p, int col_p, const Mat2& c) {
  int slot = m.blk[static_cast<size_t>(row_p) * m.n + col_p];
  const int* vi = &m.slot_val[4 * slot];
  const double* cd = c.data();
  for (int k = 0; k < 4; ++k) jac[vi[k]] += cd[k];
}

void AddPairBlock(const Model& m, std::vector<double>& jac, int a, int b, const Mat2& c) {
  AddBlock(m, jac, a, a, c);
  AddBlock(m, jac, b, b, c);
  AddBlock(m, jac, a, b, -c);
  AddBlock(m, jac, b, a, -c);
}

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
      for (int r = 0; r < 3; ++r)
        for (int s = 0; s < 3; ++s)
          AddBlock(m, *out.jac, id[r], id[s], c * (*g[r]) * g[s]->transpose());
      if (m.exact_hessian) {
        double w = h * h * m.k_bend * (theta - b.rest);
        Mat2 h1 = AngleHessian(d1), h2 = AngleHessian(d2);
        // theta = phi(d2) - phi(d1), d1 = x_j - x_i, d2 = x_k - x_j.
        AddBlock(m, *out.jac, b.k, b.k, w * h2);
        AddBlock(m, *out.jac, b.j, b.j, w * (h2 - h1));
        AddBlock(m, *out.jac, b.j, b.k, -w * h2);
        AddBlock(m, *out.jac, b.k, b.j, -w * h2);
        AddBlock(m, *out.jac, b.i, b.i, -w * h1);
        AddBlock(m, *out.jac, b.i, b.j, w * h1);
        AddBlock(m, *out.jac, b.j, b.i, w * h1);
      }
    }
  }
}

}  // namespace smatwin
