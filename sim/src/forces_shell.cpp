// Shell forces: Voigt stretching between neighbours and energy-consistent bending (atan2), and
// the projection that replaces stretching by edge-length constraints (options.stretch).
#include <algorithm>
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

double UnwrapAngle(double raw, double ref) {
  const double d = raw - ref;
  if (std::fabs(d) <= M_PI) return raw;
  return raw - 2.0 * M_PI * std::round(d / (2.0 * M_PI));
}

void UpdateBendAngles(const Model& m, const Vec& q, Vec& theta) {
  const int nb = static_cast<int>(m.bends.size());
  const bool fresh = theta.size() != nb;
  if (fresh) theta.resize(nb);
  for (int k = 0; k < nb; ++k) {
    const Bend& b = m.bends[static_cast<size_t>(k)];
    const Vec2 d1 = P(q, b.j) - P(q, b.i), d2 = P(q, b.k) - P(q, b.j);
    const double raw = BendTurn(d1, d2);
    theta[k] = fresh ? raw : UnwrapAngle(raw, theta[k]);
  }
}

void ShellForces(const Model& m, const Vec& q, const Vec& v, ForceOut& out) {
  Vec& f = *out.f;
  const double h = out.h;
  // Constrained edges carry no spring: the projection after the step holds their length and
  // the tension it found last is applied as a given force (stiffness 0 along the edge).
  const bool con = m.stretch_constraint;
  const double ks = con ? 0.0 : m.k_stretch, bs = con ? 0.0 : m.b_stretch;
  for (size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& s = m.springs[k];
    if (con && !out.tension) break;
    Vec2 d = P(q, s.j) - P(q, s.i);
    double len = d.norm();
    Vec2 e = d / len;
    double rate = (P(v, s.j) - P(v, s.i)).dot(e);
    double T = con ? (*out.tension)[static_cast<int>(k)]
                   : m.k_stretch * (len - s.rest) + m.b_stretch * rate;  // tension
    f.segment<2>(2 * s.i) += T * e;
    f.segment<2>(2 * s.j) -= T * e;
    if (out.jac) {
      Mat2 ee = e * e.transpose();
      // Geometric stiffness only under tension keeps the Jacobian positive definite.
      Mat2 c = (h * h * ks + h * bs) * ee +
               h * h * (m.exact_hessian ? T : std::max(T, 0.0)) / len * (Mat2::Identity() - ee);
      AddPairBlock(m, *out.jac, s.i, s.j, c);
    }
  }
  if (m.k_bend == 0.0 && m.b_bend == 0.0) return;
  const Vec* ref = out.theta_ref && out.theta_ref->size() == static_cast<int>(m.bends.size())
                       ? out.theta_ref
                       : nullptr;
  for (size_t bi = 0; bi < m.bends.size(); ++bi) {
    const Bend& b = m.bends[bi];
    Vec2 d1 = P(q, b.j) - P(q, b.i), d2 = P(q, b.k) - P(q, b.j);
    double theta = BendTurn(d1, d2);
    if (ref) theta = UnwrapAngle(theta, (*ref)[static_cast<int>(bi)]);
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

namespace smatwin {

void StretchProjector::Resize(int edges) {
  for (Vec* x : {&diag_, &off_, &d_, &sub_, &last_, &c_}) x->setZero(edges);
  n_.setZero(2 * edges);
}

double MaxEdgeError(const Model& m, const Vec& q) {
  double e = 0.0;
  for (const Spring& s : m.springs)
    e = std::max(e, std::fabs((P(q, s.j) - P(q, s.i)).norm() - s.rest));
  return e;
}

// Edge e joins particles i(e) = e and j(e) = e + 1 (mod n): the rows of G are -n_e at i and
// +n_e at j, so (G W G^T)_ee = w_i + w_j and edges e, e+1 couple through their shared particle
// j(e) = i(e+1) by -w n_e . n_(e+1) (W the inverse masses); edge n-1 closes the ring onto 0.
void StretchProjector::Assemble(const Model& m, const Vec& q) {
  const int ne = static_cast<int>(m.springs.size());
  for (int e = 0; e < ne; ++e) {
    const Spring& s = m.springs[e];
    Vec2 d = P(q, s.j) - P(q, s.i);
    n_.segment<2>(2 * e) = d / d.norm();
  }
  for (int e = 0; e < ne; ++e) {
    const Spring& s = m.springs[e];
    diag_[e] = m.inv_mass[2 * s.i] + m.inv_mass[2 * s.j];
    const int f = (e + 1) % ne;
    off_[e] = -m.inv_mass[2 * s.j] * n_.segment<2>(2 * e).dot(n_.segment<2>(2 * f));
  }
  // off_[ne-1] couples edge ne-1 and edge 0: the corner of the cyclic matrix.
  corner_ = off_[ne - 1];
  // LDL^T of the cyclic tridiagonal matrix: L has a sub-diagonal (sub_) and a dense last row
  // (last_); the pivots go to d_.
  const int n = ne;
  d_[0] = diag_[0];
  last_[0] = corner_ / d_[0];
  for (int k = 1; k <= n - 2; ++k) {
    sub_[k] = off_[k - 1] / d_[k - 1];
    d_[k] = diag_[k] - sub_[k] * sub_[k] * d_[k - 1];
    const double a_last = k == n - 2 ? off_[n - 2] : 0.0;  // A(n-1, k)
    last_[k] = (a_last - last_[k - 1] * sub_[k] * d_[k - 1]) / d_[k];
  }
  double dl = diag_[n - 1];
  for (int k = 0; k <= n - 2; ++k) dl -= last_[k] * last_[k] * d_[k];
  d_[n - 1] = dl;
}

void StretchProjector::Solve(Vec& b) {
  const int n = static_cast<int>(d_.size());
  for (int k = 1; k <= n - 2; ++k) b[k] -= sub_[k] * b[k - 1];
  for (int k = 0; k <= n - 2; ++k) b[n - 1] -= last_[k] * b[k];
  for (int k = 0; k < n; ++k) b[k] /= d_[k];
  b[n - 2] -= last_[n - 2] * b[n - 1];
  for (int k = n - 3; k >= 0; --k) b[k] -= sub_[k + 1] * b[k + 1] + last_[k] * b[n - 1];
}

void StretchProjector::Apply(const Model& m, const Vec& lambda, Vec& x) const {
  for (size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& s = m.springs[k];
    const int e = static_cast<int>(k);
    Vec2 imp = lambda[e] * n_.segment<2>(2 * e);
    x.segment<2>(2 * s.i) -= m.inv_mass[2 * s.i] * imp;
    x.segment<2>(2 * s.j) += m.inv_mass[2 * s.j] * imp;
  }
}

int StretchProjector::Project(const Model& m, Vec& q, Vec& v, double tol, int max_iter,
                              double* err) {
  const int ne = static_cast<int>(m.springs.size());
  int it = 0;
  double e = 0.0;
  for (;; ++it) {
    e = 0.0;
    for (int k = 0; k < ne; ++k) {
      const Spring& s = m.springs[k];
      c_[k] = (P(q, s.j) - P(q, s.i)).norm() - s.rest;
      e = std::max(e, std::fabs(c_[k]));
    }
    if (e <= tol || it >= max_iter) break;
    // Newton on c(q + W G^T lambda) = 0 with G at the current iterate (a projection along
    // the manifold's normals: the impulses stay along the current edges).
    Assemble(m, q);
    c_ = -c_;
    Solve(c_);
    Apply(m, c_, q);
  }
  if (err) *err = e;
  ProjectVelocity(m, q, v);
  return e <= tol ? it : -1;
}

void StretchProjector::ProjectVelocity(const Model& m, const Vec& q, Vec& v) {
  const int ne = static_cast<int>(m.springs.size());
  Assemble(m, q);
  for (int k = 0; k < ne; ++k) {
    const Spring& s = m.springs[k];
    c_[k] = -(P(v, s.j) - P(v, s.i)).dot(n_.segment<2>(2 * k));
  }
  Solve(c_);
  Apply(m, c_, v);
}

}  // namespace smatwin
