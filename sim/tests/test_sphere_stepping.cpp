// Sphere step-length control (options.step_tol): its error falls with the tolerance, it takes
// the longest steps at rest and short ones across a landing, a redone step leaves no trace, and
// giving up early on a step (options.step_abort) saves work without losing accuracy.
// Friction is off in these scenes: with stick/slip the end state scatters with the step length
// by more than the errors compared here, fixed or adaptive (docs/validation-sphere.md).
#include <cassert>
#include <cmath>
#include <cstdio>

#include "sphere_test.hpp"

using namespace smatwin;
using namespace smatwin::sphere;

namespace {

using sphere_test::Outcome;

// Dropped from 10 mm, every coil off, no friction: the COM 80 ms after release, mid-bounce.
Outcome Bounce(const std::vector<std::string>& extra) {
  return sphere_test::Squash(
      {"robot.lift = \"10 mm\"", "drive.settle = \"0 s\"", "options.friction = false",
       "options.integrator = \"bdf2\"", "drive.duration = \"0.08 s\""},
      extra, 0.0, 0.08);
}

// The bounce at 0.125 ms, the fixed-step reference (0.3 um from 0.0625 ms): run once, shared.
const Outcome& BounceReference() {
  static const Outcome ref = Bounce({"options.dt = \"0.125 ms\""});
  return ref;
}

void test_the_error_falls_with_the_tolerance_and_beats_fixed_steps() {
  // Fixed steps converge here (a bounce is smooth enough).
  const Outcome& ref = BounceReference();
  const Outcome fixed = Bounce({"options.dt = \"1 ms\""});
  const double fixed_err = (fixed.com - ref.com).norm();
  std::printf("  fixed 1 ms     : COM error %.3g um, %ld steps\n", 1e6 * fixed_err, fixed.r.steps);
  double prev = 1e9;
  long prev_steps = 0;
  for (const char* tol : {"1 mm", "100 um", "10 um"}) {
    const Outcome o =
        Bounce({"options.dt = \"20 ms\"", std::string("options.step_tol = \"") + tol + "\""});
    const double err = (o.com - ref.com).norm();
    std::printf("  step_tol %-6s: COM error %.3g um, %ld steps (%ld redone), dt %.3g..%.3g ms\n",
                tol, 1e6 * err, o.r.steps, o.r.step_rejects, 1e3 * o.r.dt_smallest,
                1e3 * o.r.dt_largest);
    assert(err < prev && o.r.steps > prev_steps);
    prev = err, prev_steps = o.r.steps;
  }
  // Short steps only across the impact: more accurate than 1 ms throughout, in fewer steps.
  const Outcome a = Bounce({"options.dt = \"20 ms\"", "options.step_tol = \"30 um\""});
  std::printf("  step_tol 30 um : COM error %.3g um, %ld steps\n", 1e6 * (a.com - ref.com).norm(),
              a.r.steps);
  assert((a.com - ref.com).norm() < fixed_err && a.r.steps < fixed.r.steps);
  std::printf("ok the adaptive error falls with options.step_tol and beats fixed steps\n");
}

void test_steps_are_long_at_rest_and_short_across_the_landing() {
  // The landing needs steps well below dt: some are refused and redone shorter.
  const Outcome o = Bounce({"options.dt = \"20 ms\"", "options.step_tol = \"30 um\""});
  assert(o.r.step_rejects > 0);
  assert(o.r.dt_smallest < 2e-3);
  // Resting on the ground with every coil off: the steps grow to dt and stay there.
  SphereSimulator sim = sphere_test::Sim(sphere_test::Scene(
      {"drive.settle = \"0.5 s\"", "options.dt = \"20 ms\"", "options.step_tol = \"30 um\""}));
  sim.Begin(false);
  const long before = sim.partial().steps;
  sim.Advance(2.0, sphere_test::AllOff(), true);
  const long at_rest = sim.partial().steps - before;
  std::printf("  2 s at rest: %ld steps of at most 20 ms\n", at_rest);
  assert(at_rest <= 2.0 / 20e-3 + 2);
  const SphereResult r = sim.Finish();
  assert(r.valid && std::fabs(r.dt_largest - 20e-3) < 1e-9);
  std::printf("ok steps are long at rest and short across the landing\n");
}

void test_a_redone_step_restores_the_state() {
  // A tolerance no step meets above dt_min: a step is tried at dt, refused, and redone down to
  // dt_min, where it is kept and counted. The result equals a fixed run at dt_min.
  // (0.1 s of the drop's landing and squash, 0.05 s released: 300 steps of 0.5 ms, where no
  // Newton fails: fixed steps halve such a step, adaptive ones at dt_min keep it.)
  const std::vector<std::string> base = {"robot.lift = \"10 mm\"", "drive.settle = \"0 s\"",
                                         "options.friction = false", "drive.duration = \"0.15 s\"",
                                         "options.integrator = \"bdf2\""};
  const Outcome fixed = sphere_test::Squash(base, {"options.dt = \"0.5 ms\""}, 0.1, 0.05);
  const Outcome adapt = sphere_test::Squash(
      base,
      {"options.dt = \"2 ms\"", "options.dt_min = \"0.5 ms\"", "options.step_tol = \"1e-12 m\""},
      0.1, 0.05);
  std::printf(
      "  fixed 0.5 ms: %ld steps; adaptive from 2 ms: %ld steps, %ld redone; "
      "COM difference %.3g nm\n",
      fixed.r.steps, adapt.r.steps, adapt.r.step_rejects, 1e9 * (fixed.com - adapt.com).norm());
  assert(adapt.r.step_rejects > 0 && adapt.r.steps == fixed.r.steps);
  // Only rounding separates them (the adaptive steps' times are sums, the fixed ones products;
  // the landing amplifies it to about 10 nm): the refused 2 ms step alone moves the body by tens
  // of micrometres, so a state not restored would be that far off.
  assert((fixed.com - adapt.com).norm() < 1e-6);
  bool warned = false;
  for (const auto& w : adapt.r.warnings)
    warned = warned || w.find("step_tol not met") == 0 || w.find("options.step_tol not met") == 0;
  assert(warned);
  std::printf("ok a redone step leaves no trace in the state\n");
}

void test_giving_up_early_on_a_step_saves_newton_iterations_and_keeps_the_error() {
  // The bounce at 100 um, Newton solving every step to the end or giving up on one whose iterate
  // is already too far from the prediction (options.step_abort). After the first early refusal
  // the runs part (the controller sizes the retry from the iterate's distance, not the converged
  // one's), so they are compared by their error against the fine reference and by their work.
  const Outcome& ref = BounceReference();
  const std::vector<std::string> adapt = {"options.dt = \"20 ms\"",
                                          "options.step_tol = \"100 um\""};
  std::vector<std::string> full = adapt;
  full.push_back("options.step_abort = false");
  const Outcome on = Bounce(adapt), off = Bounce(full);
  const double e_on = (on.com - ref.com).norm(), e_off = (off.com - ref.com).norm();
  std::printf(
      "  solved to the end: %ld Newton iterations, %ld steps redone, COM error %.3g um\n"
      "  giving up early  : %ld Newton iterations, %ld steps redone (%ld early), COM error "
      "%.3g um\n",
      off.r.newton_iters, off.r.step_rejects, 1e6 * e_off, on.r.newton_iters, on.r.step_rejects,
      on.r.step_aborts, 1e6 * e_on);
  assert(off.r.step_aborts == 0 && on.r.step_aborts > 0);
  assert(on.r.newton_iters < off.r.newton_iters);
  // Giving up too eagerly (steps the error test would keep) would cost iterations in the
  // shorter retries, caught above; giving up on steps that then converge far off would show
  // here. The bound is step_tol-sized, not a ratio: the errors are tens of um either way.
  assert(e_on < e_off + 20e-6);
  std::printf("ok giving up early on a step saves Newton iterations and keeps the error\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_the_error_falls_with_the_tolerance_and_beats_fixed_steps();
  test_steps_are_long_at_rest_and_short_across_the_landing();
  test_a_redone_step_restores_the_state();
  test_giving_up_early_on_a_step_saves_newton_iterations_and_keeps_the_error();
  return 0;
}
