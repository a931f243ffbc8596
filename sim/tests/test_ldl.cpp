// LDL^T: the block factor (B = 2, 3) solves what the scalar one (B = 1, Ldl) solves, and both
// refuse what they cannot factor.
#include <cassert>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include "ldl.hpp"

using smatwin::BlockLdl;
using smatwin::Csc;
using smatwin::Ldl;

namespace {

// A random symmetric block-sparse matrix on nb blocks of size B (both triangles stored,
// whole blocks): a ring of neighbours plus random long links, made positive definite by a
// dominant diagonal unless `indefinite` (then one diagonal block is negative definite).
template <int B>
Csc RandomBlockMatrix(int nb, unsigned seed, bool indefinite = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = B * nb;
  std::vector<double> dense(static_cast<size_t>(n) * n, 0.0);
  std::vector<char> linked(static_cast<size_t>(nb) * nb, 0);
  auto link = [&](int a, int b) {
    if (a == b || linked[a * nb + b]) return;
    linked[a * nb + b] = linked[b * nb + a] = 1;
    for (int r = 0; r < B; ++r)
      for (int c = 0; c < B; ++c) {
        const double x = u(rng);
        dense[(B * a + r) * n + B * b + c] = x;
        dense[(B * b + c) * n + B * a + r] = x;
      }
  };
  for (int a = 0; a < nb; ++a) link(a, (a + 1) % nb), link(a, (a + 2) % nb);
  for (int k = 0; k < nb / 2; ++k) link(static_cast<int>(rng() % nb), static_cast<int>(rng() % nb));
  for (int a = 0; a < nb; ++a)
    for (int r = 0; r < B; ++r) {
      double row = 0;
      for (int c = 0; c < n; ++c) row += std::fabs(dense[(B * a + r) * n + c]);
      for (int c = 0; c < B; ++c)
        if (c != r) {
          const double x = 0.1 * u(rng);
          dense[(B * a + r) * n + B * a + c] = dense[(B * a + c) * n + B * a + r] =
              c > r ? x : dense[(B * a + c) * n + B * a + r];
        }
      dense[(B * a + r) * n + B * a + r] = row + 1.0 + std::fabs(u(rng));
    }
  if (indefinite)
    for (int r = 0; r < B; ++r) dense[(B * 1 + r) * n + B * 1 + r] *= -1.0;
  Csc m;
  m.n = n;
  m.p.assign(n + 1, 0);
  for (int c = 0; c < n; ++c) {
    for (int r = 0; r < n; ++r)
      if (linked[(r / B) * nb + c / B] || r / B == c / B) {
        m.i.push_back(r);
        m.x.push_back(dense[r * n + c]);
      }
    m.p[c + 1] = static_cast<int>(m.i.size());
  }
  return m;
}

double MaxResidual(const Csc& a, const std::vector<double>& x, const std::vector<double>& b) {
  std::vector<double> ax(a.n, 0.0);
  for (int c = 0; c < a.n; ++c)
    for (int k = a.p[c]; k < a.p[c + 1]; ++k) ax[a.i[k]] += a.x[k] * x[c];
  double r = 0;
  for (int i = 0; i < a.n; ++i) r = std::max(r, std::fabs(ax[i] - b[i]));
  return r;
}

template <int B>
void CheckAgainstScalar(int nb, unsigned seed, bool indefinite) {
  Csc a = RandomBlockMatrix<B>(nb, seed, indefinite);
  Ldl s;
  BlockLdl<B> bl;
  s.Analyze(a);
  bl.Analyze(a);
  // Factor twice with different values on the same pattern: refactorisation reuses the analysis.
  for (int round = 0; round < 2; ++round) {
    if (round == 1)
      for (double& x : a.x) x *= 1.5;
    assert(s.Factor(a));
    assert(bl.Factor(a));
    std::vector<double> b(a.n), xs, xb;
    for (int i = 0; i < a.n; ++i) b[i] = std::sin(0.37 * i) + 0.01 * i;
    xs = xb = b;
    s.Solve(xs.data());
    bl.Solve(xb.data());
    double diff = 0, scale = 0;
    for (int i = 0; i < a.n; ++i) {
      diff = std::max(diff, std::fabs(xs[i] - xb[i]));
      scale = std::max(scale, std::fabs(xs[i]));
    }
    const double res = MaxResidual(a, xb, b);
    std::printf(
        "  B=%d nb=%d seed %u%s round %d: |x_block - x_scalar| %.2e of %.2e, residual %.2e\n", B,
        nb, seed, indefinite ? " indefinite" : "", round, diff, scale, res);
    assert(diff <= 1e-10 * scale);
    assert(res <= 1e-10);
  }
}

void test_block_solutions_match_the_scalar_factor_and_solve_the_system() {
  for (unsigned seed = 1; seed <= 4; ++seed) {
    CheckAgainstScalar<2>(40, seed, false);
    CheckAgainstScalar<3>(45, seed, false);
  }
  CheckAgainstScalar<3>(1, 9, false);  // a single block
  std::printf("ok block LDL^T solves match the scalar LDL^T (B = 2, 3)\n");
}

void test_an_indefinite_but_nonsingular_matrix_is_factored_as_the_scalar_one_is() {
  CheckAgainstScalar<3>(30, 5, true);
  std::printf("ok indefinite pivot blocks are factored (no pivoting needed here)\n");
}

void test_a_singular_pivot_block_or_nan_is_refused() {
  Csc a = RandomBlockMatrix<3>(20, 7);
  BlockLdl<3> bl;
  bl.Analyze(a);
  Csc z = a;
  for (double& x : z.x) x = 0.0;  // every pivot block singular
  assert(!bl.Factor(z));
  Csc nan = a;
  nan.x[0] = std::nan("");
  assert(!bl.Factor(nan));
  assert(bl.Factor(a));  // and it recovers with good values on the same analysis
  std::printf("ok a singular or NaN pivot block is refused\n");
}

void test_a_size_that_is_not_a_multiple_of_the_block_is_refused() {
  Csc a = RandomBlockMatrix<2>(5, 3);  // n = 10
  BlockLdl<3> bl;
  bool threw = false;
  try {
    bl.Analyze(a);
  } catch (const std::invalid_argument& e) {
    threw = std::string(e.what()).find("not a multiple") != std::string::npos;
  }
  assert(threw);
  std::printf("ok a size that is not a multiple of the block size is refused\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_block_solutions_match_the_scalar_factor_and_solve_the_system();
  test_an_indefinite_but_nonsingular_matrix_is_factored_as_the_scalar_one_is();
  test_a_singular_pivot_block_or_nan_is_refused();
  test_a_size_that_is_not_a_multiple_of_the_block_is_refused();
  return 0;
}
