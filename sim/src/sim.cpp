// Run loop: settle, play the pattern interval by interval, step, check, measure.
#include "sim.hpp"

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace smatwin {
namespace {

bool FileExists(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return static_cast<bool>(f);
}

std::string DirOf(const std::string& p) {
  size_t k = p.find_last_of('/');
  return k == std::string::npos ? std::string(".") : p.substr(0, k);
}

Vec2 Com(const Model& m, const Vec& q) {
  Vec2 c(0, 0);
  double mt = 0;
  for (int p = 0; p < m.n; ++p) {
    c += m.mass[2 * p] * P(q, p);
    mt += m.mass[2 * p];
  }
  return c / mt;
}

std::string Fmt(double x) {
  std::ostringstream o;
  o.precision(4);
  o << x;
  return o.str();
}

}  // namespace

std::string ResolveTable(const SceneDef& sc, const std::string& tables_dir) {
  const std::string& t = sc.drive.table;
  if (!t.empty() && t[0] == '/') return t;
  std::string a = DirOf(sc.path) + "/" + t;
  if (FileExists(a)) return a;
  if (!tables_dir.empty()) {
    std::string b = tables_dir + "/" + t;
    if (FileExists(b)) return b;
  }
  if (FileExists(t)) return t;
  throw std::runtime_error(sc.path + ": drive.table: cannot find \"" + t + "\" next to the scene" +
                           (tables_dir.empty() ? std::string() : " or in " + tables_dir) +
                           " (build the tables: cmake --build --preset host --target sim_tables)");
}

Simulator::Simulator(const SceneDef& scene, const std::string& tables_dir) : scene_(scene) {
  table_path_ = ResolveTable(scene_, tables_dir);
  drive_.Load(table_path_, scene_.drive.pattern, scene_.options.fidelity == Fidelity::kPwmAverage,
              scene_.options.guard);
  model_ = CompileModel(scene_, drive_.channel_names(), drive_.driven());
}

Simulator::Simulator(const SceneDef& scene, const std::vector<std::string>& channel_names,
                     const std::vector<bool>& driven)
    : scene_(scene) {
  model_ = CompileModel(scene_, channel_names, driven);
}

Vec2 Simulator::CenterOfMass() const { return Com(model_, live_.s.q); }

void Simulator::Record() {
  if (!live_.record_traj || live_.s.t + 1e-12 < live_.next_frame) return;
  live_.res.traj.push_back(live_.s.t);
  for (int d = 0; d < 2 * model_.n; ++d) live_.res.traj.push_back(live_.s.q[d]);
  live_.next_frame += scene_.options.traj_interval;
}

void Simulator::SampleEnergy() {
  Energy e = ComputeEnergy(model_, live_.s);
  live_.res.energy.push_back({live_.s.t - scene_.drive.settle, e.kinetic, e.gravity, e.elastic});
}

void Simulator::Begin(bool record_traj) {
  const Model& m = model_;
  const OptionsDef& op = scene_.options;
  live_ = Live();
  RunResult& res = live_.res;
  res.table_crc = drive_.table_crc();
  res.particles = m.n;
  res.dofs = 2 * m.n;
  res.segments = static_cast<int>(m.segs.size());
  res.coils = static_cast<int>(m.coils.size());
  res.chord = m.has_chord;
  const int nd = 2 * m.n, nc = static_cast<int>(m.coils.size()), ns = res.segments;

  // Allocate everything a step needs, once.
  for (Vec* v : {&ws_.f, &ws_.a, &ws_.vk, &ws_.qk, &ws_.r, &ws_.dv, &ws_.dv1, &ws_.k1q, &ws_.k2q,
                 &ws_.k3q, &ws_.k4q, &ws_.k1v, &ws_.k2v, &ws_.k3v, &ws_.k4v, &ws_.q1, &ws_.v1})
    v->setZero(nd);
  for (Vec* v : {&ws_.xd_rate, &ws_.xd_new, &ws_.k1x, &ws_.k2x, &ws_.k3x, &ws_.k4x, &ws_.x1})
    v->setZero(ns);
  for (Vec* v : {&ws_.F, &ws_.Fmid, &ws_.F1, &F0_, &rate_}) v->setZero(nc);
  ws_.base.assign(m.jac.x.size(), 0.0);
  for (int p = 0; p < m.n; ++p) {
    int slot = m.blk[static_cast<size_t>(p) * m.n + p];
    ws_.base[m.slot_val[4 * slot + 0]] = m.mass[2 * p];
    ws_.base[m.slot_val[4 * slot + 3]] = m.mass[2 * p + 1];
  }
  ws_.jx = ws_.base;
  ws_.jcur = ws_.base;
  ws_.jalt = ws_.base;
  ws_.proj.Resize(static_cast<int>(m.springs.size()));
  ws_.tension.setZero(static_cast<int>(m.springs.size()));
  for (Vec& t : ws_.tension_backup) t.setZero(static_cast<int>(m.springs.size()));
  if (m.stretch_constraint && op.integrator == Integrator::kImplicitEuler) {
    const int ne = static_cast<int>(m.springs.size());
    ws_.cY.setZero(nd, ne);
    ws_.cS.setZero(ne, ne);
    // Size the factor's storage here, not in a step; a factor of the identity also leaves its
    // status defined (a sized LLT copied in before any compute() reads it uninitialised).
    ws_.cLlt.compute(Eigen::MatrixXd::Identity(ne, ne));
    ws_.cG.setZero(ne);
    ws_.cN.setZero(2 * ne);
  }
  ws_.seg_mode.assign(ns, 0);
  ws_.stick_mode.assign(m.n_shell, 0);
  if (op.integrator == Integrator::kImplicitEuler && !ws_.analyzed) {
    ws_.ldl.Analyze(m.jac);
    ws_.analyzed = true;
  }
  if (op.integrator != Integrator::kImplicitEuler) {
    double lim = ExplicitLimit() * (op.integrator == Integrator::kRk4 ? 1.4 : 1.0);
    if (op.dt > lim)
      res.warnings.push_back("dt " + Fmt(op.dt) + " s exceeds the explicit stability estimate " +
                             Fmt(lim) + " s of " + IntegratorName(op.integrator));
  }

  live_.s = InitialState(m);
  res.traj_cols = 1 + nd;
  live_.record_traj = record_traj;
  // Outputs grow at most once per PWM period (energy) and per frame: reserve them so that
  // stepping allocates nothing (test_alloc).
  const double run_s = scene_.drive.settle + scene_.drive.duration;
  live_.res.energy.reserve(static_cast<size_t>(scene_.drive.duration / 0.01) + 4);
  if (record_traj)
    live_.res.traj.reserve((static_cast<size_t>(run_s / op.traj_interval) + 4) * (1 + nd));
  Record();
  live_.t0 = std::chrono::steady_clock::now();

  // The settle: at rest on the ground, all coils off, settle drag on.
  const double t_settle = scene_.drive.settle;
  const double t_end = t_settle + scene_.drive.duration;
  if (t_settle > 0.0) {
    std::array<double, SMA_MAX_CHANNELS> off{};
    Advance(std::min(t_settle, t_end), off, false);
  }
  live_.started = true;
  live_.com0 = Com(m, live_.s.q);
  live_.ycom_max = live_.com0.y();
}

bool Simulator::Advance(double dur, const std::array<double, SMA_MAX_CHANNELS>& on,
                        bool step_start) {
  const Model& m = model_;
  const OptionsDef& op = scene_.options;
  State& s = live_.s;
  RunResult& res = live_.res;
  const int nc = static_cast<int>(m.coils.size()), ns = res.segments;
  if (live_.stopped || dur <= 0) return !live_.stopped;
  drag_ = live_.started ? 0.0 : op.settle_drag;
  if (live_.started && step_start) SampleEnergy();
  for (int c = 0; c < nc; ++c) {
    int ch = m.coils[c].channel;
    double u = ch >= 0 ? on[ch] : 0.0;
    F0_[c] = s.force[c];
    rate_[c] = m.cp.d_on * u - m.cp.d_off * (1.0 - u);
  }
  const double max_pen = op.max_penetration;
  int nsteps = std::max(1, static_cast<int>(std::ceil(dur / op.dt - 1e-9)));
  double h = dur / nsteps;
  double t_iv = s.t;
  for (int k = 0; k < nsteps; ++k) {
    tau_ = k * h;
    bool ok = true;
    switch (op.integrator) {
      case Integrator::kSymplecticEuler:
        StepSymplectic(s, h);
        break;
      case Integrator::kRk4:
        StepRk4(s, h);
        break;
      case Integrator::kImplicitEuler:
        ok = StepImplicitSplit(s, h, res, 0);
        break;
    }
    ++res.steps;
    s.t = t_iv + (k + 1) * h;
    if (!ok) {
      ++live_.newton_fail;
      live_.worst_correction = std::max(live_.worst_correction, ws_.last_correction);
    }
    // Stops keep the dashpots in range whatever the integrator did.
    for (int g = 0; g < ns; ++g) {
      if (m.cp.stop_lo && s.xd[g] < 0.0) s.xd[g] = 0.0;
      if (m.cp.stop_hi && s.xd[g] > m.segs[g].xd0) s.xd[g] = m.segs[g].xd0;
    }
    UpdateAnchors(m, s.q, s.v, s.anchors);
    UpdateBendAngles(m, s.q, s.theta);
    // Trouble checks: NaN, runaway speed (blow-up), penetration beyond the bound.
    if (!s.q.allFinite() || !s.v.allFinite()) {
      res.valid = false;
      res.warnings.push_back("NaN in the state at t = " + Fmt(s.t) + " s: run stopped");
      live_.stopped = true;
      break;
    }
    double vmax = s.v.lpNorm<Eigen::Infinity>();
    if (vmax > op.max_speed) {
      res.valid = false;
      res.warnings.push_back("blow-up: a particle reached " + Fmt(vmax) +
                             " m/s at t = " + Fmt(s.t) + " s (limit " + Fmt(op.max_speed) +
                             " m/s): run stopped, dt too large for " +
                             IntegratorName(op.integrator) + "?");
      live_.stopped = true;
      break;
    }
    double clearance = 1e9, pen = 0.0;
    for (int p = 0; p < m.n_shell; ++p) {
      TerrainSample ts = m.terrain.At(s.q[2 * p]);
      double gap = (s.q[2 * p + 1] - ts.h) * ts.n.y();
      clearance = std::min(clearance, gap);
      pen = std::max(pen, -gap);
    }
    res.max_penetration_mm = std::max(res.max_penetration_mm, 1e3 * pen);
    res.max_edge_error = std::max(res.max_edge_error, MaxEdgeError(m, s.q));
    if (pen > max_pen) ++live_.penetration_steps;
    if (live_.started) {
      live_.clearance_max = std::max(live_.clearance_max, clearance);
      live_.ycom_max = std::max(live_.ycom_max, Com(m, s.q).y());
    }
    Record();
  }
  ForceAt(dur, s.force);
  for (int c = 0; c < nc; ++c)
    res.max_coil_force_mN = std::max(res.max_coil_force_mN, 1e3 * s.force[c]);
  return !live_.stopped;
}

RunResult Simulator::Run(bool record_traj) {
  Begin(record_traj);
  drive_.Start();
  const double t_end = scene_.drive.settle + scene_.drive.duration;
  const State& s = live_.s;
  // The player's periods merged while equal (no step boundary inside: energy is sampled there).
  DriveInterval pending;
  bool have_pending = false;
  while (!live_.stopped && s.t < t_end - 1e-12) {
    DriveInterval iv = have_pending ? pending : drive_.Next();
    have_pending = false;
    while (s.t + iv.duration < t_end - 1e-12) {
      DriveInterval nx = drive_.Next();
      if (nx.on == iv.on && !nx.step_start) {
        iv.duration += nx.duration;
      } else {
        pending = nx;
        have_pending = true;
        break;
      }
    }
    double dur = std::min(iv.duration, t_end - s.t);
    if (dur <= 0) break;
    Advance(dur, iv.on, iv.step_start);
  }
  return Finish();
}

RunResult Simulator::Finish() {
  const Model& m = model_;
  const OptionsDef& op = scene_.options;
  State& s = live_.s;
  RunResult& res = live_.res;
  const int ns = res.segments;
  const double max_pen = op.max_penetration;
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - live_.t0).count();
  SampleEnergy();
  for (auto& w : drive_.TakeWarnings()) res.warnings.push_back(w);
  if (drive_.repeats() && drive_.min_step_s() > 0.0 && drive_.min_step_s() < 0.29)
    res.warnings.push_back("steps of " + Fmt(drive_.min_step_s()) +
                           " s: crawls with steps under 0.3 s are chaotic in this model "
                           "(docs/validation.md); one run is not a result, use smatwin ensemble");
  if (live_.newton_fail)
    res.warnings.push_back("Newton did not converge to options.newton_tol in " +
                           std::to_string(live_.newton_fail) + " of " + std::to_string(res.steps) +
                           " steps (largest correction left " + Fmt(1e6 * live_.worst_correction) +
                           " um)");
  if (res.constraint_failures)
    res.warnings.push_back(
        "stretch constraint: the projection did not reach options.constraint_tol " +
        std::string("in ") + std::to_string(res.constraint_failures) + " of " +
        std::to_string(res.steps) + " steps (largest edge error " + Fmt(1e6 * res.max_edge_error) +
        " um)");
  if (live_.penetration_steps) {
    res.warnings.push_back("penetration beyond " + Fmt(1e3 * max_pen) + " mm in " +
                           std::to_string(live_.penetration_steps) + " steps (max " +
                           Fmt(res.max_penetration_mm) + " mm)");
  }
  res.sim_s = s.t - scene_.drive.settle;
  const Vec2 com0 = live_.com0;
  Vec2 com1 = Com(m, s.q);
  TerrainSample t0s = m.terrain.At(com0.x());
  Vec2 dc = com1 - com0;
  res.com_start[0] = com0.x(), res.com_start[1] = com0.y();
  res.com_end[0] = com1.x(), res.com_end[1] = com1.y();
  res.distance_mm = 1e3 * dc.x();
  res.rise_mm = 1e3 * dc.y();
  res.climb_mm = 1e3 * dc.dot(t0s.t);
  res.jump_height_mm = 1e3 * std::max(0.0, live_.ycom_max - com0.y());
  res.clearance_mm = 1e3 * std::max(0.0, live_.clearance_max);
  res.xd_end.assign(s.xd.data(), s.xd.data() + ns);
  for (const CoilSeg& sg : m.segs) res.xd_natural.push_back(sg.xd0);
  for (const Coil& c : m.coils) {
    double len = 0;
    for (int g = c.seg0; g < c.seg0 + c.nseg; ++g)
      len += (P(s.q, m.segs[g].j) - P(s.q, m.segs[g].i)).norm();
    res.coil_len_end.push_back(len);
    const CoilSeg& sg = m.segs[c.seg0];
    Vec2 d = P(s.q, sg.j) - P(s.q, sg.i);
    double x = d.norm();
    double xdot = (P(s.v, sg.j) - P(s.v, sg.i)).dot(d / x);
    res.coil_tension_end.push_back(
        CoilSegment(m.cp, sg, x, xdot, s.xd[c.seg0], s.force[&c - &m.coils[0]]).tension);
    res.coil_len_natural.push_back(c.length);
    if (len < 0.05 * c.length)
      res.warnings.push_back(std::string("coil ") + c.label + " collapsed to " + Fmt(1e3 * len) +
                             " mm of " + Fmt(1e3 * c.length) + " mm (nothing bounds it)");
  }
  if (!res.valid) {
    res.warnings.push_back("metrics are not results: the run was stopped by numerical trouble");
  }
  return res;
}

}  // namespace smatwin
