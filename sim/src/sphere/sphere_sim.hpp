// One run of a sphere scene: settle, drive through the firmware's table player, implicit Euler.
#pragma once

#include <array>
#include <chrono>
#include <ctime>
#include <string>
#include <vector>

#include "drive.hpp"
#include "gmres.hpp"
#include "ldl.hpp"
#include "sphere/sphere_model.hpp"

namespace smatwin {
namespace sphere {

// Pose summary: body frame from the axial points, octant facing down, contacts.
struct Pose {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // body -> world
  Vec3 down_body = Vec3::Zero();                          // world -z in body coordinates
  int octant[3] = {1, 1, 1};
  bool three_point = false;           // resting on the three edge midpoints of that octant
  std::vector<std::string> contacts;  // coil ends (A.../axial names) touching the ground
  int contact_particles = 0;
};

struct SphereResult {
  bool valid = true;
  std::vector<std::string> warnings;
  double distance_mm = 0, horizontal_mm = 0, climb_mm = 0, rise_mm = 0, jump_height_mm = 0,
         clearance_mm = 0;
  double disp_mm[3] = {0, 0, 0};
  double com_start[3] = {0, 0, 0}, com_end[3] = {0, 0, 0};
  double sim_s = 0, wall_s = 0;
  double cpu_s = 0;  // process CPU time of the run (one core; the machine may be shared)
  long steps = 0, newton_iters = 0, factorizations = 0, force_evals = 0, step_splits = 0,
       newton_fail = 0;
  long step_rejects = 0;  // adaptive steps (options.step_tol) redone shorter
  long step_aborts = 0;   // of those, refused before Newton converged (too far already)
  long krylov_iters = 0;  // GMRES iterations (options.krylov), each one residual evaluation
  double dt_smallest = 0, dt_largest = 0;  // s, the shortest and longest step taken
  int particles = 0, coils = 0, segments = 0;
  double max_penetration_mm = 0, max_coil_force_mN = 0;
  double min_hub_distance_mm = 1e9;  // closest any ring point came to the centre particle
  double min_ring_gap_mm = 1e9;      // closest two ring points (not ring neighbours) came
  Pose start, end;
  double rotation_deg = 0;  // rotation of the body from the pattern start to the end
  std::vector<double> coil_len_end, coil_len_natural;
  std::vector<double> energy_t, energy_kinetic, energy_gravity, energy_elastic;
  std::vector<double> traj;
  int traj_cols = 0;
  uint32_t table_crc = 0;
};

class SphereSimulator {
 public:
  // With a table (resolved next to the scene, then in tables_dir): Run plays it.
  SphereSimulator(const SphereScene& scene, const std::string& tables_dir);
  // Without: coils wired to `channel_names` (a board's), only Begin/Advance/Finish.
  SphereSimulator(const SphereScene& scene, const std::vector<std::string>& channel_names,
                  const std::vector<bool>& driven);
  SphereResult Run(bool record_traj);

  void Begin(bool record_traj);
  bool Advance(double dur, const std::array<double, SMA_MAX_CHANNELS>& on, bool step_start);
  SphereResult Finish();

  const SphereModel& model() const { return model_; }
  const SphereState& state() const { return s_; }
  std::string table_path() const { return table_path_; }
  Vec3 CenterOfMass() const;
  Pose CurrentPose() const;
  const SphereResult& partial() const { return res_; }

 private:
  bool StepImplicit(double h);
  bool StepSplit(double h, int depth);
  // The steps of one drive interval of `dur` s from t_iv: fixed (options.dt, halved where
  // Newton fails) or adaptive (options.step_tol).
  void StepsFixed(double dur, double t_iv);
  void StepsAdaptive(double dur, double t_iv);
  // Bookkeeping after an accepted step ending at s_.t: stops, anchors, guards, metrics.
  // False when the run was stopped (NaN, blow-up).
  bool AfterStep(bool converged, double h);
  void ForceAt(double tau, Vec& out) const;
  void Record();
  void SampleEnergy();

  SphereScene scene_;
  std::string table_path_;
  Drive drive_;
  SphereModel model_;
  SphereState s_;
  SphereResult res_;
  // workspace, allocated in Begin
  Vec f_, r_, dv_, dv1_, vk_, v1_, qk_, xd_new_, F1_, F0_, rate_, qb_, vb_, xdb_;
  std::vector<uint8_t> seg_mode_, stick_mode_;
  std::vector<std::pair<int, int>> ring_pairs_;  // contact candidates of the current step
  ContactScan scan_;
  std::vector<double> jx_, jcur_, jalt_, base_;
  BlockLdl<3> ldl_;  // 3x3 blocks: a particle's coordinates
  bool analyzed_ = false;
  bool have_factor_ = false;  // ldl_ holds a factor from an earlier step (jacobian_reuse)
  uint64_t factor_modes_ = 0;
  double factor_h_ = 0;
  int factor_age_ = 0;
  SphereState backup_[8];
  SphereState before_;   // the state an adaptive step started from (restored on reject)
  Vec rfd_, vfd_, rhs_;  // Newton-Krylov (options.krylov): J-vector products
  GmresWork gm_;
  bool precond_stale_ = false;  // GMRES needed many iterations: refactorise at the next one
  Vec acc_, qpred_;             // acceleration of the last accepted step, for the predictor
  bool have_acc_ = false;
  // Early rejection in adaptive stepping: with abort_tol_ > 0, Newton gives up on a step whose
  // iterate already lies farther than abort_tol_ plus its last correction from qpred_, and
  // leaves that distance in abort_e_ (0: not given up).
  double abort_tol_ = 0, abort_e_ = 0;
  double h_next_ = 0;     // the adaptive controller's next step length
  long floor_steps_ = 0;  // adaptive steps accepted at dt_min above step_tol
  double last_correction_ = 0, worst_correction_ = 0;
  double tau_ = 0, drag_ = 0;
  bool record_ = false, started_ = false, stopped_ = false;
  double next_frame_ = 0, clearance_max_ = -1e9, zmax_ = -1e9;
  Vec3 com0_ = Vec3::Zero();
  Mat3 rot0_ = Mat3::Identity();
  long penetration_steps_ = 0;
  std::chrono::steady_clock::time_point t0_;
  std::clock_t c0_ = 0;
};

}  // namespace sphere
}  // namespace smatwin
