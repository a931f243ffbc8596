// Static model of the spherical robot (particles, elements, ground, solver pattern) and its state.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "forces.hpp"
#include "ldl.hpp"
#include "sphere/sphere_scene.hpp"
#include "sphere/sphere_selfcontact.hpp"

namespace smatwin {
namespace sphere {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

struct Link {  // ring stretching between neighbours (Voigt)
  int i, j;
  double rest;
};
// Bending at ring joint j (neighbours i, k). The ring's local plane is spanned by the chord
// from a = j - N/4 to b = j + N/4 (a quarter ring either side) and the diameter from j to its
// opposite point o = j + N/2 (sphere_hinge.hpp): the in-plane turn is the signed angle of
// (d1, d2) about its normal, the out-of-plane turn is n . (d2^ - d1^).
struct Hinge {
  int a, i, j, k, b, o;
  int p = -1, mi = -1;  // rings.normal_axis: the axial points off this ring (normal p - mi)
  int ring;
  double theta0;  // rad, rest in-plane turn (2 pi / N)
};
struct SphereCoil {
  std::string name;  // table channel name: A100, A-100, ..., B0-1-1
  int dir[3];        // body direction a, b, c (spokes) or of the first end (jump chords)
  bool chord;        // B coils: between two shell points
  int channel = -1;  // table channel driving it
  int seg0, nseg;
  int end0, end1;  // particles at the ends (spoke: shell point, centre)
  double length;   // m, natural length
};

struct SphereModel {
  SphereScene scene;
  int n = 0, n_shell = 0, centre = -1, N = 32;
  std::vector<double> pmass;  // per particle
  Vec mass, inv_mass;         // per DOF (3n)
  std::vector<Link> links;
  std::vector<Hinge> hinges;
  std::vector<CoilSeg> segs;  // CoilSeg.coil indexes coils
  std::vector<SphereCoil> coils;
  std::array<std::vector<int>, 3> ring;  // particle index of ring point 0..N-1, per ring
  CoilParams cp;
  double k_stretch = 0, b_stretch = 0, k_in = 0, k_out = 0, b_bend = 0;
  double hinge_axis = 0;  // m: rings.normal_axis times the radius (0: the local normal alone)
  bool slack = true;      // coils carry tension only (coils.slack)
  double strip_width = 0, ei_in = 0, ei_out = 0, gj = 0;  // m, N*m^2 (docs/model-sphere.md)
  double gravity = 9.81;
  SelfContactDef selfc;  // ring points against the hub and each other (sphere_selfcontact.cpp)
  std::vector<uint8_t> shell_adjacent;  // n_shell^2: neighbours on a ring (never in contact)
  // Ground: the plane n . x = 0 through the origin, n tilted from +z so that it rises toward +x.
  Vec3 gn, gt1, gt2;
  Vec q0;        // initial world positions (resting on the start octant)
  Vec body0;     // shell points of the undeformed robot in the body frame (centre 0)
  Mat3 R0;       // initial world orientation of the body (columns: body axes in the world)
  Vec3 origin0;  // initial world position of the centre
  int axial[6];  // particle at +x, -x, +y, -y, +z, -z
  int channel_count = 0;

  // Implicit solver: symmetric CSC pattern of 3x3 blocks.
  std::vector<int> blk;        // n*n: slot of block (a, b), -1 if absent
  std::vector<int> slot_base;  // 3 per slot: value index of (3a, 3b + c), c = 0..2
  Csc jac;

