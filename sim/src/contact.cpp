// Ground contact: Voigt normal force that never pulls, Coulomb friction by a spring anchor
// (stick while the anchor spring stays inside the static cone, drag the anchor when it slips).
#include <cmath>

#include "forces.hpp"
#include "penalty.hpp"

namespace smatwin {
namespace {

struct ContactEval {
  bool touching;
  double N;        // normal force, >= 0
  double ft;       // tangential force (along t)
  bool stick;      // inside the friction cone (elastic branch)
  bool normal_on;  // Voigt normal force active (not clamped)
  TerrainSample ts;
  double e;  // tangential offset from the anchor
  double depth;
  double dk, db;  // derivatives of N by depth and by depth rate
};

ContactEval EvalContact(const TerrainDef& td, const Terrain& ter, const Vec2& x, const Vec2& v,
                        const Anchor& an, bool friction, int frozen_stick = -1) {
  ContactEval c{};
  c.ts = ter.At(x.x());
  double depth = (c.ts.h - x.y()) * c.ts.n.y();  // distance below the local surface line
  c.depth = depth;
  if (depth <= 0.0) return c;
  c.touching = true;
  double drate = -v.dot(c.ts.n);
  const Penalty pen = SmoothPenalty(td.k, td.b, td.smooth, depth, drate);
  const double N = pen.N;
  c.dk = pen.dk;
  c.db = pen.db;
  c.normal_on = N > 0.0;
  c.N = std::max(N, 0.0);
  if (!friction || c.N == 0.0) return c;
  const Vec2& a = an.a;  // airborne particles drag their anchor along (UpdateAnchors)
  c.e = (x - a).dot(c.ts.t);
  double vt = v.dot(c.ts.t);
  double trial = -td.k_tangent * c.e - td.b_tangent * vt;
  double mu = an.touching && an.sliding ? td.mu_kinetic : td.mu_static;
  if (frozen_stick >= 0 ? frozen_stick == 1 : std::fabs(trial) <= mu * c.N) {
    c.stick = true;
    c.ft = trial;
  } else {
    c.stick = false;
    c.ft = std::copysign(td.mu_kinetic * c.N, trial);
  }
  return c;
}

}  // namespace

void ContactForces(const Model& m, const Vec& q, const Vec& v, const std::vector<Anchor>& anchors,
                   bool friction, ForceOut& out) {
  Vec& f = *out.f;
  const TerrainDef& td = m.terrain.def();
  const double h = out.h;
  for (int p = 0; p < m.n_shell; ++p) {
    Vec2 x = P(q, p);
    int frozen = out.freeze && out.stick_mode ? (*out.stick_mode)[p] : -1;
    ContactEval c = EvalContact(td, m.terrain, x, P(v, p), anchors[p], friction, frozen);
    if (!out.freeze && out.stick_mode) (*out.stick_mode)[p] = c.stick;
    if (!c.normal_on) {
      if (c.touching) ++out.contacts;
      continue;
    }
    // Branch record for the Newton solver: which particles push and which of them stick.
    out.modes = out.modes * 1000003u + static_cast<uint64_t>(p * 4 + 1 + 2 * c.stick);
    if (out.jac) {
      Mat2 cm = (h * h * c.dk + h * c.db) * c.ts.n * c.ts.n.transpose();
      if (c.stick) cm += (h * h * td.k_tangent + h * td.b_tangent) * c.ts.t * c.ts.t.transpose();
      AddBlock(m, *out.jac, p, p, cm);
    }
    if (!c.touching) continue;
    ++out.contacts;
    f.segment<2>(2 * p) += c.N * c.ts.n + c.ft * c.ts.t;
  }
}

void UpdateAnchors(const Model& m, const Vec& q, const Vec& v, std::vector<Anchor>& anchors) {
  const TerrainDef& td = m.terrain.def();
  for (int p = 0; p < m.n_shell; ++p) {
    Anchor& an = anchors[p];
    ContactEval c = EvalContact(td, m.terrain, P(q, p), P(v, p), an, true);
    Vec2 x = P(q, p);
    if (!c.touching || c.N == 0.0) {
      // Off the ground the anchor follows the particle, so a landing sticks where it was
      // at the end of the last step in the air.
      an.touching = false;
      an.sliding = false;
      an.a = x;
      continue;
    }
    an.touching = true;
    if (c.stick) {
      an.sliding = false;
    } else {
      // Drag the anchor so that its spring alone carries the kinetic friction force.
      an.sliding = true;
      an.a = x + (c.ft / td.k_tangent) * c.ts.t;
    }
  }
}

void ComputeForces(const Model& m, const Vec& q, const Vec& v, const Vec& xd, const Vec& F,
                   const std::vector<Anchor>& anchors, ForceOut& out) {
  Vec& f = *out.f;
  f.setZero();
  for (int p = 0; p < m.n; ++p) f[2 * p + 1] -= m.mass[2 * p] * m.gravity;
  if (out.drag > 0.0) {
    for (int d = 0; d < 2 * m.n; ++d) f[d] -= out.drag * m.mass[d] * v[d];
    if (out.jac) {
      for (int p = 0; p < m.n; ++p) {
        Mat2 c = out.h * out.drag * m.mass[2 * p] * Mat2::Identity();
        AddBlock(m, *out.jac, p, p, c);
      }
    }
  }
  out.contacts = 0;
  out.modes = 0;
  ShellForces(m, q, v, out);
  CoilForces(m, q, v, xd, F, out);
  ContactForces(m, q, v, anchors, m.scene.options.friction, out);
}

Energy ComputeEnergy(const Model& m, const State& s) {
  Energy e{0, 0, 0};
  for (int d = 0; d < 2 * m.n; ++d) e.kinetic += 0.5 * m.mass[d] * s.v[d] * s.v[d];
  for (int p = 0; p < m.n; ++p) e.gravity += m.mass[2 * p] * m.gravity * s.q[2 * p + 1];
  for (const Spring& sp : m.springs) {
    if (m.stretch_constraint) break;  // held at rest length: no stretch energy
    double dl = (P(s.q, sp.j) - P(s.q, sp.i)).norm() - sp.rest;
    e.elastic += 0.5 * m.k_stretch * dl * dl;
  }
  const bool unwrap = s.theta.size() == static_cast<int>(m.bends.size());
  for (size_t k = 0; k < m.bends.size(); ++k) {
    const Bend& b = m.bends[k];
    Vec2 d1 = P(s.q, b.j) - P(s.q, b.i), d2 = P(s.q, b.k) - P(s.q, b.j);
    double th = BendTurn(d1, d2);
    if (unwrap) th = UnwrapAngle(th, s.theta[static_cast<int>(k)]);
    e.elastic += 0.5 * m.k_bend * (th - b.rest) * (th - b.rest);
  }
  for (size_t k = 0; k < m.segs.size(); ++k) {
    const CoilSeg& sg = m.segs[k];
    double x = (P(s.q, sg.j) - P(s.q, sg.i)).norm();
    double dv = x - s.xd[static_cast<int>(k)] - sg.xv0;
    e.elastic += 0.5 * m.cp.k * dv * dv;
  }
  const TerrainDef& td = m.terrain.def();
  for (int p = 0; p < m.n_shell; ++p) {
    TerrainSample ts = m.terrain.At(s.q[2 * p]);
    double depth = (ts.h - s.q[2 * p + 1]) * ts.n.y();
    if (depth > 0) {
      const double ds = td.smooth;
      e.elastic += depth < ds ? td.k * depth * depth * depth / (6 * ds)
                              : td.k * (0.5 * depth * depth - 0.5 * ds * depth + ds * ds / 6);
    }
    const Anchor& an = s.anchors[p];
    if (an.touching && depth > 0) {
      double et = (P(s.q, p) - an.a).dot(ts.t);
      e.elastic += 0.5 * td.k_tangent * et * et;
    }
  }
  return e;
}

}  // namespace smatwin
