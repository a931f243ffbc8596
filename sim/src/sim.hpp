// One run of a scene: drive, integrate, watch for numerical trouble, collect metrics.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <array>
#include <chrono>
#include <string>
#include <vector>

#include "drive.hpp"
#include "forces.hpp"
#include "ldl.hpp"
#include "model.hpp"

namespace smatwin {

struct EnergySample {
  double t;                          // s since pattern start
  double kinetic, gravity, elastic;  // J
};

struct RunResult {
  bool valid = true;  // false: numerical trouble stopped the run; metrics are not results
  std::vector<std::string> warnings;
  double distance_mm = 0, climb_mm = 0, rise_mm = 0, jump_height_mm = 0, clearance_mm = 0;
  double sim_s = 0, wall_s = 0;
  long steps = 0, newton_iters = 0, factorizations = 0, force_evals = 0, newton_stalls = 0;
  long step_splits = 0;  // implicit steps redone as two halves
  // Shell edge lengths: largest |length - rest| seen after any step (m), and with
  // options.stretch = constraint the projection's Newton iterations and its failures.
  double max_edge_error = 0;
  long constraint_iters = 0, constraint_failures = 0;
  int particles = 0, dofs = 0, segments = 0, coils = 0;
  bool chord = false;
  double max_penetration_mm = 0;
  double max_coil_force_mN = 0;
  std::vector<EnergySample> energy;  // at the start of every pattern step and at the end
  std::vector<double> traj;          // frames of (t, x0, y0, x1, y1, ...)
  int traj_cols = 0;
  double com_start[2] = {0, 0}, com_end[2] = {0, 0};
  std::vector<double> xd_end;  // series dashpot lengths at the end (m)
  std::vector<double> xd_natural;
  std::vector<double> coil_len_end, coil_len_natural;  // m
  std::vector<double> coil_tension_end;                // N, first segment, at the end
  uint32_t table_crc = 0;
};

// Scratch memory for the integrators, allocated once per run.
struct Workspace {
  Vec f, a, xd_rate, xd_new, vk, qk, r, dv, dv1, F, Fmid, F1;
  Vec k1q, k2q, k3q, k4q, k1v, k2v, k3v, k4v, k1x, k2x, k3x, k4x, q1, v1, x1;
  std::vector<uint8_t> seg_mode, stick_mode;
  std::vector<double> jx, jcur, jalt, base;  // Jacobian values and the mass-only baseline
  Ldl ldl;
  StretchProjector proj;  // options.stretch = constraint
  Vec tension;            // N per shell edge: the constraint's tension, carried between steps
  Vec tension_backup[8];  // per split depth, like `backup`
  // Implicit constraint correction: Y = A^-1 G^T (dofs x edges), S = G Y, its Cholesky factor.
  Eigen::MatrixXd cY, cS;
  Eigen::LLT<Eigen::MatrixXd> cLlt;
  Vec cG, cN;  // edge length errors, then the impulses; edge directions (2 per edge)
  bool analyzed = false;
  double last_correction = 0;  // m, last Newton correction of the last step
  State backup[8];             // per split depth
};

class Simulator {
 public:
  // Resolves the table (next to the scene, then in tables_dir) and compiles the model.
  Simulator(const SceneDef& scene, const std::string& tables_dir);
  // Without a table: the coils are wired to `channel_names` (a board's labels), `driven` as in
  // CompileModel. Only the incremental API below makes sense then (smatwin serve/replay).
  Simulator(const SceneDef& scene, const std::vector<std::string>& channel_names,
            const std::vector<bool>& driven);
  RunResult Run(bool record_traj);
  const Model& model() const { return model_; }
  std::string table_path() const { return table_path_; }

  // Incremental use, with the drive given from outside (Run is Begin, the table's intervals,
  // Finish): Begin places the robot and settles it (drive.settle, all off, settle drag);
  // Advance integrates `dur` seconds with channel c driven at on[c] (1 high, 0 low, or a
  // high fraction), false once numerical trouble stopped the run; Finish returns the metrics
  // since the end of the settle. drive.duration only bounds the settle here.
  void Begin(bool record_traj);
  bool Advance(double dur, const std::array<double, SMA_MAX_CHANNELS>& on, bool step_start);
  RunResult Finish();
  const State& state() const { return live_.s; }
  Vec2 CenterOfMass() const;
  const RunResult& partial() const { return live_.res; }  // warnings and counters so far

 private:
  struct Live {                   // between Begin and Finish
    double worst_correction = 0;  // m, of the steps where Newton did not converge
    RunResult res;
    State s;
    bool record_traj = false, started = false, stopped = false;
    double next_frame = 0.0, clearance_max = -1e9, ycom_max = -1e9;
    Vec2 com0 = Vec2::Zero();
    long newton_fail = 0, penetration_steps = 0;
    std::chrono::steady_clock::time_point t0;
  };
  void Record();
  void SampleEnergy();
  // Active force of every coil at time tau into the current drive interval.
  void ForceAt(double tau, Vec& out) const;
  bool StepImplicit(State& s, double h, RunResult& res);
  // StepImplicit; where Newton does not converge, the step is redone as two halves (up to
  // options.newton_split times deep).
  bool StepImplicitSplit(State& s, double h, RunResult& res, int depth);
  void StepSymplectic(State& s, double h);
  void StepRk4(State& s, double h);
  // options.stretch = constraint: project the end-of-step state onto the rest edge lengths.
  void Constrain(State& s, double h, RunResult& res);
  // Implicit Euler with the constraint: one linearised constrained correction of the Newton
  // solution vk in the metric of the step's own matrix A (impulses A^-1 G^T dL), so that stiff
  // elements (contact, coils) share the correction as the implicit step would.
  void ImplicitConstraintCorrection(const State& s, double h);
  double ExplicitLimit() const;

  SceneDef scene_;
  std::string table_path_;
  Drive drive_;
  Model model_;
  Workspace ws_;
  Vec F0_, rate_;    // per coil, at the start of the current interval
  double tau_ = 0;   // time into the current interval at the start of the step
  double drag_ = 0;  // 1/s, settle drag (0 once the pattern runs)
  Live live_;
};

std::string ResolveTable(const SceneDef& scene, const std::string& tables_dir);

}  // namespace smatwin
