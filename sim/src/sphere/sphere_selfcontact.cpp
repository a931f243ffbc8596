// Self-contact of the spherical robot: ring points pressed against the hub, with its Jacobian.
#include <algorithm>
#include <cmath>

#include "penalty.hpp"
#include "sphere/sphere_model.hpp"

namespace smatwin {
namespace sphere {
namespace {

// Normal force of a penetration `depth` >= 0 at penetration rate `rate`, with the ground's C1
// onset (docs/model.md, Contact) so that Newton sees no kink at first touch; dk, db: its
// derivatives by depth and rate. Never pulls.
Penalty PushForce(const SelfContactDef& c, double depth, double rate) {
  const Penalty p = SmoothPenalty(c.k, c.b, c.smooth, depth, rate);
  return p.N > 0.0 ? p : Penalty();
}

}  // namespace

void AddSelfContactPattern(const SphereModel& m, std::vector<std::pair<int, int>>& pairs) {
  if (!m.selfc.hub) return;
  for (int p = 0; p < m.n_shell; ++p) pairs.emplace_back(p, m.centre);
}

void SelfContactCandidates(const SphereModel& m, const Vec& q, const Vec& v, double h,
                           ContactScan& scan, std::vector<std::pair<int, int>>& pairs) {
  pairs.clear();
  if (!m.selfc.rings) return;
  // A pair can close at most 2 vmax h within the step; twice that plus 1 mm is the margin (a
  // Newton iterate may overshoot the accepted velocities). Speeds above the run's limit stop it.
  double vmax = 0;
  for (int p = 0; p < m.n_shell; ++p) vmax = std::max(vmax, P3(v, p).squaredNorm());
  const double reach = m.selfc.ring_gap + 4.0 * std::sqrt(vmax) * h + 1e-3, reach2 = reach * reach;
  // No pair can be within reach if the closest pair at the last full scan, less twice the
  // largest displacement since, is beyond it: skip the 4005-pair scan (most steps of a crawl).
  if (scan.dmin >= 0.0) {
    double disp = 0;
    for (int p = 0; p < m.n_shell; ++p)
      disp = std::max(disp, (P3(q, p) - scan.q.segment<3>(3 * p)).squaredNorm());
    if (scan.dmin - 2.0 * std::sqrt(disp) > reach) return;
  }
  double dmin2 = 1e30;
  for (int p = 0; p < m.n_shell; ++p)
    for (int r = p + 1; r < m.n_shell; ++r) {
      if (m.shell_adjacent[static_cast<size_t>(p) * m.n_shell + r]) continue;
      const double d2 = (P3(q, p) - P3(q, r)).squaredNorm();
      dmin2 = std::min(dmin2, d2);
      if (d2 < reach2) pairs.emplace_back(p, r);
    }
  scan.q = q.head(3 * m.n_shell);
  scan.dmin = std::sqrt(dmin2);
}

namespace {

void RingRingForces(const SphereModel& m, const Vec& q, const Vec& v, SphereForceOut& out) {
  const SelfContactDef& c = m.selfc;
  if (!c.rings || !out.ring_pairs) return;
  Vec& f = *out.f;
  const double h = out.h, g0 = c.ring_gap;
  for (const auto& pr : *out.ring_pairs) {
    const int p = pr.first, r = pr.second;
    const Vec3 d = P3(q, p) - P3(q, r);
    const double l2 = d.squaredNorm();
    if (l2 >= g0 * g0) continue;
    const double l = std::sqrt(l2);
    if (l < 1e-9) continue;
    const Vec3 e = d / l;
    const Penalty ps = PushForce(c, g0 - l, -(P3(v, p) - P3(v, r)).dot(e));
    if (ps.N == 0.0) continue;
    ++out.self_contacts;
    out.modes = out.modes * 1000037u + static_cast<uint64_t>(p * m.n_shell + r + 11);
    f.segment<3>(3 * p) += ps.N * e;
    f.segment<3>(3 * r) -= ps.N * e;
    if (out.jac) {
      // The pair is not in the fixed sparsity pattern (any two ring points may meet): its
      // normal stiffness goes on the two diagonal blocks only. That over-estimates the pair's
      // stiffness (block-diagonal [k 0; 0 k] >= [k -k; -k k]): Newton stays a descent method on
      // the exact residual and converges, linearly while such a contact is on.
      const Mat3 cm = (h * h * ps.dk + h * ps.db) * e * e.transpose();
      AddSphereBlock(m, *out.jac, p, p, cm);
      AddSphereBlock(m, *out.jac, r, r, cm);
    }
  }
}

}  // namespace

void SelfContactForces(const SphereModel& m, const Vec& q, const Vec& v, SphereForceOut& out) {
  RingRingForces(m, q, v, out);
  const SelfContactDef& c = m.selfc;
  if (!c.hub) return;
  Vec& f = *out.f;
  const double h = out.h, r0 = c.hub_radius;
  const Vec3 xc = P3(q, m.centre), vc = P3(v, m.centre);
  for (int p = 0; p < m.n_shell; ++p) {
    const Vec3 d = P3(q, p) - xc;
    const double r2 = d.squaredNorm();
    if (r2 >= r0 * r0) continue;  // the common case: every point far outside the hub
    const double r = std::sqrt(r2);
    if (r < 1e-9) continue;  // exactly at the centre: no direction to push (never reached)
    const Vec3 e = d / r;
    const Penalty ps = PushForce(c, r0 - r, -(P3(v, p) - vc).dot(e));
    if (ps.N == 0.0) continue;
    ++out.self_contacts;
    out.modes = out.modes * 1000033u + static_cast<uint64_t>(p + 7);
    f.segment<3>(3 * p) += ps.N * e;
    f.segment<3>(3 * m.centre) -= ps.N * e;
    if (out.jac) {
      // Normal stiffness only: the geometric term of a pushing contact (-N/r across the normal)
      // is negative and is left out so the Jacobian stays positive definite (as the slack coils'
      // tension-only geometric stiffness); the residual is exact.
      const Mat3 cm = (h * h * ps.dk + h * ps.db) * e * e.transpose();
      AddSpherePair(m, *out.jac, p, m.centre, cm);
    }
  }
}

double SelfContactEnergy(const SphereModel& m, const Vec& q) {
  const SelfContactDef& c = m.selfc;
  const double ds = c.smooth;
  auto pot = [&](double depth) {
    if (depth <= 0) return 0.0;
    return depth < ds ? c.k * depth * depth * depth / (6 * ds)
                      : c.k * (0.5 * depth * depth - 0.5 * ds * depth + ds * ds / 6);
  };
  double e = 0.0;
  if (c.hub)
    for (int p = 0; p < m.n_shell; ++p)
      e += pot(c.hub_radius - (P3(q, p) - P3(q, m.centre)).norm());
  if (c.rings)
    for (int p = 0; p < m.n_shell; ++p)
      for (int r = p + 1; r < m.n_shell; ++r)
        if (!m.shell_adjacent[static_cast<size_t>(p) * m.n_shell + r])
          e += pot(c.ring_gap - (P3(q, p) - P3(q, r)).norm());
  return e;
}

double MinRingGap(const SphereModel& m, const Vec& q) {
  double g = 1e30;
  for (int p = 0; p < m.n_shell; ++p)
    for (int r = p + 1; r < m.n_shell; ++r)
      if (!m.shell_adjacent[static_cast<size_t>(p) * m.n_shell + r])
        g = std::min(g, (P3(q, p) - P3(q, r)).squaredNorm());
  return std::sqrt(g);
}

double MinHubDistance(const SphereModel& m, const Vec& q) {
  double r = 1e30;
  for (int p = 0; p < m.n_shell; ++p) r = std::min(r, (P3(q, p) - P3(q, m.centre)).norm());
  return r;
}

}  // namespace sphere
}  // namespace smatwin