  // Shell particle at body direction (a, b, c) on the rings (-1 if there is none).
  int PointAt(int a, int b, int c) const;
};

struct Anchor3 {
  bool touching = false, sliding = false;
  Vec3 a = Vec3::Zero();
};

struct SphereState {
  double t = 0.0;
  Vec q, v;                      // 3n, world
  Vec xd;                        // per coil segment
  Vec force;                     // per coil
  std::vector<Anchor3> anchors;  // per shell particle
  // The step before (options.integrator = "bdf2"): h_prev 0 means none (the next step is
  // implicit Euler, as the first one and one after a step-length jump are).
  Vec q_prev, v_prev, xd_prev;
  double h_prev = 0.0;
  // Per hinge, its in-plane angle at the last accepted step, unwrapped (may pass +-pi): the
  // hinge's angle is tracked continuously from it (UnwrapAngle), so that a joint folded past
  // 180 degrees keeps resisting instead of its atan2 wrapping to -pi, which flipped the
  // restoring moment and fed the fold.
  std::vector<double> theta;
};

// Builds the robot, wires each coil to the table channel of the same name (channel_names;
// a driven channel without a coil is an error), places it resting on the start octant.
SphereModel CompileSphere(const SphereScene& sc, const std::vector<std::string>& channel_names,
                          const std::vector<bool>& driven);
SphereState InitialSphereState(const SphereModel& m);

// Names of the 22 coils in table-channel order (tools/patterns/sphere.toml).
const std::vector<std::string>& SphereChannelNames();

// Where forces go (implicit: dashpots condensed into the step, h*D + h^2*K subtracted into jac).
struct SphereForceOut {
  Vec* f = nullptr;
  Vec* xd_new = nullptr;
  std::vector<double>* jac = nullptr;
  double h = 0.0;
  double drag = 0.0;
  uint64_t modes = 0;
  int contacts = 0;
  int self_contacts = 0;  // ring points pressing on the hub
  std::vector<uint8_t>* seg_mode = nullptr;
  std::vector<uint8_t>* stick_mode = nullptr;
  bool freeze = false;
  const std::vector<std::pair<int, int>>* ring_pairs = nullptr;  // ring-ring candidates
  const std::vector<double>* theta_ref = nullptr;  // SphereState::theta (null: atan2's range)
};

// All forces at (q, v) with dashpot lengths xd (start of step) and coil forces F; f is
// overwritten. Always the implicit (condensed) form: xd_new receives the end-of-step lengths.
void SphereForces(const SphereModel& m, const Vec& q, const Vec& v, const Vec& xd, const Vec& F,
                  const std::vector<Anchor3>& anchors, bool friction, SphereForceOut& out);
// Only the internal forces (rings, hinges, coils): tests of zero net force and moment.
void SphereInternalForces(const SphereModel& m, const Vec& q, const Vec& v, const Vec& xd,
                          const Vec& F, SphereForceOut& out);
void SphereUpdateAnchors(const SphereModel& m, const Vec& q, const Vec& v,
                         std::vector<Anchor3>& anchors);

struct SphereEnergy {
  double kinetic = 0, gravity = 0, ring = 0, hinge = 0, coil = 0, ground = 0, self = 0;
  double elastic() const { return ring + hinge + coil + ground + self; }
};
SphereEnergy ComputeSphereEnergy(const SphereModel& m, const SphereState& s);

// Hinge measures at joint h (tests): in-plane turn theta and out-of-plane turn psi.
void HingeAngles(const SphereModel& m, const Vec& q, const Hinge& h, double* theta, double* psi);
// s.theta from s.q, each hinge unwrapped against its previous value (after every accepted step).
void SphereUpdateHingeAngles(const SphereModel& m, SphereState& s);

// Self-contact (sphere_selfcontact.cpp): the particle pairs it may couple (Jacobian pattern),
// its forces (implicit form, added into out), energy, and the closest ring point to the centre.
void AddSelfContactPattern(const SphereModel& m, std::vector<std::pair<int, int>>& pairs);
void SelfContactForces(const SphereModel& m, const Vec& q, const Vec& v, SphereForceOut& out);
double SelfContactEnergy(const SphereModel& m, const Vec& q);
double MinHubDistance(const SphereModel& m, const Vec& q);
double MinRingGap(const SphereModel& m, const Vec& q);  // closest two non-neighbour ring points
// Ring-point pairs that may touch within a step of length h from (q, v) (contact.rings).
// scan caches the last full scan (positions, closest pair): steps whose points cannot have
// come within reach since skip the scan.
struct ContactScan {
  Vec q;             // shell positions at the last full scan
  double dmin = -1;  // m, closest non-neighbour pair then (< 0: no scan yet)
};
void SelfContactCandidates(const SphereModel& m, const Vec& q, const Vec& v, double h,
                           ContactScan& scan, std::vector<std::pair<int, int>>& pairs);
void AddSphereBlock(const SphereModel& m, std::vector<double>& jac, int a, int b, const Mat3& c);
// Adds c to the (a, a) and (b, b) blocks of the Jacobian values and -c to (a, b), (b, a).
void AddSpherePair(const SphereModel& m, std::vector<double>& jac, int a, int b, const Mat3& c);

// Height of a world point above the ground plane (along its normal).
inline double Gap(const SphereModel& m, const Vec3& x) { return m.gn.dot(x); }
inline Vec3 P3(const Vec& q, int i) { return q.segment<3>(3 * i); }

}  // namespace sphere
}  // namespace smatwin
