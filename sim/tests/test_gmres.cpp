// GMRES: solves non-symmetric systems to its tolerance, in one iteration with the exact
// preconditioner, reports non-convergence honestly, and allocates nothing once sized.
#include <cassert>
#include <cmath>
#include <cstdio>
#include <random>

#include "count_allocs.hpp"
#include "gmres.hpp"
#include "ldl.hpp"

using smatwin::Gmres;
using smatwin::GmresResult;
using smatwin::GmresWork;
using smatwin::Ldl;

namespace {

// A diagonally dominant non-symmetric matrix, and its symmetric part (the kind of
// preconditioner the sphere's Newton uses: a symmetric approximation of J).
struct Problem {
  Eigen::MatrixXd A, S;
  Eigen::VectorXd b;
};

Problem Make(int n, double skew, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Problem p;
  p.A.setZero(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = std::max(0, i - 3); j < std::min(n, i + 4); ++j) p.A(i, j) = u(rng);
    p.A(i, i) = 8.0 + u(rng);
  }
  Eigen::MatrixXd sym = 0.5 * (p.A + p.A.transpose()), asym = 0.5 * (p.A - p.A.transpose());
  p.A = sym + skew * asym;
  p.S = sym;
  p.b.setZero(n);
  for (int i = 0; i < n; ++i) p.b[i] = std::sin(0.3 * i) + 0.5;
  return p;
}

// The sparse LDL^T of the symmetric matrix m (the twin's own factor, as in the sphere's Newton;
// Eigen's dense LDLT or LU here took longer to compile than the whole test runs).
struct DenseLdl {
  smatwin::Csc a;
  Ldl ldl;
  explicit DenseLdl(const Eigen::MatrixXd& m) {
    a.n = static_cast<int>(m.rows());
    a.p.push_back(0);
    for (int j = 0; j < a.n; ++j) {
      for (int i = 0; i < a.n; ++i) {
        if (m(i, j) != 0.0) {
          a.i.push_back(i);
          a.x.push_back(m(i, j));
        }
      }
      a.p.push_back(static_cast<int>(a.i.size()));
    }
    ldl.Analyze(a);
    const bool ok = ldl.Factor(a);
    assert(ok);
    (void)ok;
  }
  void Solve(const Eigen::VectorXd& in, Eigen::VectorXd& out) const {
    out = in;
    ldl.Solve(out.data());
  }
};

void test_a_nonsymmetric_system_is_solved_to_the_tolerance() {
  Problem p = Make(60, 3.0, 1);
  DenseLdl pre(p.S);
  GmresWork ws;
  ws.Resize(60, 40);
  Eigen::VectorXd x(60), u(60);
  for (double tol : {1e-2, 1e-6, 1e-10}) {
    GmresResult r = Gmres([&](const auto& z, Eigen::VectorXd& out) { out = p.A * z; },
                          [&](const auto& in, auto&& out) {
                            pre.Solve(in, u);
                            out = u;
                          },
                          p.b, x, tol, ws);
    const double true_rel = (p.b - p.A * x).norm() / p.b.norm();
    std::printf("  tol %.0e: %d iterations, reported %.2e, true %.2e\n", tol, r.iterations,
                r.rel_residual, true_rel);
    assert(r.converged && true_rel <= tol * 1.0001 &&
           std::fabs(true_rel - r.rel_residual) <= 1e-9 + 1e-6 * true_rel);
  }
  std::printf("ok a non-symmetric system is solved to the tolerance asked\n");
}

void test_the_exact_preconditioner_converges_in_one_iteration() {
  Problem p = Make(40, 0.0, 2);  // symmetric (skew 0), so its LDL^T is the exact inverse
  DenseLdl exact(p.A);
  GmresWork ws;
  ws.Resize(40, 12);
  Eigen::VectorXd x(40), u(40);
  GmresResult r = Gmres([&](const auto& z, Eigen::VectorXd& out) { out = p.A * z; },
                        [&](const auto& in, auto&& out) {
                          exact.Solve(in, u);
                          out = u;
                        },
                        p.b, x, 1e-12, ws);
  std::printf("  exact preconditioner: %d iteration(s), residual %.2e\n", r.iterations,
              r.rel_residual);
  assert(r.converged && r.iterations == 1);
  std::printf("ok the exact preconditioner converges in one iteration\n");
}

void test_too_few_iterations_are_reported_not_converged_with_the_best_iterate() {
  Problem p = Make(80, 6.0, 3);
  GmresWork ws;
  ws.Resize(80, 3);
  Eigen::VectorXd x(80);
  GmresResult r = Gmres([&](const auto& z, Eigen::VectorXd& out) { out = p.A * z; },
                        [&](const auto& in, auto&& out) { out = in; }, p.b, x, 1e-12, ws);
  const double true_rel = (p.b - p.A * x).norm() / p.b.norm();
  std::printf("  3 iterations, no preconditioner: converged %d, residual %.2e (true %.2e)\n",
              r.converged, r.rel_residual, true_rel);
  assert(!r.converged && r.iterations == 3 && true_rel < 1.0);
  assert(std::fabs(true_rel - r.rel_residual) <= 1e-9);
  // A zero right-hand side: x = 0, converged, no iteration.
  Eigen::VectorXd z = Eigen::VectorXd::Zero(80);
  r = Gmres([&](const auto& v, Eigen::VectorXd& out) { out = p.A * v; },
            [&](const auto& in, auto&& out) { out = in; }, z, x, 1e-6, ws);
  assert(r.converged && r.iterations == 0 && x.norm() == 0.0);
  std::printf("ok too few iterations are reported as not converged, with the best iterate\n");
}

void test_a_solve_allocates_nothing_once_sized() {
  Problem p = Make(50, 2.0, 4);
  GmresWork ws;
  ws.Resize(50, 10);
  Eigen::VectorXd x(50), tmp(50);
  long before = g_allocs;
  GmresResult r = Gmres([&](const auto& z, Eigen::VectorXd& out) { out.noalias() = p.A * z; },
                        [&](const auto& in, auto&& out) { out = in; }, p.b, x, 1e-8, ws);
  const long n = g_allocs - before;
  std::printf("  %ld allocations in a solve of %d iterations\n", n, r.iterations);
  assert(n == 0 && r.iterations > 1);
  (void)tmp;
  std::printf("ok a solve allocates nothing once sized\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_a_nonsymmetric_system_is_solved_to_the_tolerance();
  test_the_exact_preconditioner_converges_in_one_iteration();
  test_too_few_iterations_are_reported_not_converged_with_the_best_iterate();
  test_a_solve_allocates_nothing_once_sized();
  return 0;
}
