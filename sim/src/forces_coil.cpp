// SMA coil forces: chains of three-element segments (Voigt k,b in series with dashpot c and
// its slider, eqs. 1-4) plus the active force F of eq. (5) acting along the whole chain.
#include <algorithm>
#include <cmath>

#include "forces.hpp"

namespace smatwin {
namespace {

// Does the series dashpot slide? Eq. (4) with f the net force on the dashpot branch of the
// locked element: it slides under compression (f <= 0) or when B*x <= f*x_v^init. A cold coil
// (F = 0) slides both ways unless cold = hold (eq. 4 as printed, model-notes 3.3).
bool Slides(const CoilParams& cp, const CoilSeg& sg, double x, double f_net, double F) {
  if (f_net <= 0.0) return true;
  if (F <= 0.0 && cp.cold != ColdMode::kHold) return true;
  return cp.slider * x <= f_net * sg.xv0;
}

// Restoring force of a cold coil's memory (cold = recover): k_memory (x_d^init - x_d).
inline double MemoryStiffness(const CoilParams& cp, double F) {
  return F <= 0.0 && cp.cold == ColdMode::kRecover ? cp.k_memory : 0.0;
}

}  // namespace

SegEval CoilSegment(const CoilParams& cp, const CoilSeg& sg, double x, double xdot, double xd,
                    double F) {
  // F acts across the whole segment (parallel) or inside the dashpot branch (dashpot).
  const double Fp = cp.active_in_dashpot ? 0.0 : F, Fd = cp.active_in_dashpot ? F : 0.0;
  const double km = MemoryStiffness(cp, F);
  double f_lock = cp.k * (x - xd - sg.xv0) + cp.b * xdot;
  double g = f_lock - Fd + km * (sg.xd0 - xd);
  double rate = 0.0;
  if (Slides(cp, sg, x, g, F)) rate = g / (cp.b + cp.c);
  if (cp.stop_lo && xd <= 0.0 && rate < 0.0) rate = 0.0;
  if (cp.stop_hi && xd >= sg.xd0 && rate > 0.0) rate = 0.0;
  SegEval e;
  e.xd_rate = rate;
  e.tension = f_lock - cp.b * rate + Fp;
  return e;
}

void CoilForces(const Model& m, const Vec& q, const Vec& v, const Vec& xd, const Vec& F,
                ForceOut& out) {
  Vec& f = *out.f;
  const CoilParams& cp = m.cp;
  const double h = out.h;
  for (size_t k = 0; k < m.segs.size(); ++k) {
    const CoilSeg& sg = m.segs[k];
    const int s = static_cast<int>(k);
    Vec2 d = P(q, sg.j) - P(q, sg.i);
    double x = d.norm();
    Vec2 e = d / x;
    double xdot = (P(v, sg.j) - P(v, sg.i)).dot(e);
    double Fa = F[sg.coil];
    double T, dTdx, dTdv;
    if (!out.implicit) {
      SegEval ev = CoilSegment(cp, sg, x, xdot, xd[s], Fa);
      T = ev.tension;
      if (out.xd_rate) (*out.xd_rate)[s] = ev.xd_rate;
      dTdx = dTdv = 0.0;
    } else {
      // Implicit: the end-of-step dashpot length is solved with the segment (backward Euler
      // on c*dx_d/dt = k(x - x_d - x_v0) + b(dx/dt - dx_d/dt)), so it enters the Jacobian.
      const double Fp = cp.active_in_dashpot ? 0.0 : Fa, Fd = cp.active_in_dashpot ? Fa : 0.0;
      double xd0 = xd[s];
      const double km = MemoryStiffness(cp, Fa);
      double f_lock = cp.k * (x - xd0 - sg.xv0) + cp.b * xdot;
      double g = f_lock - Fd + km * (sg.xd0 - xd0);
      double xd1 = xd0;
      bool free;
      if (out.freeze && out.seg_mode) {
        free = (*out.seg_mode)[s] != 0;
      } else {
        free = Slides(cp, sg, x, g, Fa);
        if (out.seg_mode) (*out.seg_mode)[s] = free;
      }
      const double den = cp.b + cp.c + h * (cp.k + km);
      if (free) {
        xd1 = xd0 + h * g / den;
        if (cp.stop_lo && xd1 < 0.0) xd1 = 0.0, free = false;
        if (cp.stop_hi && xd1 > sg.xd0) xd1 = sg.xd0, free = false;
      }
      if (free) {
        dTdx = cp.k * (cp.c + h * km) / den;
        dTdv = cp.b * (cp.c + h * km) / den;
      } else {
        dTdx = cp.k;
        dTdv = cp.b;
      }
      T = cp.k * (x - xd1 - sg.xv0) + cp.b * (xdot - (xd1 - xd0) / h) + Fp;
      (*out.xd_new)[s] = xd1;
      out.modes = out.modes * 31u + static_cast<uint64_t>(free ? 1 : (xd1 == xd0 ? 2 : 3));
      if (out.jac) {
        Mat2 ee = e * e.transpose();
        Mat2 c = (h * h * dTdx + h * dTdv) * ee +
                 h * h * (m.exact_hessian ? T : std::max(T, 0.0)) / x * (Mat2::Identity() - ee);
        AddPairBlock(m, *out.jac, sg.i, sg.j, c);
      }
    }
    f.segment<2>(2 * sg.i) += T * e;
    f.segment<2>(2 * sg.j) -= T * e;
  }
}

}  // namespace smatwin
