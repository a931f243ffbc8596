// Tests of the force models: bending invariants, energy consistency, implicit Jacobian.
#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "forces.hpp"
#include "model.hpp"
#include "scene.hpp"

using namespace smatwin;

namespace {

SceneDef BaseScene() {
  return ParseScene("[drive]\ntable = \"x.bin\"\npattern = \"BF\"\n", "test.toml");
}

Model Compile(const SceneDef& sc) {
  std::vector<std::string> names;
  for (char c : std::string("ABCDEFGHI")) names.emplace_back(1, c);
  return CompileModel(sc, names, std::vector<bool>(9, true));
}

// Bending forces of a randomly bent ring sum to zero force and zero moment.
void test_bending_forces_sum_to_zero_force_and_moment() {
  SceneDef sc = BaseScene();
  sc.shell.k_stretch = 0;
  sc.shell.b_stretch = 0;
  Model m = Compile(sc);
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0.0, 2e-3);
  Vec q = m.q0;
  for (int d = 0; d < q.size(); ++d) q[d] += g(rng);
  Vec v = Vec::Zero(q.size()), f = Vec::Zero(q.size());
  ForceOut out;
  out.f = &f;
  ShellForces(m, q, v, out);
  Vec2 sum(0, 0);
  double moment = 0, mag = 0;
  for (int p = 0; p < m.n_shell; ++p) {
    Vec2 fp = f.segment<2>(2 * p);
    sum += fp;
    Vec2 x = P(q, p);
    moment += x.x() * fp.y() - x.y() * fp.x();
    mag += fp.norm();
  }
  assert(mag > 1e-3);
  assert(sum.norm() < 1e-12 * mag + 1e-15);
  assert(std::fabs(moment) < 1e-12 * mag);
  std::printf("ok bending: |sum F| = %.2e, moment = %.2e, sum|F| = %.3g N\n", sum.norm(), moment,
              mag);
}

// A ring bent out of round relaxes back (energy-consistent sign): with damping only in the
// stretch, its bending energy falls over time under a few explicit steps.
void test_bent_ring_relaxes() {
  SceneDef sc = BaseScene();
  sc.shell.k_stretch = 0;  // bending alone
  Model m = Compile(sc);
  Vec q = m.q0;
  // Squash: x scaled by 1.15, y by 0.87 about the centre.
  Vec2 c = P(q, m.centre);
  for (int p = 0; p < m.n_shell; ++p) {
    q[2 * p] = c.x() + 1.15 * (q[2 * p] - c.x());
    q[2 * p + 1] = c.y() + 0.87 * (q[2 * p + 1] - c.y());
  }
  auto bend_energy = [&](const Vec& x) {
    double e = 0;
    for (const Bend& b : m.bends) {
      Vec2 d1 = P(x, b.j) - P(x, b.i), d2 = P(x, b.k) - P(x, b.j);
      double th = std::atan2(d1.x() * d2.y() - d1.y() * d2.x(), d1.dot(d2)) - b.rest;
      e += 0.5 * m.k_bend * th * th;
    }
    return e;
  };
  double e0 = bend_energy(q);
  // Forces are minus the energy gradient: a small step along f lowers E by a*|f|^2.
  Vec v = Vec::Zero(q.size()), f = Vec::Zero(q.size());
  ForceOut out;
  out.f = &f;
  ShellForces(m, q, v, out);
  const double a = 1e-6;
  Vec q1 = q + a * f;
  double de = bend_energy(q1) - e0, pred = -a * f.squaredNorm();
  assert(de < 0.0);
  assert(std::fabs(de - pred) < 0.01 * std::fabs(pred));
  // And gradient flow relaxes the bend.
  for (int k = 0; k < 3000; ++k) {
    f.setZero();
    ShellForces(m, q, v, out);
    q += 2e-4 * f;
  }
  double e1 = bend_energy(q);
  assert(e1 < 0.5 * e0);
  std::printf("ok relax: dE %.4g vs -a|f|^2 %.4g; bending energy %.3g -> %.3g J\n", de, pred, e0,
              e1);
}

