// Scene reader: maps the TOML subset onto SceneDef, checking units, ranges and unknown keys.
#include <cmath>
#include <stdexcept>

#include "scene.hpp"
#include "scene_reader.hpp"
#include "toml.hpp"

namespace smatwin {
const char* IntegratorName(Integrator i) {
  switch (i) {
    case Integrator::kSymplecticEuler:
      return "symplectic_euler";
    case Integrator::kRk4:
      return "rk4";
    case Integrator::kImplicitEuler:
      return "implicit_euler";
  }
  return "?";
}
const char* FidelityName(Fidelity f) {
  switch (f) {
    case Fidelity::kFull:
      return "full";
    case Fidelity::kPwmAverage:
      return "pwm_average";
    case Fidelity::kLumped:
      return "lumped";
  }
  return "?";
}
bool ParseIntegrator(const std::string& s, Integrator* out) {
  for (Integrator i : {Integrator::kSymplecticEuler, Integrator::kRk4, Integrator::kImplicitEuler})
    if (s == IntegratorName(i)) return *out = i, true;
  return false;
}
bool ParseFidelity(const std::string& s, Fidelity* out) {
  for (Fidelity f : {Fidelity::kFull, Fidelity::kPwmAverage, Fidelity::kLumped})
    if (s == FidelityName(f)) return *out = f, true;
  return false;
}

const char* StretchName(StretchMode s) {
  return s == StretchMode::kConstraint ? "constraint" : "spring";
}
bool ParseStretch(const std::string& s, StretchMode* out) {
  for (StretchMode m : {StretchMode::kSpring, StretchMode::kConstraint})
    if (s == StretchName(m)) return *out = m, true;
  return false;
}

void ReadCoilLaw(SceneReader& r, CoilDef* def) {
  CoilDef& co = *def;
  r.Integer("coils.segments", &co.segments, 1, 8);
  r.Quantity("coils.inner_mass", "mass", &co.inner_mass, 1e-7, 1.0);
  r.Quantity("coils.centre_mass", "mass", &co.centre_mass, 1e-7, 1.0);
  r.Quantity("coils.k", "stiffness", &co.k, 1e-6, 1e7);
  r.Quantity("coils.b", "damping", &co.b, 0.0, 1e4);
  r.Quantity("coils.c", "damping", &co.c, 1e-6, 1e6);
  r.Quantity("coils.k_memory", "stiffness", &co.k_memory, 0.0, 1e7);
  r.Quantity("coils.slider_limit", "force", &co.slider_limit, 0.0, 1e6);
  r.Number("coils.max_contraction", &co.max_contraction, 0.0, 0.95);
  r.Bool("coils.contraction_stop", &co.contraction_stop);
  r.Bool("coils.extension_stop", &co.extension_stop);
  std::string cs;
  if (r.String("coils.cold", &cs)) {
    if (cs == "free")
      co.cold = ColdMode::kFree;
    else if (cs == "hold")
      co.cold = ColdMode::kHold;
    else if (cs == "recover")
      co.cold = ColdMode::kRecover;
    else
      r.Fail("coils.cold", "expected \"recover\", \"free\" or \"hold\", got \"" + cs + "\"");
  }
  if (r.String("coils.active", &cs)) {
    if (cs == "parallel")
      co.active = ActiveForce::kParallel;
    else if (cs == "dashpot")
      co.active = ActiveForce::kDashpot;
    else
      r.Fail("coils.active", "expected \"parallel\" or \"dashpot\", got \"" + cs + "\"");
  }
  r.Quantity("coils.d_on", "force_rate", &co.d_on, 0.0, 1e3);
  r.Quantity("coils.d_off", "force_rate", &co.d_off, 0.0, 1e3);
  r.Quantity("coils.f_max", "force", &co.f_max, 0.0, 1e3);
}

void ReadGroundContact(SceneReader& r, TerrainDef* def) {
  TerrainDef& te = *def;
  r.Quantity("terrain.k", "stiffness", &te.k, 1.0, 1e8);
  r.Quantity("terrain.b", "damping", &te.b, 0.0, 1e5);
  r.Number("terrain.mu_static", &te.mu_static, 0.0, 10.0);
  r.Number("terrain.mu_kinetic", &te.mu_kinetic, 0.0, 10.0);
  r.Quantity("terrain.k_tangent", "stiffness", &te.k_tangent, 1.0, 1e8);
  r.Quantity("terrain.b_tangent", "damping", &te.b_tangent, 0.0, 1e5);
  r.Quantity("terrain.smooth", "length", &te.smooth, 0.0, 1e-2);
  if (te.mu_kinetic > te.mu_static)
    r.Fail("terrain.mu_kinetic", "must not exceed terrain.mu_static");
}

void ReadDrive(SceneReader& r, const std::string& path, DriveDef* def) {
  DriveDef& dr = *def;
  if (!r.String("drive.table", &dr.table))
    throw std::runtime_error(path + ": drive.table: missing (a compiled v1 table, .bin)");
  if (!r.String("drive.pattern", &dr.pattern))
    throw std::runtime_error(path + ": drive.pattern: missing (a pattern name in the table)");
  r.Quantity("drive.settle", "time", &dr.settle, 0.0, 100.0);
  r.Quantity("drive.duration", "time", &dr.duration, 1e-3, 1e5);
}

void ReadRunOptions(SceneReader& r, OptionsDef* def) {
  OptionsDef& op = *def;
  r.Quantity("options.gravity", "accel", &op.gravity, 0.0, 100.0);
  r.Bool("options.friction", &op.friction);
  r.Bool("options.guard", &op.guard);
  r.Quantity("options.max_penetration", "length", &op.max_penetration, 1e-6, 1.0);
  r.Quantity("options.max_speed", "velocity", &op.max_speed, 1e-3, 1e4);
  r.Quantity("options.traj_interval", "time", &op.traj_interval, 1e-6, 100.0);
  r.Quantity("options.settle_drag", "rate", &op.settle_drag, 0.0, 1e4);
}

SceneDef ParseScene(const std::string& text, const std::string& path,
                    const std::vector<std::string>& overrides) {
  TomlDoc doc = ReadSceneDoc(text, path, overrides);
  SceneReader r(doc, {"scene", "shell", "coils", "terrain", "drive", "options", "init"});
  SceneDef sc;
  sc.path = path;
  r.String("scene.name", &sc.name);

  ShellDef& sh = sc.shell;
  r.Integer("shell.particles", &sh.particles, 8, 256);
  if (sh.particles % 8 != 0) r.Fail("shell.particles", "must be a multiple of 8 (coil pitch)");
  r.Quantity("shell.radius", "length", &sh.radius, 1e-3, 1.0);
  r.Quantity("shell.mass", "mass", &sh.mass, 1e-6, 1.0);
  r.Quantity("shell.k_stretch", "stiffness", &sh.k_stretch, 0.0, 1e10);  // steel: EA/l ~ 2e7
  r.Quantity("shell.b_stretch", "damping", &sh.b_stretch, 0.0, 1e4);
  r.Quantity("shell.k_bend", "bend", &sh.k_bend, 0.0, 10.0);
  r.Quantity("shell.b_bend", "bend_damping", &sh.b_bend, 0.0, 10.0);

  CoilDef& co = sc.coils;
  ReadCoilLaw(r, &co);
  if (r.String("coils.labels", &co.labels)) {
    if (co.labels.size() != 8) r.Fail("coils.labels", "expected 8 labels, e.g. \"ABCDEFGH\"");
  }
  if (r.String("coils.chord", &co.chord) && co.chord != "auto" && co.chord != "on" &&
      co.chord != "off")
    r.Fail("coils.chord", "expected \"auto\", \"on\" or \"off\"");

  TerrainDef& te = sc.terrain;
  std::string kind;
  if (r.String("terrain.kind", &kind)) {
    if (kind == "flat")
      te.kind = TerrainKind::kFlat;
    else if (kind == "slope")
      te.kind = TerrainKind::kSlope;
    else if (kind == "step")
      te.kind = TerrainKind::kStep;
    else if (kind == "rough")
      te.kind = TerrainKind::kRough;
    else
      r.Fail("terrain.kind", "expected flat, slope, step or rough, got \"" + kind + "\"");
  }
  r.Quantity("terrain.slope", "angle", &te.slope, -1.2, 1.2);
  r.Quantity("terrain.step_x", "length", &te.step_x, -10.0, 10.0);
  r.Quantity("terrain.step_height", "length", &te.step_height, -1.0, 1.0);
  r.Quantity("terrain.step_width", "length", &te.step_width, 1e-5, 1.0);
  r.QuantityArray("terrain.profile", "length", &te.profile);
  r.Quantity("terrain.profile_x0", "length", &te.profile_x0, -10.0, 10.0);
  r.Quantity("terrain.profile_dx", "length", &te.profile_dx, 1e-4, 1.0);
  ReadGroundContact(r, &te);
  if (te.kind == TerrainKind::kSlope && !doc.has("terrain.slope"))
    r.Fail("terrain.kind", "slope terrain needs terrain.slope");
  if (te.kind == TerrainKind::kRough && te.profile.size() < 2)
    r.Fail("terrain.kind", "rough terrain needs terrain.profile with at least 2 heights");

  DriveDef& dr = sc.drive;
  ReadDrive(r, path, &dr);

  OptionsDef& op = sc.options;
  std::string s;
  if (r.String("options.integrator", &s) && !ParseIntegrator(s, &op.integrator))
    r.Fail("options.integrator",
           "expected \"symplectic_euler\", \"rk4\" or \"implicit_euler\", got \"" + s + "\"");
  r.Quantity("options.dt", "time", &op.dt, 1e-8, 1.0);
  r.Quantity("options.newton_tol", "length", &op.newton_tol, 1e-15, 1.0);
  r.Integer("options.newton_max_iter", &op.newton_max_iter, 1, 100);
  r.Integer("options.newton_refactor", &op.newton_refactor, 0, 100);
  r.Integer("options.newton_split", &op.newton_split, 0, 7);
  r.Bool("options.exact_hessian", &op.exact_hessian);
  r.Integer("options.newton_freeze", &op.newton_freeze, 1, 100);
  r.Integer("options.newton_linesearch", &op.newton_linesearch, 0, 30);
  if (r.String("options.fidelity", &s) && !ParseFidelity(s, &op.fidelity))
    r.Fail("options.fidelity",
           "expected \"full\", \"pwm_average\" or \"lumped\", got \"" + s + "\"");
  ReadRunOptions(r, &op);
  if (r.String("options.stretch", &s) && !ParseStretch(s, &op.stretch))
    r.Fail("options.stretch", "expected \"spring\" or \"constraint\", got \"" + s + "\"");
  r.Quantity("options.constraint_tol", "length", &op.constraint_tol, 1e-15, 1e-3);
  r.Integer("options.constraint_max_iter", &op.constraint_max_iter, 1, 100);
  r.Quantity("options.constraint_correction", "length", &op.constraint_correction, 0.0, 1e-2);

  r.Quantity("init.x", "length", &sc.init.x, -10.0, 10.0);
  r.Quantity("init.angle", "angle", &sc.init.angle, -7.0, 7.0);
  r.Quantity("init.lift", "length", &sc.init.lift, -0.5 * sc.shell.radius, 1.0);

  r.CheckAllUsed();
  return sc;
}

SceneDef LoadScene(const std::string& path) { return LoadScene(path, {}); }

SceneDef LoadScene(const std::string& path, const std::vector<std::string>& overrides) {
  return ParseScene(ReadSceneFile(path), path, overrides);
}

}  // namespace smatwin
