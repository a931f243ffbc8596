// Time integrators: semi-implicit (symplectic) Euler, classical RK4, and backward Euler with
// Newton on a fixed-pattern sparse LDL^T (coil dashpots condensed into the step).
#include <algorithm>
#include <cmath>

#include "sim.hpp"

namespace smatwin {

void Simulator::ForceAt(double tau, Vec& out) const {
  const double fmax = model_.cp.f_max;
  for (int c = 0; c < F0_.size(); ++c) out[c] = std::clamp(F0_[c] + rate_[c] * tau, 0.0, fmax);
}

void Simulator::StepSymplectic(State& s, double h) {
  const Model& m = model_;
  ForceAt(tau_, ws_.F);
  ForceOut out;
  out.f = &ws_.f;
  out.xd_rate = &ws_.xd_rate;
  out.drag = drag_;
  out.tension = &ws_.tension;
  out.theta_ref = &s.theta;
  ComputeForces(m, s.q, s.v, s.xd, ws_.F, s.anchors, out);
  s.v += h * ws_.f.cwiseProduct(m.inv_mass);
  s.q += h * s.v;
  s.xd += h * ws_.xd_rate;
  Constrain(s, h, live_.res);
}

void Simulator::Constrain(State& s, double h, RunResult& res) {
  const Model& m = model_;
  if (!m.stretch_constraint) return;
  const OptionsDef& op = m.scene.options;
  double err = 0.0;
  int it = ws_.proj.Project(m, s.q, s.v, op.constraint_tol, op.constraint_max_iter, &err);
  // The velocity step's impulse corrects the tension the step assumed: -mu/h (mu compresses).
  const Vec& mu = ws_.proj.velocity_impulse();
  for (int e = 0; e < ws_.tension.size(); ++e) ws_.tension[e] -= mu[e] / h;
  if (it < 0) {
    ++res.constraint_failures;
    res.constraint_iters += op.constraint_max_iter;
  } else {
    res.constraint_iters += it;
  }
}

void Simulator::StepRk4(State& s, double h) {
  const Model& m = model_;
  ForceOut out;
  out.f = &ws_.f;
  out.xd_rate = &ws_.xd_rate;
  out.drag = drag_;
  out.tension = &ws_.tension;
  out.theta_ref = &s.theta;
  auto eval = [&](const Vec& q, const Vec& v, const Vec& xd, double tau, Vec& kq, Vec& kv,
                  Vec& kx) {
    ForceAt(tau, ws_.F);
    ComputeForces(m, q, v, xd, ws_.F, s.anchors, out);
    kq = v;
    kv = ws_.f.cwiseProduct(m.inv_mass);
    kx = ws_.xd_rate;
  };
  eval(s.q, s.v, s.xd, tau_, ws_.k1q, ws_.k1v, ws_.k1x);
  ws_.q1 = s.q + 0.5 * h * ws_.k1q;
  ws_.v1 = s.v + 0.5 * h * ws_.k1v;
  ws_.x1 = s.xd + 0.5 * h * ws_.k1x;
  eval(ws_.q1, ws_.v1, ws_.x1, tau_ + 0.5 * h, ws_.k2q, ws_.k2v, ws_.k2x);
  ws_.q1 = s.q + 0.5 * h * ws_.k2q;
  ws_.v1 = s.v + 0.5 * h * ws_.k2v;
  ws_.x1 = s.xd + 0.5 * h * ws_.k2x;
  eval(ws_.q1, ws_.v1, ws_.x1, tau_ + 0.5 * h, ws_.k3q, ws_.k3v, ws_.k3x);
  ws_.q1 = s.q + h * ws_.k3q;
  ws_.v1 = s.v + h * ws_.k3v;
  ws_.x1 = s.xd + h * ws_.k3x;
  eval(ws_.q1, ws_.v1, ws_.x1, tau_ + h, ws_.k4q, ws_.k4v, ws_.k4x);
  s.q += (h / 6.0) * (ws_.k1q + 2.0 * ws_.k2q + 2.0 * ws_.k3q + ws_.k4q);
  s.v += (h / 6.0) * (ws_.k1v + 2.0 * ws_.k2v + 2.0 * ws_.k3v + ws_.k4v);
  s.xd += (h / 6.0) * (ws_.k1x + 2.0 * ws_.k2x + 2.0 * ws_.k3x + ws_.k4x);
  Constrain(s, h, live_.res);
}

bool Simulator::StepImplicit(State& s, double h, RunResult& res) {
  const Model& m = model_;
  const OptionsDef& op = m.scene.options;
  const int nd = 2 * m.n;
  ForceAt(tau_ + h, ws_.F1);
  ForceOut out;
  out.f = &ws_.f;
  out.xd_new = &ws_.xd_new;
  out.jac = &ws_.jx;
  out.h = h;
  out.implicit = true;
  out.drag = drag_;
  out.tension = &ws_.tension;
  out.theta_ref = &s.theta;
  out.seg_mode = &ws_.seg_mode;
  out.stick_mode = &ws_.stick_mode;
  // Residual r(v) = M (v - v_n) - h f(q_n + h v, v); with `jac` also its Jacobian (into jx).
  auto eval = [&](const Vec& v, Vec& r, bool jac) {
    ws_.qk = s.q + h * v;
    out.jac = jac ? &ws_.jx : nullptr;
    if (jac) std::copy(ws_.base.begin(), ws_.base.end(), ws_.jx.begin());
    ComputeForces(m, ws_.qk, v, s.xd, ws_.F1, s.anchors, out);
    ++res.force_evals;
    for (int d = 0; d < nd; ++d) r[d] = m.mass[d] * (v[d] - s.v[d]) - h * ws_.f[d];
    return r.norm();
  };
  Csc& J = const_cast<Csc&>(m.jac);
  auto factor = [&](std::vector<double>& values) {
    J.x.swap(values);
    bool ok = ws_.ldl.Factor(J);
    J.x.swap(values);
    ++res.factorizations;
    return ok;
  };
  auto direction = [&]() {
    for (int d = 0; d < nd; ++d) ws_.dv[d] = -ws_.r[d];
    ws_.ldl.Solve(ws_.dv.data());
    return ws_.dv.allFinite();
  };
  ws_.vk = s.v;
  out.freeze = false;
  double rnorm = eval(ws_.vk, ws_.r, true);
  ws_.jcur.swap(ws_.jx);  // J at vk
  bool jcur_valid = true;
  uint64_t cur_modes = out.modes, factored_modes = 0;
  // Factorises J at vk, assembling it first if the last evaluation there skipped it.
  auto factor_at_vk = [&]() {
    if (!jcur_valid) {
      eval(ws_.vk, ws_.r, true);
      ws_.jcur.swap(ws_.jx);
      jcur_valid = true;
    }
    factored_modes = cur_modes;
    return factor(ws_.jcur);
  };
  bool converged = false;
  // Tries vk + alpha*dv; true on a decrease of |r| (the point is left in v1, dv1).
  double rn = 0.0;
  auto trial = [&](double alpha) {
    ws_.v1 = ws_.vk + alpha * ws_.dv;
    rn = eval(ws_.v1, ws_.dv1, false);
    return rn < (1.0 - 1e-4 * alpha) * rnorm;
  };
  for (int it = 0; it < op.newton_max_iter; ++it) {
    ++res.newton_iters;
    out.freeze = it + 1 >= op.newton_freeze;
    // Modified Newton: the factor is reused while every non-smooth branch (contact,
    // stick/slip, slider, stop) stays as it was when it was computed.
    bool fresh = false;
    if (it == 0 || cur_modes != factored_modes ||
        (op.newton_refactor > 0 && it % op.newton_refactor == 0)) {
      if (!factor_at_vk()) return false;
      fresh = true;
    }
    if (!direction()) return false;
    double step = h * ws_.dv.lpNorm<Eigen::Infinity>();
    if (it > 0 && step <= op.newton_tol) {
      // Converged: the correction moves no particle by more than newton_tol. Take it
      // without another evaluation (the dashpot lengths are updated below).
      ws_.vk += ws_.dv;
      converged = true;
      break;
    }
    bool ok = trial(1.0);
    if (!ok && !fresh) {  // stale factor: refactorise at vk and try again
      if (!factor_at_vk()) return false;
      if (!direction()) return false;
      step = h * ws_.dv.lpNorm<Eigen::Infinity>();
      ok = trial(1.0);
    }
    if (!ok && out.modes != cur_modes) {
      // The full step crossed a branch (typically a particle landing): predict the branch
      // set of the end point, i.e. step from vk with the Jacobian evaluated there.
      uint64_t alt_modes = out.modes;
      eval(ws_.v1, ws_.dv1, true);
      ws_.jalt.swap(ws_.jx);
      if (!factor(ws_.jalt)) return false;
      factored_modes = alt_modes;
      if (!direction()) return false;
      step = h * ws_.dv.lpNorm<Eigen::Infinity>();
      ok = trial(1.0);
    }
    // Backtracking line search on |r| along the last direction.
    double alpha = 1.0;
    for (int ls = 0; !ok && ls < op.newton_linesearch; ++ls) {
      alpha *= 0.5;
      ok = trial(alpha);
    }
    if (!ok) ++res.newton_stalls;  // no decrease found: keep the smallest step tried
    ws_.vk = ws_.v1;
    ws_.r = ws_.dv1;
    jcur_valid = false;
    cur_modes = out.modes;
    rnorm = rn;
    ws_.last_correction = step;
    if (ok && step <= op.newton_tol) {
      converged = true;
      break;
    }
  }
  if (m.stretch_constraint) ImplicitConstraintCorrection(s, h);
  // Dashpot lengths consistent with the accepted end-of-step state.
  out.jac = nullptr;
  ws_.qk = s.q + h * ws_.vk;
  CoilForces(m, ws_.qk, ws_.vk, s.xd, ws_.F1, out);
  s.v = ws_.vk;
  s.q += h * s.v;
  s.xd = ws_.xd_new;
  return converged;
}

void Simulator::ImplicitConstraintCorrection(const State& s, double h) {
  const Model& m = model_;
  const int ne = static_cast<int>(m.springs.size()), nd = 2 * m.n;
  // Edge errors and directions at the Newton solution q = q_n + h v.
  for (int e = 0; e < ne; ++e) {
    const Spring& sp = m.springs[e];
    Vec2 d = P(s.q, sp.j) - P(s.q, sp.i) + h * (P(ws_.vk, sp.j) - P(ws_.vk, sp.i));
    double len = d.norm();
    ws_.cG[e] = len - sp.rest;
    ws_.cN.segment<2>(2 * e) = d / len;
  }
  // Small errors are left to the mass-metric projection that follows (cheap): the correction
  // matters where it is large enough for the stiff elements (contacts) to notice.
  if (ws_.cG.lpNorm<Eigen::Infinity>() < m.scene.options.constraint_correction) return;
  // Y = A^-1 G^T with the last factor of the step's matrix (G: -n_e at i, +n_e at j).
  for (int e = 0; e < ne; ++e) {
    const Spring& sp = m.springs[e];
    double* col = ws_.cY.col(e).data();
    std::fill(col, col + nd, 0.0);
    col[2 * sp.i] = -ws_.cN[2 * e], col[2 * sp.i + 1] = -ws_.cN[2 * e + 1];
    col[2 * sp.j] = ws_.cN[2 * e], col[2 * sp.j + 1] = ws_.cN[2 * e + 1];
    ws_.ldl.Solve(col);
  }
  for (int k = 0; k < ne; ++k) {
    const Spring& sk = m.springs[k];
    const Vec2 nk = ws_.cN.segment<2>(2 * k);
    for (int l = 0; l < ne; ++l)
      ws_.cS(k, l) =
          nk.dot(ws_.cY.col(l).segment<2>(2 * sk.j) - ws_.cY.col(l).segment<2>(2 * sk.i));
  }
  // h G dv = -g with dv = Y dL: the impulses dL that put the edges back to their lengths.
  ws_.cLlt.compute(ws_.cS);
  if (ws_.cLlt.info() != Eigen::Success) return;  // the mass-metric projection still follows
  ws_.cG *= -1.0 / h;
  ws_.cLlt.solveInPlace(ws_.cG);
  ws_.vk.noalias() += ws_.cY * ws_.cG;
  // dL compresses the edge (+n on j): the tension the step should have had grows by -dL/h.
  ws_.tension -= ws_.cG / h;
}

bool Simulator::StepImplicitSplit(State& s, double h, RunResult& res, int depth) {
  const Model& m = model_;
  State& b = ws_.backup[depth];
  b.q = s.q;  // same sizes after the first step: no allocation
  b.v = s.v;
  b.xd = s.xd;
  b.anchors = s.anchors;
  ws_.tension_backup[depth] = ws_.tension;  // an attempt's implicit correction moves it
  // The constraint projects accepted steps only (not an attempt that is redone as halves).
  if (StepImplicit(s, h, res)) return Constrain(s, h, res), true;
  if (depth >= m.scene.options.newton_split) return Constrain(s, h, res), false;
  ++res.step_splits;
  s.q = b.q;
  s.v = b.v;
  s.xd = b.xd;
  s.anchors = b.anchors;
  ws_.tension = ws_.tension_backup[depth];
  const double tau0 = tau_;
  bool ok = StepImplicitSplit(s, 0.5 * h, res, depth + 1);
  for (size_t g = 0; g < m.segs.size(); ++g) {
    const int k = static_cast<int>(g);
    if (m.cp.stop_lo && s.xd[k] < 0.0) s.xd[k] = 0.0;
    if (m.cp.stop_hi && s.xd[k] > m.segs[g].xd0) s.xd[k] = m.segs[g].xd0;
  }
  UpdateAnchors(m, s.q, s.v, s.anchors);
  UpdateBendAngles(m, s.q, s.theta);
  tau_ = tau0 + 0.5 * h;
  ok = StepImplicitSplit(s, 0.5 * h, res, depth + 1) && ok;
  tau_ = tau0;
  return ok;
}

double Simulator::ExplicitLimit() const {
  // Per particle: 2 / (omega + damping rate), a bound for explicit stability (Gershgorin-like).
  const Model& m = model_;
  std::vector<double> K(m.n, 0.0), C(m.n, 0.0);
  for (const Spring& sp : m.springs) {
    if (m.stretch_constraint) break;  // constrained edges: no stretch spring to resolve
    K[sp.i] += m.k_stretch, K[sp.j] += m.k_stretch;
    C[sp.i] += m.b_stretch, C[sp.j] += m.b_stretch;
  }
  for (const Bend& b : m.bends) {
    double l = m.springs[0].rest;
    double kb = m.k_bend / (l * l), cb = m.b_bend / (l * l);
    K[b.i] += kb, K[b.k] += kb, K[b.j] += 4 * kb;
    C[b.i] += cb, C[b.k] += cb, C[b.j] += 4 * cb;
  }
  for (const CoilSeg& sg : m.segs) {
    K[sg.i] += m.cp.k, K[sg.j] += m.cp.k;
    C[sg.i] += m.cp.b, C[sg.j] += m.cp.b;
  }
  const TerrainDef& td = m.terrain.def();
  for (int p = 0; p < m.n_shell; ++p) {
    K[p] += td.k + td.k_tangent;
    C[p] += td.b + td.b_tangent;
  }
  double lim = 1e9;
  for (int p = 0; p < m.n; ++p) {
    double mp = m.mass[2 * p];
    lim = std::min(lim, 2.0 / (std::sqrt(K[p] / mp) + C[p] / mp));
  }
  return lim;
}

}  // namespace smatwin
