// Scene definition: the plain-data description a scene file is read into (SI units inside).
#pragma once

#include <string>
#include <vector>

namespace smatwin {

// Rubber or spring-steel shell: a closed chain of particles on a circle (paper section 3.1).
struct ShellDef {
  int particles = 32;        // count, P0 at the bottom, counter-clockwise
  double radius = 0.020;     // m
  double mass = 2.5e-3;      // kg, whole shell (0.078 g per particle)
  double k_stretch = 500.0;  // N/m, Voigt spring between neighbours
  double b_stretch = 0.1;    // N*s/m, Voigt dashpot between neighbours
  double k_bend = 0.0015;    // N*m/rad, E = 1/2 k_bend (theta - theta_rest)^2 at each joint
  double b_bend = 0.0;       // N*m*s/rad, bending loss (not in the paper; option, default off)
};

// How a cold coil's dashpot behaves (model-notes section 3.3): hold = eq. (4) as printed
// (slides under compression, under tension only above B); free = slides both ways; recover =
// re-extends under any tension, holds under compression (no creep).
enum class ColdMode { kHold, kFree, kRecover };
// Where the active force F of eq. (5) acts (model-notes 3.3): across the whole three-element
// segment, or inside its dashpot branch (then x_v^init bounds the contraction).
enum class ActiveForce { kParallel, kDashpot };

// SMA coils (three-element model with slider, eq. 1-5), identical for all coils.
struct CoilDef {
  int segments = 3;  // three-element segments per coil (4 particles: shell, 2 inner, centre)
  double inner_mass = 0.05e-3;  // kg per inner particle
  double centre_mass = 0.3e-3;  // kg, the shared centre particle
  double k = 50.0;              // N/m per segment, Voigt spring
  double b = 0.1;               // N*s/m per segment, Voigt dashpot
  double c = 10.0;              // N*s/m per segment, series dashpot
  double k_memory = 50.0;       // N/m per segment, cold coil pull back to x_d^init (cold = recover)
  double slider_limit = 0.0625;  // N, B of eq. (4): 62.5 mN reading (62.5 N is the literal one)
  double max_contraction = 0.5;  // fraction of a segment's length held by the series dashpot
  bool contraction_stop = true;  // series dashpot length >= 0 (x_v^init sets max contraction)
  bool extension_stop = true;    // series dashpot length <= its natural length
  ColdMode cold = ColdMode::kRecover;
  ActiveForce active = ActiveForce::kDashpot;  // kParallel lets a coil collapse at 600 mN
  double d_on = 0.150;                         // N/s, eq. (5) contraction force rate
  double d_off = 0.150;                        // N/s, eq. (5) relaxation force rate
  double f_max = 0.150;                        // N, eq. (5) maximum active force
  std::string labels = "ABCDEFGH";             // spoke coils, label i attaches at P(i*particles/8)
  std::string chord = "auto";  // coil I between the shell ends of B and H: auto|on|off
};

// Terrain: a base slope plus an optional piecewise-linear height profile on top.
enum class TerrainKind { kFlat, kSlope, kStep, kRough };
struct TerrainDef {
  TerrainKind kind = TerrainKind::kFlat;
  double slope = 0.0;           // rad, rising toward +x
  double step_x = 0.030;        // m, x of the step edge (step terrain)
  double step_height = 0.005;   // m
  double step_width = 0.001;    // m, horizontal extent of the step face (a steep ramp)
  std::vector<double> profile;  // m, heights at x = profile_x0 + i * profile_dx (rough)
  double profile_x0 = -0.05;    // m
  double profile_dx = 0.005;    // m
  double k = 1000.0;            // N/m, Voigt normal spring (k_terrain)
  double b = 1.0;               // N*s/m, Voigt normal dashpot (b_terrain)
  double mu_static = 0.5;
  double mu_kinetic = 0.3;
  double k_tangent = 1000.0;  // N/m, stick spring to the contact anchor
  double b_tangent = 1.0;     // N*s/m, stick dashpot
  double smooth = 1e-5;       // m, C1 onset of the normal force (0: the paper's kink)
};

// The table and pattern to play, and when.
struct DriveDef {
  std::string table;    // path of a compiled v1 table (.bin), relative to the scene or tables dir
  std::string pattern;  // pattern name in the table
  double settle = 1.0;  // s, at rest on the ground (with options.settle_drag) before the pattern
  double duration = 10.0;  // s, simulated time from pattern start (metrics window)
};

enum class Integrator { kSymplecticEuler, kRk4, kImplicitEuler };
// full: everything; pwm_average: PWM replaced by its mean force rate per period;
// lumped: massless inner coil particles (one element per coil, internal state kept).
enum class Fidelity { kFull, kPwmAverage, kLumped };
// How the shell's edge lengths are treated: spring = the Voigt element k_stretch/b_stretch in
// the forces (the paper's model; stiff for steel); constraint = edge lengths held at their
// rest lengths by projection after every step (positions onto the constraint manifold, then
// velocities onto its tangent), k_stretch and b_stretch unused (docs/model-steel.md).
enum class StretchMode { kSpring, kConstraint };

struct OptionsDef {
  Integrator integrator = Integrator::kImplicitEuler;
  double dt = 2e-3;          // s
  double newton_tol = 1e-7;  // m, largest position correction h*|dv| accepted as converged
  int newton_max_iter = 10;
  int newton_linesearch = 4;  // at most this many step halvings per Newton iteration
  int newton_freeze = 6;      // from this iteration on, non-smooth branches are frozen
  bool exact_hessian = true;  // false: Gauss-Newton bending, tension-only geometric stiffness
  int newton_refactor = 0;    // refactorise every N iterations (0: only when a branch changes)
  int newton_split = 2;       // halve a step where Newton fails, at most this deep
  Fidelity fidelity = Fidelity::kFull;
  double gravity = 9.81;  // m/s^2, along -y
  bool friction = true;
  bool guard = true;               // apply the board's run-time guard (sma_limits) to the player
  double max_penetration = 0.005;  // m, deeper contact is reported
  double max_speed = 20.0;         // m/s, faster particles mean numerical blow-up: stop
  double traj_interval = 0.01;     // s, trajectory sampling
  double settle_drag = 20.0;       // 1/s, viscous drag during drive.settle only (reaches rest)
  StretchMode stretch = StretchMode::kSpring;  // spring (default, the paper's) or constraint
  double constraint_tol = 1e-9;                // m, largest edge length error the projection leaves
  int constraint_max_iter = 50;  // Newton iterations of the position projection per step
  // m: implicit Euler with the constraint: edge errors below this after Newton skip the
  // step-metric correction (the mass-weighted projection alone fixes them); 0: always correct
  double constraint_correction = 1e-7;
};

// Initial placement and perturbations (for ensembles).
struct InitDef {
  double x = 0.0;      // m, centre x
  double angle = 0.0;  // rad, ring rotation (positive: counter-clockwise)
  double lift = 0.0;   // m, gap between the lowest particle and the ground (< 0: pressed in)
};

struct SceneDef {
  std::string name;
  std::string path;  // where it was read from (tables are resolved next to it)
  ShellDef shell;
  CoilDef coils;
  TerrainDef terrain;
  DriveDef drive;
  OptionsDef options;
  InitDef init;
};

// Read a scene file (strict: unknown keys, wrong units and bad values are errors that name
// the file, line and key path). Throws std::runtime_error.
SceneDef LoadScene(const std::string& path);
SceneDef ParseScene(const std::string& text, const std::string& path,
                    const std::vector<std::string>& overrides = {});
// Overrides are TOML lines "table.key = value" applied on top of the file (replacing keys).
SceneDef LoadScene(const std::string& path, const std::vector<std::string>& overrides);

// The coil law's keys ([coils] segments, masses, k, b, c, k_memory, slider_limit, stops,
// cold, active, d_on, d_off, f_max), read onto *co; shared by the planar and the sphere scenes.
class SceneReader;
void ReadCoilLaw(SceneReader& r, CoilDef* co);
// The ground's contact keys ([terrain] k, b, mu_static, mu_kinetic, k_tangent, b_tangent,
// smooth), the [drive] keys, and the run's guard and output keys ([options] gravity,
// friction, guard, max_penetration, max_speed, traj_interval, settle_drag): both scenes.
void ReadGroundContact(SceneReader& r, TerrainDef* te);
void ReadDrive(SceneReader& r, const std::string& path, DriveDef* dr);
void ReadRunOptions(SceneReader& r, OptionsDef* op);

// "1 ms" -> seconds and friends (scene_reader.cpp). `dim` is one of the dimensions there;
// *ok says whether text was a finite number, one space and a unit of that dimension.
double ParseQuantity(const std::string& text, const std::string& dim, bool* ok);

const char* IntegratorName(Integrator i);
const char* FidelityName(Fidelity f);
bool ParseIntegrator(const std::string& s, Integrator* out);
bool ParseFidelity(const std::string& s, Fidelity* out);
const char* StretchName(StretchMode s);
bool ParseStretch(const std::string& s, StretchMode* out);

}  // namespace smatwin
