// Sphere scene reader: the TOML subset of toml.cpp mapped onto SphereScene, strictly checked.
#include "sphere/sphere_scene.hpp"

#include <cmath>
#include <stdexcept>

#include "scene_reader.hpp"
#include "toml.hpp"

namespace smatwin {
namespace sphere {
bool ParseOctant(const std::string& s, int out[3]) {
  if (s.size() < 4 || s[0] != 'S') return false;
  size_t k = 1;
  for (int a = 0; a < 3; ++a) {
    int sign = 1;
    if (k < s.size() && s[k] == '-') sign = -1, ++k;
    if (k >= s.size() || s[k] != '1') return false;
    out[a] = sign;
    ++k;
  }
  return k == s.size();
}

std::string OctantName(const int o[3]) {
  std::string s = "S";
  for (int a = 0; a < 3; ++a) s += o[a] < 0 ? "-1" : "1";
  return s;
}

bool IsSphereSceneFile(const std::string& path, const std::vector<std::string>& overrides) {
  TomlDoc doc = ReadSceneDoc(ReadSceneFile(path), path, overrides);
  auto it = doc.values.find("robot.kind");
  return it != doc.values.end() && it->second.kind == TomlValue::Kind::kString &&
         it->second.str == "sphere";
}

SphereScene ParseSphereScene(const std::string& text, const std::string& path,
                             const std::vector<std::string>& overrides) {
  TomlDoc doc = ReadSceneDoc(text, path, overrides);
  SceneReader r(doc,
                {"scene", "robot", "rings", "coils", "contact", "terrain", "drive", "options"});
  SphereScene sc;
  sc.path = path;
  r.String("scene.name", &sc.name);

  std::string s;
  if (!r.String("robot.kind", &s))
    throw std::runtime_error(path + ": robot.kind: missing (\"sphere\" for this reader)");
  if (s != "sphere") r.Fail("robot.kind", "expected \"sphere\", got \"" + s + "\"");
  if (r.String("robot.start_octant", &s) && !ParseOctant(s, sc.robot.octant))
    r.Fail("robot.start_octant",
           "expected an octant label like \"S111\" or \"S-1-11\", got \"" + s + "\"");
  r.Quantity("robot.start_yaw", "angle", &sc.robot.yaw, -7.0, 7.0);
  r.Quantity("robot.x", "length", &sc.robot.x, -10.0, 10.0);
  r.Quantity("robot.y", "length", &sc.robot.y, -10.0, 10.0);
  r.Quantity("robot.lift", "length", &sc.robot.lift, -0.005, 1.0);

  RingsDef& rg = sc.rings;
  r.Integer("rings.particles", &rg.particles, 16, 128);
  if (rg.particles % 8 != 0)
    r.Fail("rings.particles", "must be a multiple of 8 (axial and 45-degree points are particles)");
  r.Quantity("rings.radius", "length", &rg.radius, 5e-3, 1.0);
  r.Quantity("rings.mass", "mass", &rg.mass, 1e-6, 1.0);
  r.Quantity("rings.thickness", "length", &rg.thickness, 1e-6, 5e-3);
  r.Quantity("rings.density", "density", &rg.density, 100.0, 3e4);
  r.Quantity("rings.young", "pressure", &rg.young, 1e6, 1e13);
  r.Quantity("rings.shear", "pressure", &rg.shear, 1e5, 1e13);
  if (const TomlValue* ks =
          doc.has("rings.k_stretch") ? &doc.values.at("rings.k_stretch") : nullptr;
      ks && ks->kind == TomlValue::Kind::kString && ks->str == "auto") {
    r.Get("rings.k_stretch");
    rg.k_stretch = -1.0;
  } else {
    r.Quantity("rings.k_stretch", "stiffness", &rg.k_stretch, 1.0, 1e9);
  }
  r.Quantity("rings.b_stretch", "damping", &rg.b_stretch, 0.0, 1e4);
  r.Quantity("rings.b_bend", "bend_damping", &rg.b_bend, 0.0, 10.0);
  r.Number("rings.out_of_plane", &rg.out_of_plane, 0.0, 100.0);
  r.Number("rings.normal_axis", &rg.normal_axis, 0.0, 10.0);
  // The strip must be wider than thick (the width follows from the mass).
  const double width = rg.mass / 3.0 / (rg.density * 2.0 * M_PI * rg.radius * rg.thickness);
  if (width < rg.thickness)
    r.Fail(doc.has("rings.thickness") ? "rings.thickness" : "rings.mass",
           "the strip would be " + std::to_string(width * 1e3) + " mm wide, narrower than thick");

  CoilDef& co = sc.coils;
  // BMX200 (docs/model-sphere.md; the planar steel ring's scaling, docs/model-steel.md): eq. 5
  // rates and force of the paper; passive constants x (0.2/0.1)^2 x 20/45 from the BMX100's,
  // the slider limit with the force (x4); masses from the 0.086 g of wire of a 45 mm coil.
  co.d_on = co.d_off = 0.600;
  co.f_max = 0.600;
  const double scale = 4.0 * 20.0 / 45.0;
  co.k *= scale;
  co.b *= scale;
  co.c *= scale;
  co.k_memory *= scale;
  co.slider_limit *= 4.0;
  co.inner_mass = 0.086e-3 / 3.0;  // 2/3 of the wire on the 2 inner particles
  co.centre_mass = 0.628e-3;       // hub 0.1 g + 18 crimps + 18 coil ends
  ReadCoilLaw(r, &co);             // the law and its keys are the planar ring's (scene_parse.cpp)
  r.Quantity("coils.end_mass", "mass", &sc.end_mass, 0.0, 1.0);
  r.Bool("coils.slack", &sc.coil_slack);

  // Self-contact (sphere_selfcontact.hpp): ring points against the hub and each other.
  SelfContactDef& ct = sc.contact;
  r.Bool("contact.hub", &ct.hub);
  r.Quantity("contact.hub_radius", "length", &ct.hub_radius, 0.0, 0.5 * sc.rings.radius);
  r.Bool("contact.rings", &ct.rings);
  r.Quantity("contact.ring_gap", "length", &ct.ring_gap, 0.0, 8e-3);
  r.Quantity("contact.k", "stiffness", &ct.k, 1.0, 1e8);
  r.Quantity("contact.b", "damping", &ct.b, 0.0, 1e5);
  r.Quantity("contact.smooth", "length", &ct.smooth, 0.0, 1e-3);

  TerrainDef& te = sc.terrain;
  if (r.String("terrain.kind", &s)) {
    if (s == "flat")
      te.kind = TerrainKind::kFlat;
    else if (s == "slope")
      te.kind = TerrainKind::kSlope;
    else
      r.Fail("terrain.kind",
             "expected flat or slope (the sphere's ground is a plane), got \"" + s + "\"");
  }
  r.Quantity("terrain.slope", "angle", &te.slope, -1.2, 1.2);
  ReadGroundContact(r, &te);  // the planar ground's keys (scene_parse.cpp)
  if (te.kind == TerrainKind::kSlope && !doc.has("terrain.slope"))
    r.Fail("terrain.kind", "slope terrain needs terrain.slope");
  if (te.kind == TerrainKind::kFlat && doc.has("terrain.slope") && te.slope != 0.0)
    r.Fail("terrain.slope", "a slope needs terrain.kind = \"slope\"");

  DriveDef& dr = sc.drive;
  ReadDrive(r, path, &dr);

  OptionsDef& op = sc.options;
  if (r.String("options.integrator", &s)) {
    if (s == "bdf2") {
      sc.bdf2 = true;  // the same Newton as implicit Euler on BDF2's base state and step
    } else {
      if (!ParseIntegrator(s, &op.integrator))
        r.Fail("options.integrator", "expected \"implicit_euler\" or \"bdf2\", got \"" + s + "\"");
      if (op.integrator != Integrator::kImplicitEuler)
        r.Fail("options.integrator",
               "the sphere integrates implicit_euler or bdf2 only: the steel rings' stretch (E A / "
               "l, about 1e7 N/m) needs dt below 1e-6 s explicitly (docs/model-sphere.md)");
    }
  }
  r.Quantity("options.dt", "time", &op.dt, 1e-7, 0.1);
  r.Quantity("options.newton_tol", "length", &op.newton_tol, 1e-15, 1e-3);
  r.Integer("options.newton_max_iter", &op.newton_max_iter, 1, 100);
  r.Integer("options.newton_split", &op.newton_split, 0, 7);
  r.Integer("options.newton_linesearch", &op.newton_linesearch, 0, 30);
  r.Integer("options.newton_freeze", &op.newton_freeze, 1, 100);
  r.Bool("options.exact_hessian", &op.exact_hessian);
  r.Integer("options.jacobian_reuse", &sc.jacobian_reuse, 0, 10000);
  r.Bool("options.refactor_on_branch", &sc.refactor_on_branch);
  r.Quantity("options.step_tol", "length", &sc.step_tol, 0.0, 1e-2);
  r.Quantity("options.dt_min", "time", &sc.dt_min, 1e-8, 0.1);
  r.Bool("options.step_abort", &sc.step_abort);
  r.Bool("options.krylov", &sc.krylov);
  r.Number("options.krylov_tol", &sc.krylov_tol, 1e-12, 0.5);
  r.Integer("options.krylov_refactor", &sc.krylov_refactor, 0, 11);
  if (sc.step_tol > 0.0 && sc.dt_min > op.dt)
    r.Fail("options.dt_min", "the shortest adaptive step is longer than options.dt (" +
                                 std::to_string(op.dt) + " s), the longest");
  if (r.String("options.fidelity", &s)) {
    if (!ParseFidelity(s, &op.fidelity) || op.fidelity == Fidelity::kLumped)
      r.Fail("options.fidelity",
             "expected \"full\" or \"pwm_average\" (lumped coils are not built for the sphere), "
             "got \"" +
                 s + "\"");
  }
  ReadRunOptions(r, &op);
  r.CheckAllUsed();
  return sc;
}

SphereScene LoadSphereScene(const std::string& path, const std::vector<std::string>& overrides) {
  return ParseSphereScene(ReadSceneFile(path), path, overrides);
}

}  // namespace sphere
}  // namespace smatwin
