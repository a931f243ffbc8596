// Sphere internal forces: zero net force and moment (rings, hinges, coils, active and
// passive), and the hinge gradients against finite differences.
#include <cassert>
#include <cmath>
#include <cstdio>
#include <random>

#include "sphere/sphere_hinge.hpp"
#include "sphere_test.hpp"

using namespace smatwin;
using namespace smatwin::sphere;

namespace {

void test_internal_forces_balance() {
  SphereScene sc = sphere_test::Scene({"rings.b_bend = \"1e-5 N*m*s/rad\""});
  SphereModel m = CompileSphere(sc, SphereChannelNames(), {});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  Vec q = m.q0, v = Vec::Zero(3 * m.n), xd(m.segs.size()), F(m.coils.size());
  for (int d = 0; d < q.size(); ++d) q[d] += 2e-4 * u(rng), v[d] = 0.05 * u(rng);
  for (int s = 0; s < xd.size(); ++s) xd[s] = m.segs[s].xd0 * (0.5 + 0.5 * u(rng));
  for (int c = 0; c < F.size(); ++c) F[c] = 0.3 + 0.3 * u(rng);
  for (double h : {0.0, 2e-3}) {  // explicit law and the implicit (condensed) form
    Vec f(3 * m.n), xdn(m.segs.size());
    SphereForceOut out;
    out.f = &f;
    out.xd_new = &xdn;
    out.h = h;
    SphereInternalForces(m, q, v, xd, F, out);
    Vec3 sum = Vec3::Zero(), mom = Vec3::Zero();
    double scale = 0, total = 0;
    for (int p = 0; p < m.n; ++p) {
      sum += f.segment<3>(3 * p);
      mom += P3(q, p).cross(f.segment<3>(3 * p));
      scale = std::max(scale, f.segment<3>(3 * p).norm());
      total += f.segment<3>(3 * p).norm();
    }
    std::printf("  h=%g: |sum f| = %.3g N, |moment| = %.3g N*m, largest force %.3g N\n", h,
                sum.norm(), mom.norm(), scale);
    assert(scale > 1e-3);  // the check is not vacuous
    assert(sum.norm() < 1e-12 * total);
    assert(mom.norm() < 1e-12 * total * 0.1);
  }
  std::printf("ok internal forces sum to zero force and zero moment\n");
}

void test_hinge_gradients() {
  // The local stencil alone (c = 0) and with the body-axis term (rings.normal_axis; the poles p
  // and m are the seventh and eighth points).
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  const double R = 0.045;
  for (const double c_axis : {0.0, R}) {
    for (int trial = 0; trial < 20; ++trial) {
      Vec3 x[8];
      const double ph[6] = {-M_PI / 2, -M_PI / 16, 0, M_PI / 16, M_PI / 2, M_PI};
      for (int k = 0; k < 6; ++k)
        x[k] = R * Vec3(std::cos(ph[k]), std::sin(ph[k]), 0) + 4e-3 * Vec3(u(rng), u(rng), u(rng));
      x[6] = Vec3(0, 0, R) + 4e-3 * Vec3(u(rng), u(rng), u(rng));
      x[7] = Vec3(0, 0, -R) + 4e-3 * Vec3(u(rng), u(rng), u(rng));
      HingeEval he = EvalHinge(x[0], x[1], x[2], x[3], x[4], x[5], true, &x[6], &x[7], c_axis);
      const double eps = 1e-7;
      const int np = c_axis > 0 ? 8 : 6;
      for (int k = 0; k < np; ++k)
        for (int c = 0; c < 3; ++c) {
          Vec3 y[8];
          for (int z = 0; z < 8; ++z) y[z] = x[z];
          y[k][c] += eps;
          HingeEval a = EvalHinge(y[0], y[1], y[2], y[3], y[4], y[5], false, &y[6], &y[7], c_axis);
          y[k][c] -= 2 * eps;
          HingeEval b = EvalHinge(y[0], y[1], y[2], y[3], y[4], y[5], false, &y[6], &y[7], c_axis);
          const double dt = (a.theta - b.theta) / (2 * eps), dp = (a.psi - b.psi) / (2 * eps);
          assert(std::fabs(dt - he.gt[k][c]) < 1e-5 * (1 + std::fabs(dt)));
          assert(std::fabs(dp - he.gp[k][c]) < 1e-5 * (1 + std::fabs(dp)));
        }
      if (c_axis == 0.0) assert(he.gt[6].norm() == 0.0 && he.gp[7].norm() == 0.0);
    }
  }
  std::printf("ok hinge gradients agree with finite differences (with and without the axis)\n");
}

void test_the_axis_term_keeps_the_normal_where_the_local_one_vanishes() {
  // a, j, b and o on one line (a ring crumpled flat through j): both local terms of N vanish
  // and theta is undefined (the snap that stopped jump_b); the diameter between the poles off
  // the ring still defines the plane, and theta is that of the joint in it.
  const double R = 0.045;
  const Vec3 xa(0, -R, 0), xj(0, 0, 0), xb(0, R, 0), xo(0, 2 * R, 0);
  const Vec3 xi(-0.002, -0.008, 0), xk(-0.002, 0.008, 0);  // a sharp fold at j in the x-y plane
  const Vec3 xp(0, 0, R), xm(0, 0, -R);
  HingeEval bare = EvalHinge(xa, xi, xj, xk, xb, xo, true);
  HingeEval axis = EvalHinge(xa, xi, xj, xk, xb, xo, true, &xp, &xm, R);
  std::printf("  local normal only: theta %g; with the axis: theta %.4f rad, |grad| %.3g\n",
              bare.theta, axis.theta, axis.gt[2].norm());
  assert(!std::isfinite(bare.theta) || !bare.gt[2].allFinite());
  const double expect =
      std::atan2(Vec3(0, 0, 1).dot((xj - xi).cross(xk - xj)), (xj - xi).dot(xk - xj));
  assert(std::fabs(axis.theta - expect) < 1e-12 && axis.gt[2].allFinite());
  std::printf("ok the axis term keeps the hinge normal where the local one vanishes\n");
}

void test_hinge_survives_concave_joint() {
  // A joint pulled inward past flat (a coil squashing the ring): theta goes negative
  // continuously, psi stays 0 in the plane (the joint's own binormal would flip here).
  const double R = 0.045, a = M_PI / 16;
  Vec3 xa(R * std::cos(-M_PI / 2), R * std::sin(-M_PI / 2), 0);
  Vec3 xb(R * std::cos(M_PI / 2), R * std::sin(M_PI / 2), 0);
  Vec3 xi(R * std::cos(-a), R * std::sin(-a), 0), xk(R * std::cos(a), R * std::sin(a), 0);
  const Vec3 xo(-R, 0, 0);
  double prev = 1.0;
  for (double r = R; r > 0.8 * R; r -= 0.001) {
    HingeEval he = EvalHinge(xa, xi, Vec3(r, 0, 0), xk, xb, xo, false);
    assert(he.theta < prev && std::fabs(he.psi) < 1e-12);
    prev = he.theta;
  }
  assert(prev < 0);
  std::printf("ok hinge angle stays signed through a concave joint\n");
}

void test_hinge_survives_a_cap_folded_past_its_chord() {
  // The jump squash pulls the bottom pole inward past the chord between the two ring points a
  // quarter ring either side (docs/model-sphere.md, Ring bending): theta keeps decreasing
  // without a jump and psi stays 0 until the joint is well inside the ring. The normal
  // (xj - xa) x (xb - xj) of an earlier stencil vanished at r = 0 and flipped theta's sign.
  const double R = 0.045, a = M_PI / 16;
  const Vec3 xa(0, -R, 0), xb(0, R, 0), xo(-R, 0, 0);
  const Vec3 xi(R * std::cos(-a), R * std::sin(-a), 0), xk(R * std::cos(a), R * std::sin(a), 0);
  double prev = EvalHinge(xa, xi, Vec3(R, 0, 0), xk, xb, xo, false).theta;
  int steps = 0;
  for (double r = R - 0.5e-3; r > -0.3 * R; r -= 0.5e-3, ++steps) {
    HingeEval he = EvalHinge(xa, xi, Vec3(r, 0, 0), xk, xb, xo, false);
    assert(he.theta < prev && prev - he.theta < 0.2 && std::fabs(he.psi) < 1e-12);
    prev = he.theta;
  }
  assert(steps > 100 && prev < -2.5);  // folded through r = 0 to about -163 deg
  std::printf("ok hinge angle stays continuous through a cap folded past its chord\n");
}

}  // namespace

