// Sphere Newton-Krylov (options.krylov): the same steps as the direct Newton to the Newton
// tolerance, in fewer Newton iterations and factorisations (the bench's 24 s transition at
// BDF2 10 ms: about 4x fewer factorisations, 2x fewer iterations; docs/validation-sphere.md).
#include <cassert>
#include <cmath>
#include <cstdio>

#include "sphere_test.hpp"

using namespace smatwin;
using namespace smatwin::sphere;

namespace {

using sphere_test::Outcome;

// Coils C4 and C5 (squash along z) pull for 0.3 s from rest on the ground, then let go for 0.2 s.
Outcome Squash(const std::vector<std::string>& extra) {
  return sphere_test::Squash({"drive.settle = \"0.1 s\"", "drive.duration = \"0.5 s\"",
                              "options.integrator = \"bdf2\"", "options.dt = \"10 ms\""},
                             extra, 0.3, 0.2);
}

void test_krylov_steps_match_the_direct_newton() {
  // Without friction (its stick/slip amplifies any difference, docs/validation-sphere.md) and
  // with a tight Newton tolerance both solve each step's equations to 1 nm (50 steps).
  const std::vector<std::string> tight = {"options.friction = false",
                                          "options.newton_tol = \"1e-9 m\"",
                                          "options.newton_max_iter = 30"};
  std::vector<std::string> k = tight;
  k.push_back("options.krylov = true");
  k.push_back("options.krylov_tol = 1e-6");
  const Outcome d = Squash(tight), g = Squash(k);
  const double diff = (d.com - g.com).norm();
  std::printf(
      "  direct: %ld Newton iterations, %ld factorisations; Krylov: %ld, %ld (%ld GMRES); "
      "COM difference %.3g nm\n",
      d.r.newton_iters, d.r.factorizations, g.r.newton_iters, g.r.factorizations, g.r.krylov_iters,
      1e9 * diff);
  assert(g.r.krylov_iters > 0 && d.r.krylov_iters == 0);
  assert(diff < 200e-9);  // 50 steps of 1 nm each, with room for the build's rounding
  std::printf("ok Krylov steps match the direct Newton's\n");
}

void test_krylov_needs_fewer_factorisations_and_newton_iterations() {
  const Outcome d = Squash({}), g = Squash({"options.krylov = true"});
  std::printf(
      "  direct: %ld factorisations, %ld Newton iterations; Krylov: %ld, %ld "
      "(%ld GMRES iterations); COM %.2f / %.2f mm apart\n",
      d.r.factorizations, d.r.newton_iters, g.r.factorizations, g.r.newton_iters, g.r.krylov_iters,
      1e3 * (d.com - g.com).norm(), 1e3 * d.com.norm());
  assert(g.r.factorizations < d.r.factorizations);
  assert(g.r.newton_iters < d.r.newton_iters);
  assert(g.r.newton_fail == 0);
  std::printf("ok Krylov needs fewer factorisations and Newton iterations\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_krylov_steps_match_the_direct_newton();
  test_krylov_needs_fewer_factorisations_and_newton_iterations();
  return 0;
}
