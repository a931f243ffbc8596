// Sphere run loop: settle, drive intervals from the player, backward Euler with Newton, metrics.
#include "sphere/sphere_sim.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "scene.hpp"
#include "sim.hpp"

namespace smatwin {
namespace sphere {
namespace {

std::string Fmt(double x) {
  std::ostringstream o;
  o.precision(4);
  o << x;
  return o.str();
}

Vec3 Com(const SphereModel& m, const Vec& q) {
  Vec3 c = Vec3::Zero();
  double mt = 0;
  for (int p = 0; p < m.n; ++p) {
    c += m.pmass[p] * P3(q, p);
    mt += m.pmass[p];
  }
  return c / mt;
}

// Body orientation (body -> world) from the axial points: the rotation nearest to the three
// diameters (polar decomposition by SVD).
Mat3 BodyRotation(const SphereModel& m, const Vec& q) {
  Mat3 A;
  for (int k = 0; k < 3; ++k) A.col(k) = P3(q, m.axial[2 * k]) - P3(q, m.axial[2 * k + 1]);
  Eigen::JacobiSVD<Mat3> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU(), V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0) U.col(2) = -U.col(2);
  return U * V.transpose();
}

}  // namespace

SphereSimulator::SphereSimulator(const SphereScene& scene, const std::string& tables_dir)
    : scene_(scene) {
  SceneDef tmp;  // ResolveTable reads only the path and drive.table
  tmp.path = scene.path;
  tmp.drive = scene.drive;
  table_path_ = ResolveTable(tmp, tables_dir);
  drive_.Load(table_path_, scene_.drive.pattern, scene_.options.fidelity == Fidelity::kPwmAverage,
              scene_.options.guard);
  model_ = CompileSphere(scene_, drive_.channel_names(), drive_.driven());
}

SphereSimulator::SphereSimulator(const SphereScene& scene,
                                 const std::vector<std::string>& channel_names,
                                 const std::vector<bool>& driven)
    : scene_(scene) {
  model_ = CompileSphere(scene_, channel_names, driven);
}

Vec3 SphereSimulator::CenterOfMass() const { return Com(model_, s_.q); }

Pose SphereSimulator::CurrentPose() const {
  const SphereModel& m = model_;
  Pose p;
  Mat3 Rb = BodyRotation(m, s_.q);
  p.q = Eigen::Quaterniond(Rb);
  p.down_body = Rb.transpose() * Vec3(0, 0, -1);
  for (int a = 0; a < 3; ++a) p.octant[a] = p.down_body[a] >= 0 ? 1 : -1;
  const double tol = 0.5e-3;
  auto touches = [&](int idx) { return idx >= 0 && Gap(m, P3(s_.q, idx)) <= tol; };
  const int* o = p.octant;
  const bool mids = touches(m.PointAt(o[0], o[1], 0)) && touches(m.PointAt(o[0], 0, o[2])) &&
                    touches(m.PointAt(0, o[1], o[2]));
  bool axial = false;
  for (int k = 0; k < 6; ++k) axial = axial || touches(m.axial[k]);
  p.three_point = mids && !axial;
  for (const SphereCoil& c : m.coils)
    if (!c.chord && touches(c.end0)) p.contacts.push_back(c.name);
  for (int q = 0; q < m.n_shell; ++q) p.contact_particles += Gap(m, P3(s_.q, q)) <= 0.0;
  return p;
}

void SphereSimulator::ForceAt(double tau, Vec& out) const {
  const double fmax = model_.cp.f_max;
  for (int c = 0; c < F0_.size(); ++c) out[c] = std::clamp(F0_[c] + rate_[c] * tau, 0.0, fmax);
}

void SphereSimulator::Record() {
  if (!record_ || s_.t + 1e-12 < next_frame_) return;
  res_.traj.push_back(s_.t);
  for (int d = 0; d < 3 * model_.n; ++d) res_.traj.push_back(s_.q[d]);
  next_frame_ += scene_.options.traj_interval;
}

void SphereSimulator::SampleEnergy() {
  SphereEnergy e = ComputeSphereEnergy(model_, s_);
  res_.energy_t.push_back(s_.t - scene_.drive.settle);
  res_.energy_kinetic.push_back(e.kinetic);
  res_.energy_gravity.push_back(e.gravity);
  res_.energy_elastic.push_back(e.elastic());
}

void SphereSimulator::Begin(bool record_traj) {
  const SphereModel& m = model_;
  const OptionsDef& op = scene_.options;
  res_ = SphereResult();
  res_.table_crc = table_path_.empty() ? 0 : drive_.table_crc();
  res_.particles = m.n;
  res_.coils = static_cast<int>(m.coils.size());
  res_.segments = static_cast<int>(m.segs.size());
  const int nd = 3 * m.n, nc = res_.coils, ns = res_.segments;
  for (Vec* v : {&f_, &r_, &dv_, &dv1_, &vk_, &v1_, &qk_, &qb_, &vb_, &rfd_, &vfd_, &rhs_})
    v->setZero(nd);
  if (scene_.krylov) gm_.Resize(nd, 12);
  xdb_.setZero(ns);
  xd_new_.setZero(ns);
  for (Vec* v : {&F1_, &F0_, &rate_}) v->setZero(nc);
  base_.assign(m.jac.x.size(), 0.0);
  for (int p = 0; p < m.n; ++p) {
    const int* b = &m.slot_base[3 * m.blk[static_cast<size_t>(p) * m.n + p]];
    for (int c = 0; c < 3; ++c) base_[b[c] + c] = m.pmass[p];
  }
  jx_ = base_;
  jcur_ = base_;
  jalt_ = base_;
  seg_mode_.assign(ns, 0);
  ring_pairs_.clear();
  scan_.q.setZero(3 * m.n_shell);
  scan_.dmin = -1;
  ring_pairs_.reserve(static_cast<size_t>(m.n_shell) * (m.n_shell - 1) / 2);
  stick_mode_.assign(m.n_shell, 0);
  have_factor_ = false;
  if (!analyzed_) {
    ldl_.Analyze(m.jac);
    analyzed_ = true;
  }
  s_ = InitialSphereState(m);
  s_.q_prev = s_.q, s_.v_prev = s_.v, s_.xd_prev = s_.xd;  // sized once: steps allocate nothing
  for (SphereState& b : backup_) b = s_;
  before_ = s_;
  acc_.setZero(nd);
  qpred_.setZero(nd);
  have_acc_ = false;
  precond_stale_ = false;
  h_next_ = 0;
  floor_steps_ = 0;
  record_ = record_traj;
  started_ = stopped_ = false;
  next_frame_ = 0;
  clearance_max_ = zmax_ = -1e9;
  penetration_steps_ = 0;
  worst_correction_ = 0;
  res_.traj_cols = 1 + nd;
  res_.energy_t.reserve(static_cast<size_t>(scene_.drive.duration / 0.01) + 4);
  for (auto* v : {&res_.energy_kinetic, &res_.energy_gravity, &res_.energy_elastic})
    v->reserve(res_.energy_t.capacity());
  if (record_traj)
    res_.traj.reserve(
        (static_cast<size_t>((scene_.drive.settle + scene_.drive.duration) / op.traj_interval) +
         4) *
        (1 + nd));
  Record();
  t0_ = std::chrono::steady_clock::now();
  c0_ = std::clock();
  if (scene_.drive.settle > 0.0) {
    std::array<double, SMA_MAX_CHANNELS> off{};
    Advance(scene_.drive.settle, off, false);
  }
  started_ = true;
  com0_ = Com(m, s_.q);
  zmax_ = com0_.z();
  rot0_ = BodyRotation(m, s_.q);
  res_.start = CurrentPose();
}

bool SphereSimulator::Advance(double dur, const std::array<double, SMA_MAX_CHANNELS>& on,
                              bool step_start) {
  const SphereModel& m = model_;
  const OptionsDef& op = scene_.options;
  const int nc = res_.coils;
  if (stopped_ || dur <= 0) return !stopped_;
  drag_ = started_ ? 0.0 : op.settle_drag;
  if (started_ && step_start) SampleEnergy();
  for (int c = 0; c < nc; ++c) {
    const int ch = m.coils[c].channel;
    const double u = ch >= 0 ? on[ch] : 0.0;
    F0_[c] = s_.force[c];
    rate_[c] = m.cp.d_on * u - m.cp.d_off * (1.0 - u);
  }
  const double t_iv = s_.t;
  if (scene_.step_tol > 0.0)
    StepsAdaptive(dur, t_iv);
  else
    StepsFixed(dur, t_iv);
  ForceAt(dur, s_.force);
  for (int c = 0; c < nc; ++c)
    res_.max_coil_force_mN = std::max(res_.max_coil_force_mN, 1e3 * s_.force[c]);
  return !stopped_;
}

void SphereSimulator::StepsFixed(double dur, double t_iv) {
  const int nsteps = std::max(1, static_cast<int>(std::ceil(dur / scene_.options.dt - 1e-9)));
  const double h = dur / nsteps;
  for (int k = 0; k < nsteps; ++k) {
    tau_ = k * h;
    const bool ok = StepSplit(h, 0);
    s_.t = t_iv + (k + 1) * h;
    if (!AfterStep(ok, h)) break;
  }
}

// Step-length control: a step is kept when the shell points land within step_tol of an
// explicit prediction from the last step (q + h v + h^2/2 a, a the last step's mean
// acceleration). That distance estimates the local error of both integrators (implicit Euler's
// h^2/2 a exactly; BDF2's about 8/7 of it for smooth motion), and it is large across contact
// and slip events, where the steps then shorten. Lengths change only by a factor of 1.5 or more,
// so that a factor serves several steps (the reuse needs the same h within 5 %).
void SphereSimulator::StepsAdaptive(double dur, double t_iv) {
  const SphereModel& m = model_;
  const OptionsDef& op = scene_.options;
  const double tol = scene_.step_tol, hmin = std::min(scene_.dt_min, op.dt);
  const int order = scene_.bdf2 ? 2 : 1;
  if (h_next_ <= 0) h_next_ = op.dt;
  double done = 0;
  while (dur - done > 1e-12) {
    const double rem = dur - done, hc = std::min(h_next_, op.dt);
    double h = hc;
    if (rem <= 1.2 * h)
      h = rem;  // the interval's end: one step, or two even ones, rather than a sliver
    else if (rem < 2 * h)
      h = 0.5 * rem;
    tau_ = done;
    before_ = s_;  // same sizes: no allocation
    for (int d = 0; d < 3 * m.n_shell; ++d)
      qpred_[d] = before_.q[d] + h * before_.v[d] + (have_acc_ ? 0.5 * h * h * acc_[d] : 0.0);
    // Newton may give up early on a step the error test would refuse (see StepImplicit);
    // not at the shortest step, which is kept whatever its error.
    abort_tol_ = scene_.step_abort && h > hmin * 1.0001 ? tol : 0.0;
    abort_e_ = 0;
    const bool ok = StepImplicit(h);
    abort_tol_ = 0;
    double e = abort_e_;
    if (e == 0)
      for (int d = 0; d < 3 * m.n_shell; ++d) e = std::max(e, std::fabs(s_.q[d] - qpred_[d]));
    const double fac = e > 0 ? 0.9 * std::pow(tol / e, 1.0 / (order + 1)) : 2.0;
    if ((!ok || e > tol) && h > hmin * 1.0001) {
      s_ = before_;
      ++res_.step_rejects;
      res_.step_aborts += abort_e_ > 0;
      h_next_ = std::max(hmin, h * (ok || abort_e_ > 0 ? std::clamp(fac, 0.2, 0.7) : 0.25));
      continue;
    }
    if (e > tol) ++floor_steps_;
    for (int d = 0; d < 3 * m.n; ++d) acc_[d] = (s_.v[d] - before_.v[d]) / h;
    have_acc_ = true;
    done = rem - h <= 1e-12 ? dur : done + h;
    s_.t = t_iv + done;
    const double grow = h * std::min(fac, 2.0);
    if (grow >= 1.5 * hc) h_next_ = std::min(op.dt, grow);
    if (!AfterStep(ok, h)) break;
  }
}

bool SphereSimulator::AfterStep(bool ok, double h) {
  const SphereModel& m = model_;
  const OptionsDef& op = scene_.options;
  ++res_.steps;
  res_.dt_smallest = res_.steps == 1 ? h : std::min(res_.dt_smallest, h);
  res_.dt_largest = std::max(res_.dt_largest, h);
  if (!ok) {
    ++res_.newton_fail;
    worst_correction_ = std::max(worst_correction_, last_correction_);
  }
  for (size_t g = 0; g < m.segs.size(); ++g) {
    if (m.cp.stop_lo && s_.xd[g] < 0.0) s_.xd[g] = 0.0;
    if (m.cp.stop_hi && s_.xd[g] > m.segs[g].xd0) s_.xd[g] = m.segs[g].xd0;
  }
  SphereUpdateAnchors(m, s_.q, s_.v, s_.anchors);
  SphereUpdateHingeAngles(m, s_);
  if (!s_.q.allFinite() || !s_.v.allFinite()) {
    res_.valid = false;
    res_.warnings.push_back("NaN in the state at t = " + Fmt(s_.t) + " s: run stopped");
    stopped_ = true;
    return false;
  }
  const double vmax = s_.v.lpNorm<Eigen::Infinity>();
  if (vmax > op.max_speed) {
    res_.valid = false;
    res_.warnings.push_back("blow-up: a particle reached " + Fmt(vmax) + " m/s at t = " +
                            Fmt(s_.t) + " s (limit " + Fmt(op.max_speed) + " m/s): run stopped");
    stopped_ = true;
    return false;
  }
  double clearance = 1e9;
  for (int p = 0; p < m.n_shell; ++p) clearance = std::min(clearance, Gap(m, P3(s_.q, p)));
  res_.max_penetration_mm = std::max(res_.max_penetration_mm, -1e3 * clearance);
  res_.min_hub_distance_mm = std::min(res_.min_hub_distance_mm, 1e3 * MinHubDistance(m, s_.q));
  if (started_) {  // from this step's contact candidates (all pairs when contact.rings is off)
    double g = 1e30;
    if (m.selfc.rings) {
      for (const auto& pr : ring_pairs_)
        g = std::min(g, (P3(s_.q, pr.first) - P3(s_.q, pr.second)).norm());
    } else {
      g = MinRingGap(m, s_.q);
    }
    res_.min_ring_gap_mm = std::min(res_.min_ring_gap_mm, 1e3 * g);
  }
  if (-clearance > op.max_penetration) ++penetration_steps_;
  if (started_) {
    clearance_max_ = std::max(clearance_max_, clearance);
    zmax_ = std::max(zmax_, Com(m, s_.q).z());
  }
  Record();
  return true;
}

SphereResult SphereSimulator::Run(bool record_traj) {
  Begin(record_traj);
  drive_.Start();
  const double t_end = scene_.drive.settle + scene_.drive.duration;
  DriveInterval pending;
  bool have_pending = false;
  while (!stopped_ && s_.t < t_end - 1e-12) {
    DriveInterval iv = have_pending ? pending : drive_.Next();
    have_pending = false;
    while (s_.t + iv.duration < t_end - 1e-12) {
      DriveInterval nx = drive_.Next();
      if (nx.on == iv.on && !nx.step_start) {
        iv.duration += nx.duration;
      } else {
        pending = nx;
        have_pending = true;
        break;
      }
    }
    const double dur = std::min(iv.duration, t_end - s_.t);
    if (dur <= 0) break;
    Advance(dur, iv.on, iv.step_start);
  }
  return Finish();
}

SphereResult SphereSimulator::Finish() {
  const SphereModel& m = model_;
  const OptionsDef& op = scene_.options;
  res_.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  res_.cpu_s = static_cast<double>(std::clock() - c0_) / CLOCKS_PER_SEC;
  SampleEnergy();
  if (!table_path_.empty())
    for (auto& w : drive_.TakeWarnings()) res_.warnings.push_back(w);
  if (res_.newton_fail)
    res_.warnings.push_back("Newton did not converge to options.newton_tol in " +
                            std::to_string(res_.newton_fail) + " of " + std::to_string(res_.steps) +
                            " steps (largest correction left " + Fmt(1e6 * worst_correction_) +
                            " um)");
  if (floor_steps_)
    res_.warnings.push_back("options.step_tol not met at options.dt_min (" +
                            Fmt(1e3 * std::min(scene_.dt_min, op.dt)) + " ms) in " +
                            std::to_string(floor_steps_) + " steps");
  if (penetration_steps_)
    res_.warnings.push_back("penetration beyond " + Fmt(1e3 * op.max_penetration) + " mm in " +
                            std::to_string(penetration_steps_) + " steps (max " +
                            Fmt(res_.max_penetration_mm) + " mm)");
  res_.sim_s = s_.t - scene_.drive.settle;
  const Vec3 c1 = Com(m, s_.q);
  const Vec3 dc = c1 - com0_;
  for (int a = 0; a < 3; ++a) {
    res_.com_start[a] = com0_[a];
    res_.com_end[a] = c1[a];
    res_.disp_mm[a] = 1e3 * dc[a];
  }
  res_.distance_mm = 1e3 * dc.x();
  res_.horizontal_mm = 1e3 * std::hypot(dc.x(), dc.y());
  res_.climb_mm = 1e3 * dc.dot(m.gt1);
  res_.rise_mm = 1e3 * dc.z();
  res_.jump_height_mm = 1e3 * std::max(0.0, zmax_ - com0_.z());
  res_.clearance_mm = 1e3 * std::max(0.0, clearance_max_);
  res_.end = CurrentPose();
  Eigen::AngleAxisd rel(BodyRotation(m, s_.q) * rot0_.transpose());
  res_.rotation_deg = rel.angle() * 180.0 / M_PI;
  res_.coil_len_end.clear();
  res_.coil_len_natural.clear();
  for (const SphereCoil& c : m.coils) {
    double len = 0;
    for (int g = c.seg0; g < c.seg0 + c.nseg; ++g)
      len += (P3(s_.q, m.segs[g].j) - P3(s_.q, m.segs[g].i)).norm();
    res_.coil_len_end.push_back(len);
    res_.coil_len_natural.push_back(c.length);
  }
  if (!res_.valid)
    res_.warnings.push_back("metrics are not results: the run was stopped by numerical trouble");
  return res_;
}

bool SphereSimulator::StepImplicit(double h_step) {
  const SphereModel& m = model_;
  const OptionsDef& op = scene_.options;
  const int nd = 3 * m.n;
  SphereState& s = s_;
  ForceAt(tau_ + h_step, F1_);
  // Base state and effective step: implicit Euler solves M (v - v_n) = h f(q_n + h v, v) (and
  // each coil dashpot from xd_n). Variable-step BDF2 (options.integrator = "bdf2") is the same
  // solve with the base y^ = ((1 + w)^2 y_n - w^2 y_n-1) / (1 + 2 w) for q, v and xd and the
  // step h (1 + w) / (1 + 2 w), w = h / h_n-1; it falls back to implicit Euler for the first
  // step and when w > 2.4 (variable-step BDF2 is zero-stable for w < 1 + sqrt 2).
  double h = h_step;
  const Vec* qb = &s.q;
  const Vec* vb = &s.v;
  const Vec* xdb = &s.xd;
  const double w = s.h_prev > 0 ? h_step / s.h_prev : 0.0;
  if (scene_.bdf2 && w > 0 && w < 2.4) {
    const double a = (1 + w) * (1 + w) / (1 + 2 * w), b = w * w / (1 + 2 * w);
    qb_ = a * s.q - b * s.q_prev;
    vb_ = a * s.v - b * s.v_prev;
    xdb_ = a * s.xd - b * s.xd_prev;
    qb = &qb_, vb = &vb_, xdb = &xdb_;
    h = h_step * (1 + w) / (1 + 2 * w);
  }
  SphereForceOut out;
  out.f = &f_;
  out.xd_new = &xd_new_;
  out.h = h;
  out.drag = drag_;
  out.seg_mode = &seg_mode_;
  out.stick_mode = &stick_mode_;
  SelfContactCandidates(m, s.q, s.v, h, scan_, ring_pairs_);
  out.ring_pairs = &ring_pairs_;
  out.theta_ref = &s.theta;
  // r(v) = M (v - v^) - h f(q^ + h v, v); with `jac` also its Jacobian (into jx_).
  auto eval = [&](const Vec& v, Vec& r, bool jac) {
    qk_ = *qb + h * v;
    out.jac = jac ? &jx_ : nullptr;
    if (jac) std::copy(base_.begin(), base_.end(), jx_.begin());
    SphereForces(m, qk_, v, *xdb, F1_, s.anchors, op.friction, out);
    ++res_.force_evals;
    for (int d = 0; d < nd; ++d) r[d] = m.mass[d] * (v[d] - (*vb)[d]) - h * f_[d];
    return r.norm();
  };
  Csc& J = const_cast<Csc&>(m.jac);
  auto factor = [&](std::vector<double>& values) {
    J.x.swap(values);
    bool ok = ldl_.Factor(J);
    J.x.swap(values);
    ++res_.factorizations;
    return ok;
  };
  // Newton-Krylov (options.krylov): J z = (r(v + e z) - r(v)) / e on the branches of v (frozen),
  // the exact Jacobian's product, where the assembled one is symmetric and leaves out the
  // non-symmetric terms (friction against the normal force, the coil dashpots' turning); its
  // factor only preconditions, so it may be from an earlier iterate or step.
  auto matvec = [&](const auto& z, Vec& jz) {
    const double nz = z.norm();
    if (!(nz > 0.0)) {
      jz.setZero();
      return;
    }
    const double e = 1.5e-8 * (1.0 + vk_.norm()) / nz;
    const bool fr = out.freeze;
    const uint64_t md = out.modes;
    out.freeze = true;
    vfd_ = vk_ + e * z;
    eval(vfd_, rfd_, false);
    out.freeze = fr;
    out.modes = md;
    jz = (rfd_ - r_) / e;
  };
  auto precond = [&](const auto& in, auto&& outv) {
    outv = in;
    ldl_.Solve(outv.data());
  };
  bool krylov_ok = true;
  auto direction = [&]() {
    if (scene_.krylov) {
      rhs_ = -r_;
      const GmresResult g = Gmres(matvec, precond, rhs_, dv_, scene_.krylov_tol, gm_);
      res_.krylov_iters += g.iterations;
      krylov_ok = g.converged;
      // Many iterations: the factor no longer resembles J; a new one pays from the next
      // iteration on (a factorisation costs about 7 GMRES iterations here). The default 4
      // against 2 on the transition (BDF2, adaptive): 1578 factorisations instead of 2661 and
      // 23212 GMRES iterations instead of 18628, 18 % less CPU (bench/twin_sphere.py --only wp).
      if (g.iterations > scene_.krylov_refactor) precond_stale_ = true;
      return dv_.allFinite();
    }
    for (int d = 0; d < nd; ++d) dv_[d] = -r_[d];
    ldl_.Solve(dv_.data());
    return dv_.allFinite();
  };
  // The planar twin's modified Newton (integrators.cpp): factor reused while no non-smooth
  // branch changes, branch prediction at kinks, backtracking on |r|, frozen branches late.
  // Across steps the factor is kept while the branches stay and the step length is about the
  // same, for at most scene.jacobian_reuse steps (the quasi-static phases of a crawl barely
  // change the Jacobian); a Newton iteration that contracts poorly refactorises at once.
  // With Krylov directions the factor is only a preconditioner: kept while GMRES converges.
  const bool reuse = have_factor_ && (scene_.krylov || (factor_age_ < scene_.jacobian_reuse &&
                                                        std::fabs(h / factor_h_ - 1.0) < 0.05));
  vk_ = s.v;
  out.freeze = false;
  double rnorm = eval(vk_, r_, !reuse);
  bool jcur_valid = !reuse;
  if (!reuse) jcur_.swap(jx_);
  uint64_t cur_modes = out.modes, factored_modes = reuse ? factor_modes_ : 0;
  auto keep = [&](uint64_t modes) {
    have_factor_ = true;
    factor_modes_ = modes;
    factor_h_ = h;
    factor_age_ = 0;
  };
  auto factor_at_vk = [&]() {
    if (!jcur_valid) {
      eval(vk_, r_, true);
      jcur_.swap(jx_);
      jcur_valid = true;
    }
    factored_modes = cur_modes;
    keep(cur_modes);
    return factor(jcur_);
  };
  double prev_step = 1e300;
  bool converged = false;
  double rn = 0.0;
  auto trial = [&](double alpha) {
    v1_ = vk_ + alpha * dv_;
    rn = eval(v1_, dv1_, false);
    return rn < (1.0 - 1e-4 * alpha) * rnorm;
  };
  for (int it = 0; it < op.newton_max_iter; ++it) {
    ++res_.newton_iters;
    out.freeze = it + 1 >= op.newton_freeze;
    bool fresh = false;
    if ((it == 0 && !reuse) || precond_stale_ ||
        (!scene_.krylov && scene_.refactor_on_branch && cur_modes != factored_modes)) {
      precond_stale_ = false;
      if (!factor_at_vk()) return false;
      fresh = true;
    }
    if (!direction()) return false;
    if (scene_.krylov && !krylov_ok && !fresh) {  // the preconditioner is too stale: renew it
      if (!factor_at_vk()) return false;
      fresh = true;
      if (!direction()) return false;
    }
    double step = h * dv_.lpNorm<Eigen::Infinity>();
    if (!scene_.krylov && !fresh && step > 0.25 * prev_step &&
        step > op.newton_tol) {  // stale factor: slow
      if (!factor_at_vk()) return false;
      if (!direction()) return false;
      step = h * dv_.lpNorm<Eigen::Infinity>();
      fresh = true;
    }
    prev_step = step;
    if (it > 0 && step <= op.newton_tol) {
      vk_ += dv_;
      converged = true;
      break;
    }
    bool ok = trial(1.0);
    if (!ok && !fresh && !scene_.krylov) {
      if (!factor_at_vk()) return false;
      if (!direction()) return false;
      step = h * dv_.lpNorm<Eigen::Infinity>();
      ok = trial(1.0);
    }
    if (!ok && out.modes != cur_modes && !scene_.krylov) {
      uint64_t alt_modes = out.modes;
      eval(v1_, dv1_, true);
      jalt_.swap(jx_);
      if (!factor(jalt_)) return false;
      factored_modes = alt_modes;
      keep(alt_modes);
      if (!direction()) return false;
      step = h * dv_.lpNorm<Eigen::Infinity>();
      ok = trial(1.0);
    }
    double alpha = 1.0;
    for (int ls = 0; !ok && ls < op.newton_linesearch; ++ls) {
      alpha *= 0.5;
      ok = trial(alpha);
    }
    vk_ = v1_;
    r_ = dv1_;
    jcur_valid = false;
    cur_modes = out.modes;
    rnorm = rn;
    last_correction_ = step;
    if (ok && step <= op.newton_tol) {
      converged = true;
      break;
    }
    // Adaptive steps: an iterate farther from the prediction than step_tol by more than the
    // correction just made will not come back within it (Newton's later corrections are
    // smaller), so the step is refused now rather than after converging. On the transition
    // this saves 12 % of the Newton iterations and residual evaluations (6398 -> 5662, 33315 ->
    // 29291; options.step_abort = false turns it off).
    if (abort_tol_ > 0) {
      double ek = 0;
      for (int d = 0; d < 3 * m.n_shell; ++d)
        ek = std::max(ek, std::fabs((*qb)[d] + h * vk_[d] - qpred_[d]));
      if (ek > abort_tol_ + step) {
        abort_e_ = ek;
        return false;
      }
    }
  }
  ++factor_age_;
  // Dashpot lengths consistent with the accepted end-of-step state.
  out.jac = nullptr;
  qk_ = *qb + h * vk_;
  SphereForces(m, qk_, vk_, *xdb, F1_, s.anchors, op.friction, out);
  if (scene_.bdf2) {
    s.q_prev = s.q;
    s.v_prev = s.v;
    s.xd_prev = s.xd;
    s.h_prev = h_step;
  }
  s.v = vk_;
  s.q = qk_;
  s.xd = xd_new_;
  return converged;
}

bool SphereSimulator::StepSplit(double h, int depth) {
  const SphereModel& m = model_;
  SphereState& b = backup_[depth];
  b.q = s_.q;
  b.v = s_.v;
  b.xd = s_.xd;
  b.anchors = s_.anchors;
  b.theta = s_.theta;
  if (scene_.bdf2) {
    b.q_prev = s_.q_prev;
    b.v_prev = s_.v_prev;
    b.xd_prev = s_.xd_prev;
    b.h_prev = s_.h_prev;
  }
  if (StepImplicit(h)) return true;
  if (depth >= scene_.options.newton_split || depth + 1 >= 8) return false;
  ++res_.step_splits;
  s_.q = b.q;
  s_.v = b.v;
  s_.xd = b.xd;
  s_.anchors = b.anchors;
  s_.theta = b.theta;
  if (scene_.bdf2) {
    s_.q_prev = b.q_prev;
    s_.v_prev = b.v_prev;
    s_.xd_prev = b.xd_prev;
    s_.h_prev = b.h_prev;
  }
  const double tau0 = tau_;
  bool ok = StepSplit(0.5 * h, depth + 1);
  for (size_t g = 0; g < m.segs.size(); ++g) {
    const int k = static_cast<int>(g);
    if (m.cp.stop_lo && s_.xd[k] < 0.0) s_.xd[k] = 0.0;
    if (m.cp.stop_hi && s_.xd[k] > m.segs[g].xd0) s_.xd[k] = m.segs[g].xd0;
  }
  SphereUpdateAnchors(m, s_.q, s_.v, s_.anchors);
  SphereUpdateHingeAngles(m, s_);
  tau_ = tau0 + 0.5 * h;
  ok = StepSplit(0.5 * h, depth + 1) && ok;
  tau_ = tau0;
  return ok;
}

}  // namespace sphere
}  // namespace smatwin