// A joint folded through 180 degrees: atan2 wraps from +pi to -pi there. Tracked from the last
// step's angle (SphereState::theta), the angle passes pi continuously, the hinge energy is
// continuous and its moment keeps opposing the fold; on atan2's range it flipped (the cause of a
// 0.05 mm strip's collapse after jump_b's release, docs/model-sphere.md).
void test_a_joint_folded_past_180_degrees_keeps_resisting() {
  assert(UnwrapAngle(1.0, 0.5) == 1.0);                    // within pi: exactly atan2's value
  assert(UnwrapAngle(-M_PI + 1e-3, M_PI - 1e-3) > M_PI);   // passed +pi
  assert(UnwrapAngle(M_PI - 1e-3, -M_PI + 1e-3) < -M_PI);  // passed -pi
  assert(std::fabs(UnwrapAngle(-3.0, 9.0) - (-3.0 + 4 * M_PI)) < 1e-12);  // two turns on
  SphereScene sc = sphere_test::Scene({});
  SphereModel m = CompileSphere(sc, SphereChannelNames(), {});
  SphereState s = InitialSphereState(m);
  const Hinge& hg = m.hinges[5];
  // Swing joint j's neighbour k about j in the joint's plane, from 170 to 190 degrees of turn:
  // the in-plane angle passes pi at 180.
  const Vec3 xi = P3(s.q, hg.i), xj = P3(s.q, hg.j), xk = P3(s.q, hg.k);
  const Vec3 d1 = (xj - xi).normalized(), l2 = xk - xj;
  Vec3 nrm = d1.cross(l2).normalized();
  double th0, ps0;
  HingeAngles(m, s.q, hg, &th0, &ps0);
  if (th0 < 0) nrm = -nrm;  // turning about nrm increases theta
  const Vec3 perp = nrm.cross(d1);
  double e_prev = -1, th_prev = 0;
  int crossed = 0;
  for (double deg = 170; deg <= 190.01; deg += 1.0) {
    const double a = deg * M_PI / 180;
    s.q.segment<3>(3 * hg.k) = xj + l2.norm() * (std::cos(a) * d1 + std::sin(a) * perp);
    double raw, ps;
    HingeAngles(m, s.q, hg, &raw, &ps);
    SphereUpdateHingeAngles(m, s);
    const double th = s.theta[&hg - m.hinges.data()];
    crossed += raw < 0 && th > 0;
    assert(std::fabs(th - a) < 0.05);  // the turn itself, beyond pi too
    if (e_prev >= 0) {
      assert(th > th_prev);
      // energy continuous and rising as the fold deepens (the hinge's own term dominates it)
      const double e = ComputeSphereEnergy(m, s).hinge;
      assert(e > e_prev && e - e_prev < 0.05 * e_prev);
      e_prev = e;
    } else {
      e_prev = ComputeSphereEnergy(m, s).hinge;
    }
    th_prev = th;
  }
  assert(crossed >= 5);  // the sweep really passed atan2's wrap
  std::printf("ok a joint folded past 180 degrees keeps resisting\n");
}

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_internal_forces_balance();
  test_hinge_gradients();
  test_the_axis_term_keeps_the_normal_where_the_local_one_vanishes();
  test_hinge_survives_concave_joint();
  test_hinge_survives_a_cap_folded_past_its_chord();
  test_a_joint_folded_past_180_degrees_keeps_resisting();
  return 0;
}
