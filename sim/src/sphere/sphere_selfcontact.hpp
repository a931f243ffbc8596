// Self-contact of the spherical robot: ring points against the finite-size hub (parameters).
#pragma once

namespace smatwin {
namespace sphere {

// The 18 spokes meet at a hub (a 0.1 g knot of crimped coil ends) of finite size: a ring point
// pushed toward the centre (the jump squash folds the bottom cap inward) meets the hub and
// stops there instead of passing through the centre. Scene table [contact]
// (docs/model-sphere.md section 2, "Self-contact"). Coils cannot serve as struts: a closed
// 22.5 mm BMX200 helix buckles at about 5 mN, so they stay slack under compression (coils.slack)
// and only the hub stops the fold.
struct SelfContactDef {
  bool hub = true;           // contact.hub: ring points against the hub sphere
  double hub_radius = 5e-3;  // m, contact.hub_radius: hub + crimps, seen from a ring point
  double k = 1000.0;         // N/m, contact.k: penalty spring (the ground's terrain.k)
  double b = 0.1;            // N*s/m, contact.b: contact dashpot (pressing in only)
  double smooth = 1e-4;      // m, contact.smooth: C1 onset depth of the normal force
  // contact.rings: ring points of any two rings (or of one ring, folded onto itself) keep
  // contact.ring_gap apart: the strips cannot pass through each other. A point-point contact:
  // ring points are 8.8 mm apart along a ring, so it stops points meeting, not a point
  // slipping between two others (enough for the folds seen: docs/model-sphere.md).
  bool rings = true;
  double ring_gap = 3.5e-3;  // m, contact.ring_gap: about the strip width (3.53 mm nominal)
};

}  // namespace sphere
}  // namespace smatwin