// The assembled implicit Jacobian matches finite differences of the implicit residual
// (its dropped non-symmetric terms are small) on a perturbed ring touching the ground.
void test_implicit_jacobian_matches_finite_differences() {
  SceneDef sc = BaseScene();
  Model m = Compile(sc);
  State s = InitialState(m);
  std::mt19937 rng(2);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int d = 0; d < s.q.size(); ++d) s.q[d] += 3e-4 * g(rng), s.v[d] = 0.02 * g(rng);
  for (int p = 0; p < m.n; ++p) s.q[2 * p + 1] -= 5e-5;  // press the bottom in a little
  s.force.setConstant(std::getenv("FORCE0") ? 0.0 : 0.05);
  const double h = 5e-3;
  const int nd = 2 * m.n;
  auto residual = [&](const Vec& v, Vec& r, std::vector<double>* jac) {
    Vec f = Vec::Zero(nd), xdn = Vec::Zero(static_cast<int>(m.segs.size()));
    ForceOut out;
    out.f = &f;
    out.xd_new = &xdn;
    out.jac = jac;
    out.h = h;
    out.implicit = true;
    Vec q = s.q + h * v;
    ComputeForces(m, q, v, s.xd, s.force, s.anchors, out);
    r = m.mass.cwiseProduct(v - s.v) - h * f;
  };
  std::vector<double> jac(m.jac.x.size(), 0.0);
  for (int p = 0; p < m.n; ++p) {
    int slot = m.blk[static_cast<size_t>(p) * m.n + p];
    jac[m.slot_val[4 * slot]] += m.mass[2 * p];
    jac[m.slot_val[4 * slot + 3]] += m.mass[2 * p + 1];
  }
  Vec r0;
  residual(s.v, r0, &jac);
  // Dense copies.
  Eigen::MatrixXd Ja = Eigen::MatrixXd::Zero(nd, nd), Jf(nd, nd);
  for (int c = 0; c < nd; ++c)
    for (int k = m.jac.p[c]; k < m.jac.p[c + 1]; ++k) Ja(m.jac.i[k], c) = jac[k];
  const double eps = 1e-7;
  for (int c = 0; c < nd; ++c) {
    Vec vp = s.v, vm = s.v, rp, rm;
    vp[c] += eps;
    vm[c] -= eps;
    residual(vp, rp, nullptr);
    residual(vm, rm, nullptr);
    Jf.col(c) = (rp - rm) / (2 * eps);
  }
  double rel = (Ja - Jf).norm() / Jf.norm();
  double asym = (Jf - Jf.transpose()).norm() / Jf.norm();
  std::printf("ok jacobian: |Ja - Jfd|/|Jfd| = %.3g (non-symmetric part of Jfd %.3g)\n", rel, asym);
  for (int c = 0; c < nd; ++c)
    for (int r = 0; r < nd; ++r)
      if (std::fabs(Ja(r, c) - Jf(r, c)) > 0.05 * std::sqrt(Jf(r, r) * Jf(c, c)))
        std::printf("  J(%d,%d): assembled %.4g, fd %.4g\n", r, c, Ja(r, c), Jf(r, c));
  assert(rel < 0.05);
}

// A joint folded through 180 degrees of turn: atan2's angle jumps from +pi to -pi there, and
// on that range the joint's moment would flip from opposing the fold to feeding it. With the
// angle tracked from the last step (State::theta, UpdateBendAngles) the moment keeps opposing
// the fold and the bending energy rises continuously.
void test_a_joint_folded_past_180_degrees_keeps_resisting() {
  assert(UnwrapAngle(1.0, 0.5) == 1.0);                    // within pi: exactly atan2's value
  assert(UnwrapAngle(-M_PI + 1e-3, M_PI - 1e-3) > M_PI);   // passed +pi
  assert(UnwrapAngle(M_PI - 1e-3, -M_PI + 1e-3) < -M_PI);  // passed -pi
  SceneDef sc = BaseScene();
  sc.shell.k_stretch = 0;
  sc.shell.b_stretch = 0;
  sc.shell.b_bend = 0;
  Model full = Compile(sc);
  State s = InitialState(full);
  assert(s.theta.size() == static_cast<int>(full.bends.size()));
  // One joint alone (its neighbours' turns change too as k swings): the ring's bend 5, no coils.
  Model m = full;
  m.bends = {full.bends[5]};
  m.segs.clear();
  s.theta = s.theta.segment<1>(5).eval();
  const int bi = 0;
  const Bend& b = m.bends[bi];
  const Vec2 xi = P(s.q, b.i), xj = P(s.q, b.j), l2 = P(s.q, b.k) - xj;
  const Vec2 d1 = (xj - xi).normalized(), n(-d1.y(), d1.x());  // turning toward n: theta up
  Vec v = Vec::Zero(s.q.size()), f = Vec::Zero(s.q.size());
  double e_prev = -1.0;
  int wrapped = 0;
  for (double deg = 170.0; deg <= 190.01; deg += 1.0) {
    const double a = deg * M_PI / 180.0;
    s.q.segment<2>(2 * b.k) = xj + l2.norm() * (std::cos(a) * d1 + std::sin(a) * n);
    UpdateBendAngles(m, s.q, s.theta);
    assert(std::fabs(s.theta[bi] - a) < 1e-9);  // the turn itself, beyond pi too
    // The moment on k along increasing theta: against the fold (theta far above its rest).
    ForceOut out;
    out.f = &f;
    out.theta_ref = &s.theta;
    f.setZero();  // ShellForces adds into f
    ShellForces(m, s.q, v, out);
    const Vec2 up = n * std::cos(a) - d1 * std::sin(a);  // d(x_k)/d(theta)
    assert(f.segment<2>(2 * b.k).dot(up) < 0.0);
    // The same on atan2's range: past pi the moment feeds the fold (what the test guards).
    ForceOut raw;
    raw.f = &f;
    f.setZero();
    ShellForces(m, s.q, v, raw);
    if (a > M_PI) {
      assert(f.segment<2>(2 * b.k).dot(up) > 0.0);
      ++wrapped;
    }
    const double e = ComputeEnergy(m, s).elastic;
    assert(e > e_prev);
    if (e_prev >= 0.0) assert(e - e_prev < 0.2 * e_prev);  // continuous across pi
    e_prev = e;
  }
  assert(wrapped >= 9);
  std::printf("ok a joint folded past 180 degrees keeps resisting\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_bending_forces_sum_to_zero_force_and_moment();
  test_bent_ring_relaxes();
  test_implicit_jacobian_matches_finite_differences();
  test_a_joint_folded_past_180_degrees_keeps_resisting();
  return 0;
}
