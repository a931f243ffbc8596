// Sphere commands of the smatwin CLI: run (JSON, trajectory), ensemble, check.
#include "sphere/sphere_cli.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "json_out.hpp"
#include "npy.hpp"

namespace smatwin {
namespace sphere {
namespace {

std::string PoseJson(const Pose& p) {
  std::ostringstream o;
  o << "{\"octant\": " << JsonStr(OctantName(p.octant))
    << ", \"three_point\": " << (p.three_point ? "true" : "false") << ", \"quaternion_wxyz\": ["
    << JsonNum(p.q.w()) << ", " << JsonNum(p.q.x()) << ", " << JsonNum(p.q.y()) << ", "
    << JsonNum(p.q.z()) << "], \"down_body\": " << JsonArr(p.down_body.data(), 3)
    << ", \"contacts\": [";
  for (size_t i = 0; i < p.contacts.size(); ++i) o << (i ? ", " : "") << JsonStr(p.contacts[i]);
  o << "], \"contact_particles\": " << p.contact_particles << "}";
  return o.str();
}

double Quantity(const std::string& flag, const std::string& v, const std::string& dim) {
  bool ok = false;
  double x = ParseQuantity(v, dim, &ok);
  if (!ok) throw std::runtime_error(flag + ": expected a quantity, got \"" + v + "\"");
  return x;
}

}  // namespace

std::string SphereResultJson(const SphereScene& sc, const std::string& table,
                             const SphereResult& r) {
  std::ostringstream o;
  auto metric = [&](double x) { return r.valid ? JsonNum(x) : std::string("null"); };
  char crc[16];
  std::snprintf(crc, sizeof crc, "0x%08X", r.table_crc);
  o << "{\"scene\": " << JsonStr(sc.name.empty() ? sc.path : sc.name) << ", \"robot\": \"sphere\""
    << ", \"table\": " << JsonStr(table) << ", \"pattern\": " << JsonStr(sc.drive.pattern)
    << ", \"table_crc\": \"" << crc << "\", \"integrator\": \""
    << (sc.bdf2 ? "bdf2" : IntegratorName(sc.options.integrator))
    << "\", \"dt_s\": " << JsonNum(sc.options.dt) << ", \"fidelity\": \""
    << FidelityName(sc.options.fidelity) << "\"";
  o << ", \"valid\": " << (r.valid ? "true" : "false")
    << ", \"distance_mm\": " << metric(r.distance_mm)
    << ", \"horizontal_mm\": " << metric(r.horizontal_mm)
    << ", \"displacement_mm\": " << (r.valid ? JsonArr(r.disp_mm, 3) : "null")
    << ", \"climb_mm\": " << metric(r.climb_mm) << ", \"rise_mm\": " << metric(r.rise_mm)
    << ", \"jump_height_mm\": " << metric(r.jump_height_mm)
    << ", \"clearance_mm\": " << metric(r.clearance_mm);
  o << ", \"octant_start\": " << JsonStr(OctantName(r.start.octant))
    << ", \"octant_end\": " << JsonStr(OctantName(r.end.octant))
    << ", \"three_point_start\": " << (r.start.three_point ? "true" : "false")
    << ", \"three_point_end\": " << (r.end.three_point ? "true" : "false")
    << ", \"rotation_deg\": " << metric(r.rotation_deg) << ", \"pose_start\": " << PoseJson(r.start)
    << ", \"pose_end\": " << PoseJson(r.end);
  o << ", \"sim_s\": " << JsonNum(r.sim_s) << ", \"wall_s\": " << JsonNum(r.wall_s)
    << ", \"cpu_s\": " << JsonNum(r.cpu_s) << ", \"steps\": " << r.steps
    << ", \"newton_iters\": " << r.newton_iters << ", \"force_evals\": " << r.force_evals
    << ", \"factorizations\": " << r.factorizations << ", \"step_splits\": " << r.step_splits
    << ", \"step_rejects\": " << r.step_rejects << ", \"step_aborts\": " << r.step_aborts
    << ", \"krylov_iters\": " << r.krylov_iters << ", \"dt_smallest_s\": " << JsonNum(r.dt_smallest)
    << ", \"dt_largest_s\": " << JsonNum(r.dt_largest) << ", \"particles\": " << r.particles
    << ", \"coils\": " << r.coils << ", \"max_penetration_mm\": " << JsonNum(r.max_penetration_mm)
    << ", \"min_hub_distance_mm\": " << JsonNum(r.min_hub_distance_mm) << ", \"min_ring_gap_mm\": "
    << (r.min_ring_gap_mm < 1e8 ? JsonNum(r.min_ring_gap_mm) : std::string("null"))
    << ", \"max_coil_force_mN\": " << JsonNum(r.max_coil_force_mN)
    << ", \"com_start_mm\": " << JsonArr(r.com_start, 3, 1e3)
    << ", \"com_end_mm\": " << JsonArr(r.com_end, 3, 1e3)
    << ", \"coil_length_mm\": " << JsonArr(r.coil_len_end, 1e3)
    << ", \"coil_natural_mm\": " << JsonArr(r.coil_len_natural, 1e3);
  std::vector<double> tot;
  for (size_t i = 0; i < r.energy_t.size(); ++i)
    tot.push_back(r.energy_kinetic[i] + r.energy_gravity[i] + r.energy_elastic[i]);
  o << ", \"energy\": {\"t_s\": " << JsonArr(r.energy_t)
    << ", \"kinetic_mJ\": " << JsonArr(r.energy_kinetic, 1e3)
    << ", \"gravity_mJ\": " << JsonArr(r.energy_gravity, 1e3)
    << ", \"elastic_mJ\": " << JsonArr(r.energy_elastic, 1e3)
    << ", \"total_mJ\": " << JsonArr(tot, 1e3) << "}";
  o << ", \"warnings\": [";
  for (size_t i = 0; i < r.warnings.size(); ++i) o << (i ? ", " : "") << JsonStr(r.warnings[i]);
  o << "]}";
  return o.str();
}

RunResult ToPlanarResult(const SphereResult& s) {
  RunResult r;
  r.valid = s.valid;
  r.warnings = s.warnings;
  r.distance_mm = s.distance_mm;
  r.climb_mm = s.climb_mm;
  r.rise_mm = s.rise_mm;
  r.jump_height_mm = s.jump_height_mm;
  r.clearance_mm = s.clearance_mm;
  r.sim_s = s.sim_s;
  r.wall_s = s.wall_s;
  r.steps = s.steps;
  r.newton_iters = s.newton_iters;
  r.factorizations = s.factorizations;
  r.force_evals = s.force_evals;
  r.step_splits = s.step_splits;
  r.particles = s.particles;
  r.coils = s.coils;
  r.segments = s.segments;
  r.max_penetration_mm = s.max_penetration_mm;
  r.max_coil_force_mN = s.max_coil_force_mN;
  r.com_start[0] = s.com_start[0], r.com_start[1] = s.com_start[2];
  r.com_end[0] = s.com_end[0], r.com_end[1] = s.com_end[2];
  r.table_crc = s.table_crc;
  return r;
}

int SphereMain(const CliArgs& a) {
  SphereScene sc = LoadSphereScene(a.scene, a.sets);
  if (!a.table.empty()) sc.drive.table = a.table;
  if (a.cmd == "check") {
    SphereSimulator sim(sc, a.tables);
    const SphereModel& m = sim.model();
    double mt = 0;
    for (double x : m.pmass) mt += x;
    BlockLdl<3> ldl;
    ldl.Analyze(m.jac);
    std::string wiring;
    for (const SphereCoil& c : m.coils)
      wiring += (wiring.empty() ? "" : ", ") + JsonStr(c.name) + ": " + std::to_string(c.channel);
    std::printf(
        "{\"scene\": %s, \"robot\": \"sphere\", \"table\": %s, \"particles\": %d, "
        "\"shell_particles\": %d, \"segments\": %zu, \"coils\": %zu, \"mass_g\": %s, "
        "\"strip_width_mm\": %s, \"strip_thickness_mm\": %s, \"k_stretch_N_per_m\": %s, "
        "\"k_in_N_m_per_rad\": %s, \"k_out_N_m_per_rad\": %s, \"EI_in_N_m2\": %s, "
        "\"EI_out_N_m2\": %s, \"GJ_N_m2\": %s, \"nnz_jacobian\": %zu, \"nnz_factor\": %d, "
        "\"channel_of_coil\": {%s}}\n",
        JsonStr(a.scene).c_str(), JsonStr(sim.table_path()).c_str(), m.n, m.n_shell, m.segs.size(),
        m.coils.size(), JsonNum(1e3 * mt).c_str(), JsonNum(1e3 * m.strip_width).c_str(),
        JsonNum(1e3 * sc.rings.thickness).c_str(), JsonNum(m.k_stretch).c_str(),
        JsonNum(m.k_in).c_str(), JsonNum(m.k_out).c_str(), JsonNum(m.ei_in).c_str(),
        JsonNum(m.ei_out).c_str(), JsonNum(m.gj).c_str(), m.jac.x.size(), ldl.nnz_l(),
        wiring.c_str());
    return 0;
  }
  if (a.cmd == "run") {
    SphereSimulator sim(sc, a.tables);
    SphereResult r = sim.Run(!a.traj.empty());
    if (!a.traj.empty())
      WriteNpy(a.traj, r.traj, static_cast<int>(r.traj.size() / r.traj_cols), r.traj_cols);
    std::printf("%s\n", SphereResultJson(sc, sim.table_path(), r).c_str());
    return 0;
  }
  if (a.cmd == "ensemble") {
    // Perturbed starts: yaw and settle time spread evenly (as the planar ensemble's angle).
    const double da = Quantity("--spread-angle", a.spread_angle, "angle");
    const double dt0 = Quantity("--spread-start", a.spread_start, "time");
    std::vector<double> d, jh;
    std::string runs = "[";
    int invalid = 0;
    double wall = 0;
    for (int k = 0; k < a.n; ++k) {
      const EnsembleSpread sp = SpreadOf(k, a.n);
      SphereScene s2 = sc;
      s2.robot.yaw += sp.u * da;
      s2.drive.settle += 0.5 * (sp.w + 1.0) * dt0;
      SphereSimulator sim(s2, a.tables);
      SphereResult r = sim.Run(false);
      wall += r.wall_s;
      if (!r.valid)
        ++invalid;
      else
        d.push_back(r.distance_mm), jh.push_back(r.jump_height_mm);
      runs += std::string(k ? ", " : "") + "{\"yaw_deg\": " + JsonNum(s2.robot.yaw * 180 / M_PI) +
              ", \"settle_s\": " + JsonNum(s2.drive.settle) +
              ", \"distance_mm\": " + (r.valid ? JsonNum(r.distance_mm) : "null") +
              ", \"jump_height_mm\": " + (r.valid ? JsonNum(r.jump_height_mm) : "null") +
              ", \"octant_end\": " + JsonStr(OctantName(r.end.octant)) + "}";
    }
    runs += "]";
    std::printf(
        "{\"scene\": %s, \"robot\": \"sphere\", \"n\": %d, \"invalid\": %d, \"wall_s\": %s, "
        "\"distance_mm\": %s, \"jump_height_mm\": %s, \"runs\": %s}\n",
        JsonStr(a.scene).c_str(), a.n, invalid, JsonNum(wall).c_str(), JsonStats(d).c_str(),
        JsonStats(jh).c_str(), runs.c_str());
    return 0;
  }
  throw std::runtime_error("unknown command " + a.cmd);
}

}  // namespace sphere
}  // namespace smatwin
