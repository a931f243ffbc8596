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

RunResult Simulator::Run(bool record_traj) {
  using Clock = std::chrono::steady_clock;
  const Model& m = model_;
  const OptionsDef& op = scene_.options;
  RunResult res;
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

  State s = InitialState(m);
  const double t_settle = scene_.drive.settle;
  const double t_end = t_settle + scene_.drive.duration;
  const int traj_cols = 1 + nd;
  res.traj_cols = traj_cols;
  double next_frame = 0.0;
  auto record = [&]() {
    if (!record_traj || s.t + 1e-12 < next_frame) return;
    res.traj.push_back(s.t);
    for (int d = 0; d < nd; ++d) res.traj.push_back(s.q[d]);
    next_frame += op.traj_interval;
  };
  auto sample_energy = [&]() {
    Energy e = ComputeEnergy(m, s);
    res.energy.push_back({s.t - t_settle, e.kinetic, e.gravity, e.elastic});
  };
  record();

  Vec2 com0(0, 0);
  double clearance_max = -1e9, ycom_max = -1e9;
  bool started = false;
  long newton_fail = 0, penetration_steps = 0;
  bool stopped = false;
  auto t0 = Clock::now();

  // Intervals: first the settle (all off), then the player's periods merged while equal.
  DriveInterval pending;
  bool have_pending = false;
  auto next_merged = [&](DriveInterval& out) {
    if (!started) {
      out = DriveInterval();
      out.duration = t_settle;
      return;
    }
    out = have_pending ? pending : drive_.Next();
    have_pending = false;
    // Merge following equal intervals (no step boundary inside: energy is sampled there).
    while (s.t + out.duration < t_end - 1e-12) {
      DriveInterval nx = drive_.Next();
      if (nx.on == out.on && !nx.step_start) {
        out.duration += nx.duration;
      } else {
        pending = nx;
        have_pending = true;
        break;
      }
    }
  };

  const double max_pen = op.max_penetration;
  while (!stopped && s.t < t_end - 1e-12) {
    if (!started && t_settle <= 0.0) {
      started = true;
      drive_.Start();
      com0 = Com(m, s.q);
    }
    DriveInterval iv;
    next_merged(iv);
    drag_ = started ? 0.0 : op.settle_drag;
    if (started && iv.step_start) sample_energy();
    double dur = std::min(iv.duration, t_end - s.t);
    if (dur <= 0) break;
    for (int c = 0; c < nc; ++c) {
      int ch = m.coils[c].channel;
      double on = ch >= 0 ? iv.on[ch] : 0.0;
      F0_[c] = s.force[c];
      rate_[c] = m.cp.d_on * on - m.cp.d_off * (1.0 - on);
    }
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
          ok = StepImplicit(s, h, res);
          break;
      }
      ++res.steps;
      s.t = t_iv + (k + 1) * h;
      if (!ok) ++newton_fail;
      // Stops keep the dashpots in range whatever the integrator did.
      for (int g = 0; g < ns; ++g) {
        if (m.cp.stop_lo && s.xd[g] < 0.0) s.xd[g] = 0.0;
        if (m.cp.stop_hi && s.xd[g] > m.segs[g].xd0) s.xd[g] = m.segs[g].xd0;
      }
      UpdateAnchors(m, s.q, s.v, s.anchors);
      // Trouble checks: NaN, runaway speed (blow-up), penetration beyond the bound.
      if (!s.q.allFinite() || !s.v.allFinite()) {
        res.valid = false;
        res.warnings.push_back("NaN in the state at t = " + Fmt(s.t) + " s: run stopped");
        stopped = true;
        break;
      }
      double vmax = s.v.lpNorm<Eigen::Infinity>();
      if (vmax > op.max_speed) {
        res.valid = false;
        res.warnings.push_back("blow-up: a particle reached " + Fmt(vmax) +
                               " m/s at t = " + Fmt(s.t) + " s (limit " + Fmt(op.max_speed) +
                               " m/s): run stopped, dt too large for " +
                               IntegratorName(op.integrator) + "?");
        stopped = true;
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
      if (pen > max_pen) ++penetration_steps;
      if (started) {
        clearance_max = std::max(clearance_max, clearance);
        ycom_max = std::max(ycom_max, Com(m, s.q).y());
      }
      record();
    }
    ForceAt(dur, s.force);
    for (int c = 0; c < nc; ++c)
      res.max_coil_force_mN = std::max(res.max_coil_force_mN, 1e3 * s.force[c]);
    if (!started && s.t >= t_settle - 1e-12) {
      started = true;
      drive_.Start();
      com0 = Com(m, s.q);
      ycom_max = com0.y();
    }
  }
  res.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  sample_energy();
  for (auto& w : drive_.TakeWarnings()) res.warnings.push_back(w);
  if (newton_fail)
    res.warnings.push_back("Newton did not converge to options.newton_tol in " +
                           std::to_string(newton_fail) + " of " + std::to_string(res.steps) +
                           " steps");
  if (penetration_steps) {
    res.warnings.push_back("penetration beyond " + Fmt(1e3 * max_pen) + " mm in " +
                           std::to_string(penetration_steps) + " steps (max " +
                           Fmt(res.max_penetration_mm) + " mm)");
  }
  res.sim_s = s.t - t_settle;
  Vec2 com1 = Com(m, s.q);
  TerrainSample t0s = m.terrain.At(com0.x());
  Vec2 dc = com1 - com0;
  res.com_start[0] = com0.x(), res.com_start[1] = com0.y();
  res.com_end[0] = com1.x(), res.com_end[1] = com1.y();
  res.distance_mm = 1e3 * dc.x();
  res.rise_mm = 1e3 * dc.y();
  res.climb_mm = 1e3 * dc.dot(t0s.t);
  res.jump_height_mm = 1e3 * std::max(0.0, ycom_max - com0.y());
  res.clearance_mm = 1e3 * std::max(0.0, clearance_max);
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
  }
  if (!res.valid) {
    res.warnings.push_back("metrics are not results: the run was stopped by numerical trouble");
  }
  return res;
}

}  // namespace smatwin
