// Right-preconditioned GMRES(m) without restarts on a caller's operator, allocation-free.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace smatwin {

// Workspace for up to m iterations on n unknowns; sized once (Resize), then reused.
struct GmresWork {
  Eigen::MatrixXd V, Z, H;  // Krylov basis, preconditioned basis, Hessenberg matrix
  Eigen::VectorXd g, cs, sn, y, w;
  int m = 0;
  void Resize(int n, int m_max) {
    m = m_max;
    V.setZero(n, m + 1);
    Z.setZero(n, m);
    H.setZero(m + 1, m);
    g.setZero(m + 1);
    cs.setZero(m);
    sn.setZero(m);
    y.setZero(m);
    w.setZero(n);
  }
};

struct GmresResult {
  int iterations = 0;
  double rel_residual = 1.0;  // |b - A x| / |b| as GMRES's least-squares problem tracks it
  bool converged = false;
};

// Solves A x = b to |b - A x| <= rtol |b| in at most ws.m iterations, from x = 0, with the right
// preconditioner P (x = P^-1 u; GMRES minimises the true residual). apply(z, out): out = A z;
// precond(in, out): out = P^-1 in. On return x holds the best iterate found (also when not
// converged, so the caller may still use it as a direction).
template <class Apply, class Precond>
GmresResult Gmres(Apply&& apply, Precond&& precond, const Eigen::VectorXd& b, Eigen::VectorXd& x,
                  double rtol, GmresWork& ws) {
  GmresResult res;
  x.setZero();
  const double beta = b.norm();
  if (!(beta > 0.0) || !std::isfinite(beta)) {
    res.converged = beta == 0.0;
    res.rel_residual = beta == 0.0 ? 0.0 : 1.0;
    return res;
  }
  ws.V.col(0) = b / beta;
  ws.g.setZero();
  ws.g[0] = beta;
  int k = 0;
  for (; k < ws.m; ++k) {
    auto zk = ws.Z.col(k);
    ws.y.setZero();  // (scratch until the back substitution)
    precond(ws.V.col(k), zk);
    apply(zk, ws.w);
    // Modified Gram-Schmidt against the basis so far.
    for (int i = 0; i <= k; ++i) {
      ws.H(i, k) = ws.w.dot(ws.V.col(i));
      ws.w -= ws.H(i, k) * ws.V.col(i);
    }
    const double hn = ws.w.norm();
    ws.H(k + 1, k) = hn;
    if (hn > 0.0) ws.V.col(k + 1) = ws.w / hn;
    // Givens rotations keep H upper triangular; |g[k+1]| is the residual norm.
    for (int i = 0; i < k; ++i) {
      const double t = ws.cs[i] * ws.H(i, k) + ws.sn[i] * ws.H(i + 1, k);
      ws.H(i + 1, k) = -ws.sn[i] * ws.H(i, k) + ws.cs[i] * ws.H(i + 1, k);
      ws.H(i, k) = t;
    }
    const double den = std::hypot(ws.H(k, k), ws.H(k + 1, k));
    if (!(den > 0.0) || !std::isfinite(den)) break;  // breakdown: keep what we have
    ws.cs[k] = ws.H(k, k) / den;
    ws.sn[k] = ws.H(k + 1, k) / den;
    ws.H(k, k) = den;
    ws.H(k + 1, k) = 0.0;
    ws.g[k + 1] = -ws.sn[k] * ws.g[k];
    ws.g[k] = ws.cs[k] * ws.g[k];
    res.rel_residual = std::fabs(ws.g[k + 1]) / beta;
    if (res.rel_residual <= rtol || hn == 0.0) {
      ++k;
      res.converged = true;
      break;
    }
  }
  res.iterations = k;
  // Back substitution for the least-squares coefficients, then x = Z y.
  for (int i = k - 1; i >= 0; --i) {
    double s = ws.g[i];
    for (int j = i + 1; j < k; ++j) s -= ws.H(i, j) * ws.y[j];
    ws.y[i] = s / ws.H(i, i);
  }
  for (int j = 0; j < k; ++j) x += ws.y[j] * ws.Z.col(j);
  if (!x.allFinite()) {
    x.setZero();
    res.converged = false;
    res.rel_residual = 1.0;
  }
  return res;
}

}  // namespace smatwin
