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

SegStep CoilSegmentImplicit(const CoilParams& cp, const CoilSeg& sg, double x, double xdot,
                            double xd0, double F, double h, uint8_t* mode, bool freeze) {
  const double Fp = cp.active_in_dashpot ? 0.0 : F, Fd = cp.active_in_dashpot ? F : 0.0;
  const double km = MemoryStiffness(cp, F);
  const double f_lock = cp.k * (x - xd0 - sg.xv0) + cp.b * xdot;
  const double g = f_lock - Fd + km * (sg.xd0 - xd0);
  SegStep r;
  r.xd1 = xd0;
  if (freeze && mode != nullptr) {
    r.free = *mode != 0;
  } else {
    r.free = Slides(cp, sg, x, g, F);
    if (mode != nullptr) *mode = r.free;
  }
  const double den = cp.b + cp.c + h * (cp.k + km);
  if (r.free) {
    r.xd1 = xd0 + h * g / den;
    if (cp.stop_lo && r.xd1 < 0.0) r.xd1 = 0.0, r.free = false;
    if (cp.stop_hi && r.xd1 > sg.xd0) r.xd1 = sg.xd0, r.free = false;
  }
  if (r.free) {
    r.dTdx = cp.k * (cp.c + h * km) / den;
    r.dTdv = cp.b * (cp.c + h * km) / den;
  } else {
    r.dTdx = cp.k;
    r.dTdv = cp.b;
  }
  r.tension = cp.k * (x - r.xd1 - sg.xv0) + cp.b * (xdot - (r.xd1 - xd0) / h) + Fp;
  return r;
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
      uint8_t* mode = out.seg_mode ? &(*out.seg_mode)[s] : nullptr;
      const SegStep st = CoilSegmentImplicit(cp, sg, x, xdot, xd[s], Fa, h, mode, out.freeze);
      T = st.tension, dTdx = st.dTdx, dTdv = st.dTdv;
      const double xd1 = st.xd1, xd0 = xd[s];
      const bool free = st.free;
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
