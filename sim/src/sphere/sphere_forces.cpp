// Sphere forces with the implicit Jacobian: ring stretch, anisotropic hinges, coils, ground.
#include <algorithm>
#include <cmath>

#include "penalty.hpp"
#include "sphere/sphere_hinge.hpp"
#include "sphere/sphere_model.hpp"

namespace smatwin {
namespace sphere {
namespace {

inline void AddBlock(const SphereModel& m, std::vector<double>& jac, int a, int b, const Mat3& c) {
  const int* base = &m.slot_base[3 * m.blk[static_cast<size_t>(a) * m.n + b]];
  double* x = jac.data();
  // Each column's three rows are contiguous in the value array (sphere_model.cpp's slots).
  for (int col = 0; col < 3; ++col) Eigen::Map<Vec3>(x + base[col]) += c.col(col);
}
inline void AddPair(const SphereModel& m, std::vector<double>& jac, int a, int b, const Mat3& c) {
  AddBlock(m, jac, a, a, c);
  AddBlock(m, jac, b, b, c);
  AddBlock(m, jac, a, b, -c);
  AddBlock(m, jac, b, a, -c);
}

void RingForces(const SphereModel& m, const Vec& q, const Vec& v, SphereForceOut& out) {
  Vec& f = *out.f;
  const double h = out.h;
  for (const Link& k : m.links) {
    Vec3 d = P3(q, k.j) - P3(q, k.i);
    const double x = d.norm();
    Vec3 e = d / x;
    const double xdot = (P3(v, k.j) - P3(v, k.i)).dot(e);
    const double T = m.k_stretch * (x - k.rest) + m.b_stretch * xdot;
    f.segment<3>(3 * k.i) += T * e;
    f.segment<3>(3 * k.j) -= T * e;
    if (out.jac) {
      Mat3 ee = e * e.transpose();
      Mat3 c =
          (h * h * m.k_stretch + h * m.b_stretch) * ee + h * h * T / x * (Mat3::Identity() - ee);
      AddPair(m, *out.jac, k.i, k.j, c);
    }
  }
  // Hinges: E = 1/2 k_in (theta - theta0)^2 + 1/2 k_out psi^2; Gauss-Newton stiffness
  // k g g^T in the Jacobian (the residual is exact; the curvature terms are left out).
  const double c_in = m.b_bend, c_out = m.k_in > 0 ? m.b_bend * m.k_out / m.k_in : 0.0;
  for (size_t hi = 0; hi < m.hinges.size(); ++hi) {
    const Hinge& hg = m.hinges[hi];
    const int ps[8] = {hg.a, hg.i, hg.j, hg.k, hg.b, hg.o, hg.p, hg.mi};
    const int np = hg.p >= 0 ? 8 : 6;
    const Vec3 xp = hg.p >= 0 ? Vec3(P3(q, hg.p)) : Vec3::Zero();
    const Vec3 xm = hg.p >= 0 ? Vec3(P3(q, hg.mi)) : Vec3::Zero();
    HingeEval he = EvalHinge(P3(q, hg.a), P3(q, hg.i), P3(q, hg.j), P3(q, hg.k), P3(q, hg.b),
                             P3(q, hg.o), true, &xp, &xm, hg.p >= 0 ? m.hinge_axis : 0.0);
    double rt = 0, rp = 0;
    for (int z = 0; z < np; ++z) {
      rt += he.gt[z].dot(P3(v, ps[z]));
      rp += he.gp[z].dot(P3(v, ps[z]));
    }
    const double th = out.theta_ref ? UnwrapAngle(he.theta, (*out.theta_ref)[hi]) : he.theta;
    const double ft = m.k_in * (th - hg.theta0) + c_in * rt;
    const double fp = m.k_out * he.psi + c_out * rp;
    for (int z = 0; z < np; ++z) f.segment<3>(3 * ps[z]) -= ft * he.gt[z] + fp * he.gp[z];
    if (out.jac) {
      const double at = h * h * m.k_in + h * c_in, ap = h * h * m.k_out + h * c_out;
      for (int x = 0; x < np; ++x)
        for (int y = 0; y < np; ++y) {
          Mat3 c = at * he.gt[x] * he.gt[y].transpose() + ap * he.gp[x] * he.gp[y].transpose();
          AddBlock(m, *out.jac, ps[x], ps[y], c);
        }
    }
  }
}

void CoilForces3(const SphereModel& m, const Vec& q, const Vec& v, const Vec& xd, const Vec& F,
                 SphereForceOut& out) {
  Vec& f = *out.f;
  const CoilParams& cp = m.cp;
  const double h = out.h;
  for (size_t g = 0; g < m.segs.size(); ++g) {
    const CoilSeg& sg = m.segs[g];
    const int s = static_cast<int>(g);
    Vec3 d = P3(q, sg.j) - P3(q, sg.i);
    const double x = d.norm();
    Vec3 e = d / x;
    const double xdot = (P3(v, sg.j) - P3(v, sg.i)).dot(e);
    const double Fa = F[sg.coil];
    if (h <= 0.0) {  // no step: the explicit segment law (force checks in the tests)
      double T = CoilSegment(cp, sg, x, xdot, xd[s], Fa).tension;
      if (m.slack) T = std::max(T, 0.0);
      f.segment<3>(3 * sg.i) += T * e;
      f.segment<3>(3 * sg.j) -= T * e;
      continue;
    }
    // The planar twin's implicit segment step (forces_coil.cpp): the law is one-dimensional.
    uint8_t* mode = out.seg_mode ? &(*out.seg_mode)[s] : nullptr;
    const SegStep st = CoilSegmentImplicit(cp, sg, x, xdot, xd[s], Fa, h, mode, out.freeze);
    double T = st.tension, dTdx = st.dTdx, dTdv = st.dTdv;
    const double xd1 = st.xd1, xd0 = xd[s];
    const bool free = st.free;
    // A slack coil (coils.slack): a thin 45 mm helix buckles instead of pushing, so a segment
    // under compression carries nothing (a chain of pushing segments buckles sideways without
    // limit: the jump square's chains did, at 20 m/s).
    const bool slack = m.slack && T < 0.0;
    if (slack) T = 0.0, dTdx = dTdv = 0.0;
    if (out.xd_new) (*out.xd_new)[s] = xd1;
    out.modes =
        out.modes * 31u + static_cast<uint64_t>(slack ? 4 : (free ? 1 : (xd1 == xd0 ? 2 : 3)));
    if (out.jac) {
      Mat3 ee = e * e.transpose();
      Mat3 c =
          (h * h * dTdx + h * dTdv) * ee + h * h * std::max(T, 0.0) / x * (Mat3::Identity() - ee);
      AddPair(m, *out.jac, sg.i, sg.j, c);
    }
    f.segment<3>(3 * sg.i) += T * e;
    f.segment<3>(3 * sg.j) -= T * e;
  }
}

struct Contact3 {
  bool touching = false, normal_on = false, stick = false;
  double N = 0, dk = 0, db = 0, tn = 0;
  Vec3 ft = Vec3::Zero(), that = Vec3::Zero();
};

Contact3 EvalContact(const SphereModel& m, const Vec3& x, const Vec3& v, const Anchor3& an,
                     bool friction, int frozen) {
  const TerrainDef& td = m.scene.terrain;
  Contact3 c;
  const double depth = -m.gn.dot(x);
  if (depth <= 0.0) return c;
  c.touching = true;
  const double drate = -v.dot(m.gn);
  const Penalty pen = SmoothPenalty(td.k, td.b, td.smooth, depth, drate);
  const double N = pen.N;
  c.dk = pen.dk;
  c.db = pen.db;
  c.normal_on = N > 0.0;
  c.N = std::max(N, 0.0);
  if (!friction || c.N == 0.0) return c;
  Vec3 e = x - an.a;
  e -= m.gn * m.gn.dot(e);
  Vec3 vt = v - m.gn * m.gn.dot(v);
  Vec3 trial = -td.k_tangent * e - td.b_tangent * vt;
  const double mag = trial.norm();
  const double mu = an.touching && an.sliding ? td.mu_kinetic : td.mu_static;
  if (frozen >= 0 ? frozen == 1 : mag <= mu * c.N) {
    c.stick = true;
    c.ft = trial;
  } else {
    c.stick = false;
    c.that = mag > 0 ? Vec3(trial / mag) : Vec3::Zero();
    c.tn = mag;
    c.ft = td.mu_kinetic * c.N * c.that;
  }
  return c;
}

void GroundForces(const SphereModel& m, const Vec& q, const Vec& v,
                  const std::vector<Anchor3>& anchors, bool friction, SphereForceOut& out) {
  Vec& f = *out.f;
  const TerrainDef& td = m.scene.terrain;
  const double h = out.h;
  const Mat3 Pt = Mat3::Identity() - m.gn * m.gn.transpose();
  for (int p = 0; p < m.n_shell; ++p) {
    const int frozen = out.freeze && out.stick_mode ? (*out.stick_mode)[p] : -1;
    Contact3 c = EvalContact(m, P3(q, p), P3(v, p), anchors[p], friction, frozen);
    if (!out.freeze && out.stick_mode) (*out.stick_mode)[p] = c.stick;
    if (!c.normal_on) {
      if (c.touching) ++out.contacts;
      continue;
    }
    out.modes = out.modes * 1000003u + static_cast<uint64_t>(p * 4 + 1 + 2 * c.stick);
    if (out.jac) {
      Mat3 cm = (h * h * c.dk + h * c.db) * m.gn * m.gn.transpose();
      const double kt = h * h * td.k_tangent + h * td.b_tangent;
      if (c.stick)
        cm += kt * Pt;
      else if (c.tn > 0)  // the slip force turns with the anchor spring: tangential stiffness
        cm += kt * (td.mu_kinetic * c.N / c.tn) * (Pt - c.that * c.that.transpose());
      AddBlock(m, *out.jac, p, p, cm);
    }
    ++out.contacts;
    f.segment<3>(3 * p) += c.N * m.gn + c.ft;
  }
}

}  // namespace

void AddSpherePair(const SphereModel& m, std::vector<double>& jac, int a, int b, const Mat3& c) {
  AddPair(m, jac, a, b, c);
}
void AddSphereBlock(const SphereModel& m, std::vector<double>& jac, int a, int b, const Mat3& c) {
  AddBlock(m, jac, a, b, c);
}

void SphereInternalForces(const SphereModel& m, const Vec& q, const Vec& v, const Vec& xd,
                          const Vec& F, SphereForceOut& out) {
  out.f->setZero();
  out.modes = 0;
  out.self_contacts = 0;
  RingForces(m, q, v, out);
  CoilForces3(m, q, v, xd, F, out);
  SelfContactForces(m, q, v, out);
}

void SphereForces(const SphereModel& m, const Vec& q, const Vec& v, const Vec& xd, const Vec& F,
                  const std::vector<Anchor3>& anchors, bool friction, SphereForceOut& out) {
  Vec& f = *out.f;
  f.setZero();
  out.modes = 0;
  out.contacts = 0;
  for (int p = 0; p < m.n; ++p) f[3 * p + 2] -= m.pmass[p] * m.gravity;
  if (out.drag > 0.0) {
    for (int d = 0; d < 3 * m.n; ++d) f[d] -= out.drag * m.mass[d] * v[d];
    if (out.jac)
      for (int p = 0; p < m.n; ++p)
        AddBlock(m, *out.jac, p, p, out.h * out.drag * m.pmass[p] * Mat3::Identity());
  }
  RingForces(m, q, v, out);
  CoilForces3(m, q, v, xd, F, out);
  GroundForces(m, q, v, anchors, friction, out);
  out.self_contacts = 0;
  SelfContactForces(m, q, v, out);
}

void SphereUpdateAnchors(const SphereModel& m, const Vec& q, const Vec& v,
                         std::vector<Anchor3>& anchors) {
  const TerrainDef& td = m.scene.terrain;
  for (int p = 0; p < m.n_shell; ++p) {
    Anchor3& an = anchors[p];
    const Vec3 x = P3(q, p);
    Contact3 c = EvalContact(m, x, P3(v, p), an, true, -1);
    if (!c.touching || c.N == 0.0) {
      // In the air the anchor follows the particle: a landing sticks where it touches.
      an.touching = an.sliding = false;
      an.a = x;
      continue;
    }
    an.touching = true;
    if (c.stick) {
      an.sliding = false;
    } else {
      // Drag the anchor so that its spring alone carries the kinetic friction force.
      an.sliding = true;
      an.a = x + c.ft / td.k_tangent;
    }
  }
}

void SphereUpdateHingeAngles(const SphereModel& m, SphereState& s) {
  for (size_t i = 0; i < m.hinges.size(); ++i) {
    double th, ps;
    HingeAngles(m, s.q, m.hinges[i], &th, &ps);
    s.theta[i] = UnwrapAngle(th, s.theta[i]);
  }
}

void HingeAngles(const SphereModel& m, const Vec& q, const Hinge& h, double* theta, double* psi) {
  const Vec3 xp = h.p >= 0 ? Vec3(P3(q, h.p)) : Vec3::Zero();
  const Vec3 xm = h.p >= 0 ? Vec3(P3(q, h.mi)) : Vec3::Zero();
  HingeEval he = EvalHinge(P3(q, h.a), P3(q, h.i), P3(q, h.j), P3(q, h.k), P3(q, h.b), P3(q, h.o),
                           false, &xp, &xm, h.p >= 0 ? m.hinge_axis : 0.0);
  *theta = he.theta;
  *psi = he.psi;
}

SphereEnergy ComputeSphereEnergy(const SphereModel& m, const SphereState& s) {
  SphereEnergy e;
  for (int d = 0; d < 3 * m.n; ++d) e.kinetic += 0.5 * m.mass[d] * s.v[d] * s.v[d];
  for (int p = 0; p < m.n; ++p) e.gravity += m.pmass[p] * m.gravity * s.q[3 * p + 2];
  for (const Link& k : m.links) {
    const double dl = (P3(s.q, k.j) - P3(s.q, k.i)).norm() - k.rest;
    e.ring += 0.5 * m.k_stretch * dl * dl;
  }
  for (size_t i = 0; i < m.hinges.size(); ++i) {
    const Hinge& h = m.hinges[i];
    double th, ps;
    HingeAngles(m, s.q, h, &th, &ps);
    if (s.theta.size() == m.hinges.size()) th = UnwrapAngle(th, s.theta[i]);
    e.hinge += 0.5 * m.k_in * (th - h.theta0) * (th - h.theta0) + 0.5 * m.k_out * ps * ps;
  }
  for (size_t g = 0; g < m.segs.size(); ++g) {
    const CoilSeg& sg = m.segs[g];
    const double x = (P3(s.q, sg.j) - P3(s.q, sg.i)).norm();
    const double dv = x - s.xd[static_cast<int>(g)] - sg.xv0;
    e.coil += 0.5 * m.cp.k * dv * dv;
  }
  e.self = SelfContactEnergy(m, s.q);
  const TerrainDef& td = m.scene.terrain;
  for (int p = 0; p < m.n_shell; ++p) {
    const double depth = -m.gn.dot(P3(s.q, p));
    if (depth <= 0) continue;
    const double ds = td.smooth;
    e.ground += depth < ds ? td.k * depth * depth * depth / (6 * ds)
                           : td.k * (0.5 * depth * depth - 0.5 * ds * depth + ds * ds / 6);
    const Anchor3& an = s.anchors[p];
    if (an.touching) {
      Vec3 et = P3(s.q, p) - an.a;
      et -= m.gn * m.gn.dot(et);
      e.ground += 0.5 * td.k_tangent * et.squaredNorm();
    }
  }
  return e;
}

}  // namespace sphere
}  // namespace smatwin
