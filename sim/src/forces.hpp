// Force evaluation shared by all integrators, with optional implicit Jacobian assembly.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

#include "model.hpp"

namespace smatwin {

using Mat2 = Eigen::Matrix2d;

// Where forces go. With `jac` set, the call is for an implicit step of length h: the coil
// dashpots are condensed (their end-of-step length solved locally and written to xd_new),
// and h*dfdv + h^2*dfdx (symmetric part) is subtracted from the Jacobian values `jac`.
struct ForceOut {
  Vec* f = nullptr;
  Vec* xd_rate = nullptr;  // explicit: d(x_d)/dt per segment
  Vec* xd_new = nullptr;   // implicit: x_d at the end of the step per segment
  std::vector<double>* jac = nullptr;
  double h = 0.0;
  bool implicit = false;
  double drag = 0.0;   // 1/s, settle-phase viscous drag on every particle (f = -drag m v)  //
                       // condensed coils (needs xd_new); jac may still be null
  int contacts = 0;    // touching particles (diagnostics)
  uint64_t modes = 0;  // hash of the non-smooth branches taken (contact, stick, slider, stops)
  // Branch records: per coil segment (slider slides) and per shell particle (sticks). With
  // `freeze` set the branches are read from them instead of decided (Newton on a fixed active
  // set, against chattering); otherwise they are written.
  std::vector<uint8_t>* seg_mode = nullptr;
  std::vector<uint8_t>* stick_mode = nullptr;
  bool freeze = false;
  // options.stretch = constraint: the edge tensions (N, per shell edge) carried over from the
  // last projection; the shell applies them as forces so that a step only has to correct
  // their change (without them the ring's weight and the coils' pull reach the edges only
  // through the projection, which biases the contacts by an O(h) amount).
  const Vec* tension = nullptr;
  // Each bend's angle at the last accepted step (State::theta): a joint's atan2 angle is taken
  // within pi of it (UnwrapAngle), so a joint folded past 180 degrees keeps resisting the fold
  // instead of its moment flipping with atan2's wrap. Null (or another size): atan2's range.
  const Vec* theta_ref = nullptr;
};

// Adds C to the (a,a) and (b,b) blocks and -C to (a,b) and (b,a): a pair element whose
// linearised force on a is -C (x_a - x_b) (C already scaled by h or h^2).
inline void AddBlock(const Model& m, std::vector<double>& jac, int row_p, int col_p,
                     const Mat2& c) {
  // The block's two columns are contiguous pairs of values in the CSC arrays.
  const int* base = &m.slot_base[2 * m.blk[static_cast<size_t>(row_p) * m.n + col_p]];
  double* x = jac.data();
  x[base[0]] += c(0, 0);
  x[base[0] + 1] += c(1, 0);
  x[base[1]] += c(0, 1);
  x[base[1] + 1] += c(1, 1);
}
inline void AddPairBlock(const Model& m, std::vector<double>& jac, int a, int b, const Mat2& c) {
  AddBlock(m, jac, a, a, c);
  AddBlock(m, jac, b, b, c);
  AddBlock(m, jac, a, b, -c);
  AddBlock(m, jac, b, a, -c);
}

void ShellForces(const Model& m, const Vec& q, const Vec& v, ForceOut& out);
// The angle `raw` (atan2's range) moved by whole turns to within pi of `ref`; exactly `raw`
// when it already is (so that runs whose joints never fold past 180 degrees are unchanged).
double UnwrapAngle(double raw, double ref);
// Each bend's turn atan2(d1 x d2, d1 . d2) at q, unwrapped against theta's previous value
// (after every accepted step); theta of another size is set to the raw angles.
void UpdateBendAngles(const Model& m, const Vec& q, Vec& theta);
void CoilForces(const Model& m, const Vec& q, const Vec& v, const Vec& xd, const Vec& F,
                ForceOut& out);
void ContactForces(const Model& m, const Vec& q, const Vec& v, const std::vector<Anchor>& anchors,
                   bool friction, ForceOut& out);

// All forces including gravity. f is overwritten.
void ComputeForces(const Model& m, const Vec& q, const Vec& v, const Vec& xd, const Vec& F,
                   const std::vector<Anchor>& anchors, ForceOut& out);

// Friction state after a step: new contacts anchor where they touch, slips drag the anchor.
void UpdateAnchors(const Model& m, const Vec& q, const Vec& v, std::vector<Anchor>& anchors);

// Series dashpot rate and tension of one segment (explicit form; shared with energy/tests).
struct SegEval {
  double tension;  // N, passive + active, pulling the ends together
  double xd_rate;  // m/s
};
SegEval CoilSegment(const CoilParams& cp, const CoilSeg& sg, double x, double xdot, double xd,
                    double F);

// One segment over an implicit step of length h (backward Euler on its series dashpot,
// c dx_d/dt = k (x - x_d - x_v0) + b (dx/dt - dx_d/dt) - F_d, solved locally so the dashpot
// enters the Jacobian): tension at the end of the step, its derivatives along the segment,
// the dashpot's new length and whether it slid. With `mode` set the slide branch is read
// from it when `freeze` (Newton on a fixed active set), else written to it. Shared by the
// planar and the sphere twins: the segment law is one-dimensional.
struct SegStep {
  double tension, dTdx, dTdv, xd1;
  bool free;
};
SegStep CoilSegmentImplicit(const CoilParams& cp, const CoilSeg& sg, double x, double xdot,
                            double xd0, double F, double h, uint8_t* mode, bool freeze);

// Holds the shell's edges at their rest lengths (options.stretch = constraint). Project moves
// the shell particles by mass-weighted impulses along the edges (G^T lambda, Newton on the
// edge length errors) until every edge is within `tol` of its rest length, then removes every
// edge's rate of stretch from the velocities the same way. The impulses act in equal and
// opposite pairs along the edges: linear momentum is kept exactly, and the velocity step keeps
// angular momentum too. The system G M^-1 G^T of a closed ring is cyclic tridiagonal: solved
// in O(n) with buffers sized once (Resize), so a step allocates nothing.
class StretchProjector {
 public:
  void Resize(int edges);
  // Returns the Newton iterations used (0: already within tol), or -1 if `max_iter` did not
  // reach tol (the state is left at the last iterate). `err` gets the largest edge error left.
  int Project(const Model& m, Vec& q, Vec& v, double tol, int max_iter, double* err);
  // Velocities only: every edge's stretch rate to zero (one linear solve).
  void ProjectVelocity(const Model& m, const Vec& q, Vec& v);
  // Impulses of the last velocity step (N*s per edge, positive: compressing the edge).
  const Vec& velocity_impulse() const { return c_; }

 private:
  void Assemble(const Model& m, const Vec& q);  // directions, then the cyclic matrix
  void Solve(Vec& rhs);                         // in place, after Assemble
  void Apply(const Model& m, const Vec& lambda, Vec& x) const;
  Vec n_, diag_, off_, d_, sub_, last_, c_;
  double corner_ = 0;
};

// Largest |edge length - rest length| of the shell (m).
double MaxEdgeError(const Model& m, const Vec& q);

struct Energy {
  double kinetic, gravity, elastic;
  double total() const { return kinetic + gravity + elastic; }
};
Energy ComputeEnergy(const Model& m, const State& s);

inline Vec2 P(const Vec& q, int i) { return Vec2(q[2 * i], q[2 * i + 1]); }
// A bend's turn in atan2's range: the angle from d1 = x_j - x_i to d2 = x_k - x_j (rad). The
// one formula of the forces, the energy and State::theta, so the three cannot drift apart.
inline double BendTurn(const Vec2& d1, const Vec2& d2) {
  return std::atan2(d1.x() * d2.y() - d1.y() * d2.x(), d1.dot(d2));
}

}  // namespace smatwin
