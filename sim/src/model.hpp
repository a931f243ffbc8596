// Static model compiled once from a scene, and the dynamic state that steps change.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ldl.hpp"
#include "scene.hpp"

namespace smatwin {

using Vec = Eigen::VectorXd;
using Vec2 = Eigen::Vector2d;

struct Spring {  // shell stretching, Voigt
  int i, j;
  double rest;
};
struct Bend {  // shell bending at joint j between i and k
  int i, j, k;
  double rest;  // rad, signed turn angle of the circle (2*pi/n)
};
struct CoilSeg {  // one three-element segment of a coil chain
  int i, j;       // particles (i toward the shell)
  int coil;
  double xv0;  // m, natural length of the Voigt element (x_v^init)
  double xd0;  // m, natural length of the series dashpot (x_d^init)
};
struct Coil {
  char label;
  int channel;  // table channel driving it, -1 if none
  int seg0, nseg;
  double length;  // m, natural length
};

// Local terrain at an x: height, unit normal and tangent of the surface there.
struct TerrainSample {
  double h;
  Vec2 n, t;
};

class Terrain {
 public:
  void Build(const TerrainDef& def);
  TerrainSample At(double x) const;
  const TerrainDef& def() const { return def_; }

 private:
  TerrainDef def_;
  double tan_slope_ = 0.0;
  std::vector<double> xs_, hs_;  // piecewise-linear profile added to the slope
};

struct CoilParams {  // per segment, after fidelity reduction
  double k, b, c, slider, d_on, d_off, f_max, k_memory;
  bool stop_lo, stop_hi;
  ColdMode cold;
  bool active_in_dashpot;  // F in the dashpot branch (true) or across the segment
};

struct Model {
  SceneDef scene;
  int n = 0;        // particles
  int n_shell = 0;  // particles 0..n_shell-1 form the shell
  int centre = -1;  // centre particle index
  Vec mass;         // per DOF (2n)
  Vec inv_mass;
  std::vector<Spring> springs;
  std::vector<Bend> bends;
  std::vector<CoilSeg> segs;
  std::vector<Coil> coils;
  CoilParams cp;
  double k_stretch, b_stretch, k_bend, b_bend;
  Terrain terrain;
  Vec q0;  // initial positions
  double gravity;
  int channel_count = 0;
  bool has_chord = false;
  bool exact_hessian = true;  // full bending and geometric stiffness in the Jacobian
  // options.stretch = constraint: no stretch spring in the forces; the integrators project
  // the shell onto its rest edge lengths after every step instead.
  bool stretch_constraint = false;

  // Implicit solver structure: full symmetric CSC pattern, block scatter slots, factor.
  std::vector<int> blk;        // n*n: slot index of the 2x2 block (a,b), -1 if not in the pattern
  std::vector<int> slot_val;   // 4 value indices per slot: (0,0) (1,0) (0,1) (1,1)
  std::vector<int> slot_base;  // 2 per slot: value index of (0,0) and of (0,1)
  Csc jac;                     // pattern of M - h D - h^2 K (values unused here)
};

struct Anchor {  // spring-anchor friction state of one shell particle
  bool touching = false;
  bool sliding = false;
  Vec2 a = Vec2::Zero();
};

struct State {
  double t = 0.0;
  Vec q, v;                     // 2n
  Vec xd;                       // per coil segment: series dashpot length
  Vec force;                    // per coil: active force F at time t
  std::vector<Anchor> anchors;  // per shell particle
  Vec theta;                    // per bend: its turn, continuous across atan2's wrap (rad)
};

// Build the static model. `driven` lists, per table channel, whether the pattern to be
// played ever turns it on (used to decide whether coil I is built).
Model CompileModel(const SceneDef& scene, const std::vector<std::string>& channel_names,
                   const std::vector<bool>& driven);
State InitialState(const Model& m);

}  // namespace smatwin
