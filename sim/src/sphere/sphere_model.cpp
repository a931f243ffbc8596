// Builds the spherical robot: three rings sharing their axial points, 18 spokes, 4 jump chords.
#include "sphere/sphere_model.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

#include "sphere/sphere_hinge.hpp"

namespace smatwin {
namespace sphere {
namespace {

std::string CoilName(char kind, const int d[3]) {
  std::string s(1, kind);
  for (int a = 0; a < 3; ++a) s += d[a] < 0 ? "-1" : (d[a] > 0 ? "1" : "0");
  return s;
}

// Body position of point j of ring r: C1 in x-y from +x toward +y, C2 in z-x from +z toward +x,
// C3 in y-z from +y toward +z (each ring counter-clockwise about its own normal z, y, x).
Vec3 RingPoint(int r, int j, int N, double R) {
  const double p = 2.0 * M_PI * j / N, c = std::cos(p), s = std::sin(p);
  if (r == 0) return R * Vec3(c, s, 0);
  if (r == 1) return R * Vec3(s, 0, c);
  return R * Vec3(0, c, s);
}

// Kirchhoff ring, out-of-plane mode n with twist free (minimised): energy per unit amplitude^2
// (pi / 2 R^3) EI GJ n^2 (n^2 - 1)^2 / (EI + n^2 GJ).
double KirchhoffOutOfPlane(double R, double ei, double gj, int n) {
  const double n2 = n * n;
  return M_PI / (2 * R * R * R) * ei * gj * n2 * (n2 - 1) * (n2 - 1) / (ei + n2 * gj);
}

}  // namespace

const std::vector<std::string>& SphereChannelNames() {
  static const std::vector<std::string> k = {
      "A100",  "A-100",  "A010",  "A0-10", "A001",   "A00-1",  "A110", "A1-10",
      "A-110", "A-1-10", "A101",  "A10-1", "A-101",  "A-10-1", "A011", "A01-1",
      "A0-11", "A0-1-1", "B10-1", "B01-1", "B-10-1", "B0-1-1"};
  return k;
}

int SphereModel::PointAt(int a, int b, int c) const {
  Vec3 d(a, b, c);
  if (d.norm() == 0) return -1;
  d.normalize();
  const double R = scene.rings.radius;
  for (int p = 0; p < n_shell; ++p) {
    if (body0.size() < 3 * (p + 1)) return -1;
    if ((body0.segment<3>(3 * p) / R - d).norm() < 1e-9) return p;
  }
  return -1;
}

SphereModel CompileSphere(const SphereScene& sc, const std::vector<std::string>& channel_names,
                          const std::vector<bool>& driven) {
  SphereModel m;
  m.scene = sc;
  const RingsDef& rg = sc.rings;
  const CoilDef& cd = sc.coils;
  const int N = rg.particles;
  const double R = rg.radius;
  m.N = N;
  m.gravity = sc.options.gravity;
  m.channel_count = static_cast<int>(channel_names.size());

  std::vector<Vec3> pos;
  std::vector<double>& mass = m.pmass;
  // Shell: the rings' points, the axial ones shared by two rings.
  const double ring_mass = rg.mass / 3.0;
  for (int r = 0; r < 3; ++r) {
    m.ring[r].resize(N);
    for (int j = 0; j < N; ++j) {
      Vec3 p = RingPoint(r, j, N, R);
      int found = -1;
      for (size_t k = 0; k < pos.size(); ++k)
        if ((pos[k] - p).norm() < 1e-9 * R) found = static_cast<int>(k);
      if (found < 0) {
        found = static_cast<int>(pos.size());
        pos.push_back(p);
        mass.push_back(0.0);
      }
      mass[found] += ring_mass / N;
      m.ring[r][j] = found;
    }
  }
  m.n_shell = static_cast<int>(pos.size());
  m.centre = static_cast<int>(pos.size());
  pos.push_back(Vec3::Zero());
  mass.push_back(cd.centre_mass);
  m.body0.resize(3 * m.n_shell);
  for (int p = 0; p < m.n_shell; ++p) m.body0.segment<3>(3 * p) = pos[p];
  static const int kAxial[6][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                   {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  for (int k = 0; k < 6; ++k) m.axial[k] = m.PointAt(kAxial[k][0], kAxial[k][1], kAxial[k][2]);

  // Ring material: a strip of thickness t (radial) and width w (across the ring plane) whose
  // mass is the ring's: w = m / (rho 2 pi R t).
  const double t = rg.thickness;
  const double w = ring_mass / (rg.density * 2.0 * M_PI * R * t);
  const double area = w * t;
  const double l = (RingPoint(0, 1, N, R) - RingPoint(0, 0, N, R)).norm();
  m.strip_width = w;
  m.ei_in = rg.young * w * t * t * t / 12.0;
  m.ei_out = rg.young * t * w * w * w / 12.0;
  m.gj = rg.shear * w * t * t * t / 3.0 * std::max(0.0, 1.0 - 0.63 * t / w);
  m.k_in = m.ei_in / l;
  m.k_stretch = rg.k_stretch > 0 ? rg.k_stretch : rg.young * area / l;
  m.b_stretch = rg.b_stretch;
  m.b_bend = rg.b_bend;
  for (int r = 0; r < 3; ++r)
    for (int j = 0; j < N; ++j) {
      m.links.push_back({m.ring[r][j], m.ring[r][(j + 1) % N], l});
      Hinge h;
      h.a = m.ring[r][(j - N / 4 + N) % N];
      h.i = m.ring[r][(j - 1 + N) % N];
      h.j = m.ring[r][j];
      h.k = m.ring[r][(j + 1) % N];
      h.b = m.ring[r][(j + N / 4) % N];
      h.o = m.ring[r][(j + N / 2) % N];
      h.ring = r;
      h.theta0 = 2.0 * M_PI / N;
      m.hinges.push_back(h);
    }
  m.hinge_axis = rg.normal_axis * R;
  if (m.hinge_axis > 0.0)
    for (Hinge& h : m.hinges) {
      // The two axial points not on this ring, ordered along the ring's rest normal.
      int off[2], n_off = 0;
      for (int k = 0; k < 6 && n_off < 2; ++k) {
        const int ax = m.axial[k];
        if (std::find(m.ring[h.ring].begin(), m.ring[h.ring].end(), ax) == m.ring[h.ring].end())
          off[n_off++] = ax;
      }
      const Vec3 xa = pos[h.a], xj = pos[h.j], xb = pos[h.b];
      const Vec3 nrest = (xj - xa).cross(xb - xj);
      const bool up = nrest.dot(pos[off[0]] - pos[off[1]]) > 0;
      h.p = up ? off[0] : off[1];
      h.mi = up ? off[1] : off[0];
    }
  // Out-of-plane stiffness: calibrated so that the discrete ring's lowest out-of-plane mode
  // (n = 2, the saddle) stores the Kirchhoff energy of the strip ring with twist free.
  {
    const double W = 1e-4 * R;
    double e = 0;
    for (int j = 0; j < N; ++j) {
      auto pt = [&](int k) {
        k = (k % N + N) % N;
        Vec3 p = RingPoint(0, k, N, R);
        p.z() += W * std::cos(2.0 * 2.0 * M_PI * k / N);
        return p;
      };
      const Vec3 xp(0, 0, R), xm(0, 0, -R);  // the calibration ring lies in the x-y plane
      HingeEval he = EvalHinge(pt(j - N / 4), pt(j - 1), pt(j), pt(j + 1), pt(j + N / 4),
                               pt(j + N / 2), false, &xp, &xm, m.hinge_axis);
      e += 0.5 * he.psi * he.psi;
    }
    m.k_out = rg.out_of_plane * KirchhoffOutOfPlane(R, m.ei_out, m.gj, 2) * W * W / e;
  }

  // Coils: chains of `segments` three-element segments with inner particles between.
  m.slack = sc.coil_slack;
  m.cp.k = cd.k;
  m.cp.b = cd.b;
  m.cp.c = cd.c;
  m.cp.slider = cd.slider_limit;
  m.cp.d_on = cd.d_on;
  m.cp.d_off = cd.d_off;
  m.cp.f_max = cd.f_max;
  m.cp.k_memory = cd.k_memory;
  m.cp.stop_lo = cd.contraction_stop;
  m.cp.stop_hi = cd.extension_stop;
  m.cp.cold = cd.cold;
  m.cp.active_in_dashpot = cd.active == ActiveForce::kDashpot;
  const int nseg = cd.segments;
  auto add_chain = [&](const std::string& name, const int d[3], bool chord, int p0, int p1) {
    SphereCoil c;
    c.name = name;
    for (int a = 0; a < 3; ++a) c.dir[a] = d[a];
    c.chord = chord;
    c.end0 = p0;
    c.end1 = p1;
    c.length = (pos[p1] - pos[p0]).norm();
    c.seg0 = static_cast<int>(m.segs.size());
    // Each end on a ring carries its crimp and part of the coil's wire (end_mass).
    if (p0 < m.n_shell) mass[p0] += sc.end_mass;
    if (p1 < m.n_shell) mass[p1] += sc.end_mass;
    c.nseg = nseg;
    int prev = p0;
    for (int s = 0; s < nseg; ++s) {
      int next = p1;
      if (s + 1 < nseg) {
        next = static_cast<int>(pos.size());
        pos.push_back(pos[p0] + (pos[p1] - pos[p0]) * (s + 1.0) / nseg);
        mass.push_back(cd.inner_mass);
      }
      CoilSeg sg;
      sg.i = prev;
      sg.j = next;
      sg.coil = static_cast<int>(m.coils.size());
      const double sl = c.length / nseg;
      sg.xd0 = cd.max_contraction * sl;
      sg.xv0 = sl - sg.xd0;
      m.segs.push_back(sg);
      prev = next;
    }
    m.coils.push_back(c);
  };
  // Spokes in the table's channel order, then the jump square around A00-1: B10-1 runs from
  // the end of A10-1 to the end of A01-1, and so on counter-clockwise about +z (the order the
  // paper lists them in).
  static const int kSpokes[18][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},  {0, -1, 0},  {0, 0, 1},
                                     {0, 0, -1}, {1, 1, 0},  {1, -1, 0}, {-1, 1, 0},  {-1, -1, 0},
                                     {1, 0, 1},  {1, 0, -1}, {-1, 0, 1}, {-1, 0, -1}, {0, 1, 1},
                                     {0, 1, -1}, {0, -1, 1}, {0, -1, -1}};
  for (const auto& d : kSpokes)
    add_chain(CoilName('A', d), d, false, m.PointAt(d[0], d[1], d[2]), m.centre);
  static const int kSquare[4][3] = {{1, 0, -1}, {0, 1, -1}, {-1, 0, -1}, {0, -1, -1}};
  for (int k = 0; k < 4; ++k) {
    const int* a = kSquare[k];
    const int* b = kSquare[(k + 1) % 4];
    add_chain(CoilName('B', a), a, true, m.PointAt(a[0], a[1], a[2]), m.PointAt(b[0], b[1], b[2]));
  }
  for (const SphereCoil& c : m.coils)
    if (c.end0 < 0 || c.end1 < 0)
      throw std::runtime_error("sphere: coil " + c.name + " has no ring point (rings.particles)");

  // Wiring by channel name.
  std::string names;
  for (const SphereCoil& c : m.coils) names += (names.empty() ? "" : " ") + c.name;
  for (size_t ch = 0; ch < channel_names.size(); ++ch) {
    bool found = false;
    for (SphereCoil& c : m.coils)
      if (c.name == channel_names[ch]) c.channel = static_cast<int>(ch), found = true;
    if (!found && ch < driven.size() && driven[ch])
      throw std::runtime_error("sphere: the pattern drives table channel " + std::to_string(ch) +
                               " \"" + channel_names[ch] + "\", which is no coil of the sphere (" +
                               names + ")");
  }

  m.n = static_cast<int>(pos.size());
  m.mass.resize(3 * m.n);
  for (int p = 0; p < m.n; ++p) m.mass.segment<3>(3 * p).setConstant(mass[p]);
  m.inv_mass = m.mass.cwiseInverse();

  // Ground plane rising toward +x.
  const double al = sc.terrain.kind == TerrainKind::kSlope ? sc.terrain.slope : 0.0;
  m.gn = Vec3(-std::sin(al), 0, std::cos(al));
  m.gt1 = Vec3(std::cos(al), 0, std::sin(al));
  m.gt2 = Vec3(0, 1, 0);

  // Placement: the start octant's direction d toward the ground normal's opposite; at yaw 0
  // the body x axis projects onto the ground's uphill (+x) direction.
  const RobotDef& rb = sc.robot;
  Vec3 d = Vec3(rb.octant[0], rb.octant[1], rb.octant[2]).normalized();
  Vec3 u1 = Vec3::UnitX() - d * d.x();
  u1.normalize();
  Vec3 u2 = (-d).cross(u1);
  Mat3 Rl;  // body -> ground frame (t1, t2, n)
  Rl.row(0) = u1.transpose();
  Rl.row(1) = u2.transpose();
  Rl.row(2) = -d.transpose();
  Mat3 Ry = Eigen::AngleAxisd(rb.yaw, Vec3::UnitZ()).toRotationMatrix();
  Mat3 G;
  G.col(0) = m.gt1;
  G.col(1) = m.gt2;
  G.col(2) = m.gn;
  m.R0 = G * Ry * Rl;
  double low = 1e30;
  for (int p = 0; p < m.n_shell; ++p) low = std::min(low, m.gn.dot(m.R0 * pos[p]));
  m.origin0 = rb.x * m.gt1 + rb.y * m.gt2 + (rb.lift - low) * m.gn;
  m.q0.resize(3 * m.n);
  for (int p = 0; p < m.n; ++p) m.q0.segment<3>(3 * p) = m.R0 * pos[p] + m.origin0;

  // Jacobian pattern: 3x3 blocks of every coupled pair.
  std::vector<std::set<int>> cols(m.n);
  auto couple = [&](int a, int b) {
    cols[b].insert(a);
    cols[a].insert(b);
  };
  for (int p = 0; p < m.n; ++p) couple(p, p);
  for (const Link& k : m.links) couple(k.i, k.j);
  for (const Hinge& h : m.hinges) {
    const int ps[8] = {h.a, h.i, h.j, h.k, h.b, h.o, h.p, h.mi};
    const int np = h.p >= 0 ? 8 : 6;
    for (int x = 0; x < np; ++x)
      for (int y = 0; y < np; ++y) couple(ps[x], ps[y]);
  }
  for (const CoilSeg& sg : m.segs) couple(sg.i, sg.j);
  m.selfc = sc.contact;
  m.shell_adjacent.assign(static_cast<size_t>(m.n_shell) * m.n_shell, 0);
  for (const Link& k : m.links) {
    m.shell_adjacent[static_cast<size_t>(k.i) * m.n_shell + k.j] = 1;
    m.shell_adjacent[static_cast<size_t>(k.j) * m.n_shell + k.i] = 1;
  }
  {
    std::vector<std::pair<int, int>> pairs;
    AddSelfContactPattern(m, pairs);
    for (const auto& pr : pairs) couple(pr.first, pr.second);
  }
  m.blk.assign(static_cast<size_t>(m.n) * m.n, -1);
  Csc& J = m.jac;
  J.n = 3 * m.n;
  J.p.assign(J.n + 1, 0);
  int slots = 0;
  for (int b = 0; b < m.n; ++b)
    for (int a : cols[b]) m.blk[static_cast<size_t>(a) * m.n + b] = slots++;
  m.slot_base.assign(3 * slots, 0);
  for (int b = 0; b < m.n; ++b) {
    for (int c = 0; c < 3; ++c) {
      const int col = 3 * b + c;
      J.p[col + 1] = J.p[col];
      for (int a : cols[b]) {
        m.slot_base[3 * m.blk[static_cast<size_t>(a) * m.n + b] + c] = J.p[col + 1];
        for (int r = 0; r < 3; ++r) J.i.push_back(3 * a + r);
        J.p[col + 1] += 3;
      }
    }
  }
  J.x.assign(J.i.size(), 0.0);
  return m;
}

SphereState InitialSphereState(const SphereModel& m) {
  SphereState s;
  s.q = m.q0;
  s.v = Vec::Zero(3 * m.n);
  s.xd.resize(static_cast<int>(m.segs.size()));
  for (size_t k = 0; k < m.segs.size(); ++k) s.xd[static_cast<int>(k)] = m.segs[k].xd0;
  s.force = Vec::Zero(static_cast<int>(m.coils.size()));
  s.anchors.assign(m.n_shell, Anchor3());
  for (int p = 0; p < m.n_shell; ++p) s.anchors[p].a = P3(m.q0, p);
  s.theta.resize(m.hinges.size());
  for (size_t i = 0; i < m.hinges.size(); ++i) {
    double ps;
    HingeAngles(m, s.q, m.hinges[i], &s.theta[i], &ps);
  }
  return s;
}

}  // namespace sphere
}  // namespace smatwin
