// Scene of the spherical robot (three orthogonal spring-steel rings, 22 coils): plain data, SI.
#pragma once

#include <string>
#include <vector>

#include "scene.hpp"
#include "sphere/sphere_selfcontact.hpp"

namespace smatwin {
namespace sphere {

// The three great-circle rings C1 (x-y plane), C2 (z-x), C3 (y-z), a spring-steel strip each.
struct RingsDef {
  int particles = 32;         // per ring, a multiple of 8 (axial and 45-degree points)
  double radius = 0.045;      // m
  double mass = 2.348e-3;     // kg, the three strips (docs/model-sphere.md: the 5 g budget)
  double thickness = 0.1e-3;  // m, strip thickness t (radial); the width follows from the mass
  double density = 7850.0;    // kg/m^3, spring steel
  double young = 200e9;       // Pa
  double shear = 77e9;        // Pa
  double k_stretch = 1e5;     // N/m between neighbours, a penalty (< 0, "auto": E A / l, the
                              // steel's own, about 1e7; docs/model-sphere.md)
  double b_stretch = 0.0;     // N*s/m
  double b_bend = 0.0;        // N*m*s/rad, bending loss (off: steel; implicit Euler damps)
  double out_of_plane = 1.0;  // scale on the calibrated out-of-plane stiffness (0: isotropic
                              // hinge only, the failure mode the anisotropy test shows)
  // Weight of the body-axis term in each hinge's reference normal (docs/model-sphere.md,
  // "Ring bending"; 0: the local stencil alone, whose normal vanishes in jump_b's crumple).
  double normal_axis = 1.0;
};

// Placement: the octant facing the ground at the start, and a yaw about the ground normal.
struct RobotDef {
  int octant[3] = {1, 1, 1};  // S111
  double yaw = 0.0;           // rad; 0: the body x axis projects onto world +x
  double x = 0.0, y = 0.0;    // m, centre position along the ground
  double lift = 0.0;          // m, gap between the lowest particle and the ground
};

struct SphereScene {
  std::string name;
  std::string path;
  RingsDef rings;
  CoilDef coils;       // BMX200 defaults set by the reader (600 mN, 600 mN/s)
  TerrainDef terrain;  // kind flat or slope only; slope rises toward +x
  DriveDef drive;
  OptionsDef options;  // implicit_euler only; fidelity full or pwm_average
  RobotDef robot;
  SelfContactDef contact;          // [contact]: ring points against the hub
  bool refactor_on_branch = true;  // options.refactor_on_branch: new factor when a branch flips
  bool coil_slack = true;          // coils.slack: a compressed coil buckles and carries nothing
  double end_mass = 0.02933e-3;    // kg at each coil end on a ring: crimp + 1/6 of the coil wire
  bool bdf2 = false;               // options.integrator = "bdf2": variable-step BDF2 (second order)
  int jacobian_reuse = 20;         // steps an implicit factor may serve (0: refactorise every step)
  // options.step_tol (m): with it above 0 the step length adapts (options.dt is then the
  // longest step): a step whose local error indicator (the shell points' largest distance
  // from an explicit second-order prediction) exceeds it is redone shorter. 0: fixed dt.
  double step_tol = 0.0;
  double dt_min = 1e-5;  // options.dt_min (s): the shortest adaptive step
  // options.step_abort: Newton gives up on an adaptive step as soon as its iterate lies farther
  // from the prediction than step_tol plus the correction just made (the step would be refused
  // after converging); false: every step is solved to the end first.
  bool step_abort = true;
  // options.krylov: Newton directions by GMRES on the exact Jacobian-vector product (finite
  // differences of the residual), preconditioned by the LDL^T factor, which may then be stale.
  bool krylov = false;
  double krylov_tol = 1e-2;  // options.krylov_tol: GMRES's relative residual per direction
  int krylov_refactor = 4;   // options.krylov_refactor: more GMRES iterations renew the factor
};

// True when the scene file has `[robot] kind = "sphere"` (main.cpp dispatches on it). Reads
// only the TOML; throws on TOML syntax errors.
bool IsSphereSceneFile(const std::string& path, const std::vector<std::string>& overrides = {});

// Strict reader: unknown keys or tables, wrong units, values out of range are errors naming
// "file:line: key: message". Throws std::runtime_error.
SphereScene ParseSphereScene(const std::string& text, const std::string& path,
                             const std::vector<std::string>& overrides = {});
SphereScene LoadSphereScene(const std::string& path,
                            const std::vector<std::string>& overrides = {});

// "S1-11" <-> {1,-1,1}; false on a malformed label.
bool ParseOctant(const std::string& s, int out[3]);
std::string OctantName(const int o[3]);

}  // namespace sphere
}  // namespace smatwin
