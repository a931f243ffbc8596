// smatwin: command line of the twin (run a scene, run a perturbed ensemble, print JSON).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "json_out.hpp"
#include "npy.hpp"
#include "scene.hpp"
#include "serve.hpp"
#include "sim.hpp"
#include "sphere/sphere_cli.hpp"

#ifndef SMATWIN_TABLES_DIR
#define SMATWIN_TABLES_DIR ""
#endif

using namespace smatwin;

namespace {

const char* kUsage =
    "usage: smatwin run SCENE.toml [options]\n"
    "       smatwin ensemble SCENE.toml [options] [--n N] [--spread-angle \"0.5 deg\"]\n"
    "                                   [--spread-start \"20 ms\"]\n"
    "       smatwin check SCENE.toml [options]   (read and compile only)\n"
    "  a scene with [robot] kind = \"sphere\" is the spherical robot (docs/model-sphere.md)\n"
    "options:\n"
    "  --json                 print one JSON object (default for run/ensemble)\n"
    "  --traj FILE.npy        write the trajectory: float64 (frames, 1 + 2*particles),\n"
    "                         columns t, x0, y0, x1, y1, ... in s and m\n"
    "  --table FILE           compiled v1 table instead of drive.table\n"
    "  --tables DIR           where drive.table is looked up (default: the build's tables)\n"
    "  --pattern NAME         pattern to play\n"
    "  --duration \"10 s\"      simulated time after the settle\n"
    "  --dt \"2 ms\"            time step\n"
    "  --integrator NAME      symplectic_euler | rk4 | implicit_euler\n"
    "  --fidelity NAME        full | pwm_average | lumped\n"
    "  --set 'key = value'    any scene key, TOML syntax (repeatable)\n"
    "       smatwin serve (--pty PATH | --tcp PORT) ...   the twin as a virtual board\n"
    "       smatwin replay --table T.bin --pattern NAME --edges FILE ...   check and\n"
    "                                   predict recorded edges (smatwin serve|replay --help)\n";

std::string ResultJson(const SceneDef& sc, const Simulator& sim, const RunResult& r) {
  std::ostringstream o;
  auto metric = [&](double x) { return r.valid ? JsonNum(x) : std::string("null"); };
  o << "{\"scene\": " << JsonStr(sc.name.empty() ? sc.path : sc.name)
    << ", \"table\": " << JsonStr(sim.table_path())
    << ", \"pattern\": " << JsonStr(sc.drive.pattern);
  char crc[16];
  std::snprintf(crc, sizeof crc, "0x%08X", r.table_crc);
  o << ", \"table_crc\": \"" << crc << "\"";
  o << ", \"integrator\": \"" << IntegratorName(sc.options.integrator)
    << "\", \"dt_s\": " << JsonNum(sc.options.dt) << ", \"fidelity\": \""
    << FidelityName(sc.options.fidelity) << "\"";
  o << ", \"valid\": " << (r.valid ? "true" : "false");
  o << ", \"distance_mm\": " << metric(r.distance_mm) << ", \"climb_mm\": " << metric(r.climb_mm)
    << ", \"rise_mm\": " << metric(r.rise_mm)
    << ", \"jump_height_mm\": " << metric(r.jump_height_mm)
    << ", \"clearance_mm\": " << metric(r.clearance_mm);
  o << ", \"sim_s\": " << JsonNum(r.sim_s) << ", \"wall_s\": " << JsonNum(r.wall_s)
    << ", \"steps\": " << r.steps << ", \"newton_iters\": " << r.newton_iters
    << ", \"force_evals\": " << r.force_evals << ", \"factorizations\": " << r.factorizations
    << ", \"step_splits\": " << r.step_splits;
  o << ", \"particles\": " << r.particles << ", \"coils\": " << r.coils
    << ", \"chord\": " << (r.chord ? "true" : "false")
    << ", \"max_penetration_mm\": " << JsonNum(r.max_penetration_mm)
    << ", \"max_coil_force_mN\": " << JsonNum(r.max_coil_force_mN);
  o << ", \"com_start_mm\": [" << JsonNum(1e3 * r.com_start[0]) << ", "
    << JsonNum(1e3 * r.com_start[1]) << "], \"com_end_mm\": [" << JsonNum(1e3 * r.com_end[0])
    << ", " << JsonNum(1e3 * r.com_end[1]) << "]";
  o << ", \"coil_length_mm\": " << JsonArr(r.coil_len_end, 1e3)
    << ", \"coil_natural_mm\": " << JsonArr(r.coil_len_natural, 1e3)
    << ", \"coil_tension_mN\": " << JsonArr(r.coil_tension_end, 1e3);
  std::vector<double> t, ek, eg, ee, et;
  for (const EnergySample& e : r.energy) {
    t.push_back(e.t);
    ek.push_back(e.kinetic);
    eg.push_back(e.gravity);
    ee.push_back(e.elastic);
    et.push_back(e.kinetic + e.gravity + e.elastic);
  }
  o << ", \"energy\": {\"t_s\": " << JsonArr(t) << ", \"kinetic_mJ\": " << JsonArr(ek, 1e3)
    << ", \"gravity_mJ\": " << JsonArr(eg, 1e3) << ", \"elastic_mJ\": " << JsonArr(ee, 1e3)
    << ", \"total_mJ\": " << JsonArr(et, 1e3) << "}";
  o << ", \"warnings\": [";
  for (size_t i = 0; i < r.warnings.size(); ++i) o << (i ? ", " : "") << JsonStr(r.warnings[i]);
  o << "]}";
  return o.str();
}

struct Args {
  std::string cmd, scene, traj, table, tables = SMATWIN_TABLES_DIR;
  std::vector<std::string> sets;
  int n = 8;
  std::string spread_angle = "0.5 deg", spread_start = "20 ms";
};

double Quantity(const std::string& flag, const std::string& v, const std::string& dim) {
  bool ok = false;
  double x = ParseQuantity(v, dim, &ok);
  if (!ok)
    throw std::runtime_error(flag + ": expected a quantity like \"" +
                             (dim == "time" ? std::string("2 ms") : std::string("0.5 deg")) +
                             "\", got \"" + v + "\"");
  return x;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    Args a;
    if (argc >= 2 && (std::string(argv[1]) == "serve" || std::string(argv[1]) == "replay")) {
      std::vector<std::string> rest(argv + 2, argv + argc);
      const bool serve = std::string(argv[1]) == "serve";
      if (rest.size() == 1 && (rest[0] == "--help" || rest[0] == "-h")) {
        std::fputs(serve ? kServeUsage : kReplayUsage, stdout);
        return 0;
      }
      return serve ? ServeMain(rest) : ReplayMain(rest);
    }
    if (argc < 3) {
      std::fputs(kUsage, stderr);
      return 2;
    }
    a.cmd = argv[1];
    a.scene = argv[2];
    for (int i = 3; i < argc; ++i) {
      std::string f = argv[i];
      auto val = [&]() -> std::string {
        if (i + 1 >= argc) throw std::runtime_error(f + ": missing value");
        return argv[++i];
      };
      if (f == "--json")
        continue;
      else if (f == "--traj")
        a.traj = val();
      else if (f == "--table")
        a.table = val();
      else if (f == "--tables")
        a.tables = val();
      else if (f == "--pattern")
        a.sets.push_back("drive.pattern = \"" + val() + "\"");
      else if (f == "--duration")
        a.sets.push_back("drive.duration = \"" + val() + "\"");
      else if (f == "--dt")
        a.sets.push_back("options.dt = \"" + val() + "\"");
      else if (f == "--integrator")
        a.sets.push_back("options.integrator = \"" + val() + "\"");
      else if (f == "--fidelity")
        a.sets.push_back("options.fidelity = \"" + val() + "\"");
      else if (f == "--set")
        a.sets.push_back(val());
      else if (f == "--n")
        a.n = std::atoi(val().c_str());
      else if (f == "--spread-angle")
        a.spread_angle = val();
      else if (f == "--spread-start")
        a.spread_start = val();
      else
        throw std::runtime_error("unknown option " + f + "\n" + kUsage);
    }
    if (sphere::IsSphereSceneFile(a.scene, a.sets)) {  // [robot] kind = "sphere"
      sphere::CliArgs sa;
      sa.cmd = a.cmd, sa.scene = a.scene, sa.traj = a.traj, sa.table = a.table;
      sa.tables = a.tables, sa.sets = a.sets, sa.n = a.n;
      sa.spread_angle = a.spread_angle, sa.spread_start = a.spread_start;
      return sphere::SphereMain(sa);
    }
    SceneDef sc = LoadScene(a.scene, a.sets);
    if (!a.table.empty()) sc.drive.table = a.table;
    if (a.cmd == "check") {
      Simulator sim(sc, a.tables);
      const Model& m = sim.model();
      std::printf(
          "{\"scene\": %s, \"table\": %s, \"particles\": %d, \"segments\": %zu, "
          "\"coils\": %zu, \"chord\": %s, \"nnz_jacobian\": %zu}\n",
          JsonStr(a.scene).c_str(), JsonStr(sim.table_path()).c_str(), m.n, m.segs.size(),
          m.coils.size(), m.has_chord ? "true" : "false", m.jac.x.size());
      return 0;
    }
    if (a.cmd == "run") {
      Simulator sim(sc, a.tables);
      RunResult r = sim.Run(!a.traj.empty());
      if (!a.traj.empty())
        WriteNpy(a.traj, r.traj, static_cast<int>(r.traj.size() / r.traj_cols), r.traj_cols);
      std::printf("%s\n", ResultJson(sc, sim, r).c_str());
      return 0;
    }
    if (a.cmd == "ensemble") {
      // Perturbed starts: ring angle and settle time spread evenly over +-spread.
      double da = Quantity("--spread-angle", a.spread_angle, "angle");
      double dt0 = Quantity("--spread-start", a.spread_start, "time");
      std::vector<double> d, jh;
      std::string runs = "[";
      int invalid = 0;
      double wall = 0;
      for (int k = 0; k < a.n; ++k) {
        const EnsembleSpread sp = SpreadOf(k, a.n);
        SceneDef s2 = sc;
        s2.init.angle += sp.u * da;
        s2.drive.settle += 0.5 * (sp.w + 1.0) * dt0;
        Simulator sim(s2, a.tables);
        RunResult r = sim.Run(false);
        wall += r.wall_s;
        if (!r.valid)
          ++invalid;
        else
          d.push_back(r.distance_mm), jh.push_back(r.jump_height_mm);
        runs += std::string(k ? ", " : "") +
                "{\"angle_deg\": " + JsonNum(s2.init.angle * 180 / M_PI) +
                ", \"settle_s\": " + JsonNum(s2.drive.settle) +
                ", \"distance_mm\": " + (r.valid ? JsonNum(r.distance_mm) : "null") +
                ", \"jump_height_mm\": " + (r.valid ? JsonNum(r.jump_height_mm) : "null") + "}";
      }
      runs += "]";
      std::printf(
          "{\"scene\": %s, \"n\": %d, \"invalid\": %d, \"wall_s\": %s, "
          "\"distance_mm\": %s, \"jump_height_mm\": %s, \"runs\": %s}\n",
          JsonStr(a.scene).c_str(), a.n, invalid, JsonNum(wall).c_str(), JsonStats(d).c_str(),
          JsonStats(jh).c_str(), runs.c_str());
      return 0;
    }
    std::fputs(kUsage, stderr);
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "smatwin: %s\n", e.what());
    return 1;
  }
}
