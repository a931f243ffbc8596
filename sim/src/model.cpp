// Compiles a scene into the static model: particles, elements, terrain and the solver pattern.
#include "model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "forces.hpp"

namespace smatwin {

void Terrain::Build(const TerrainDef& def) {
  def_ = def;
  tan_slope_ = std::tan(def.kind == TerrainKind::kSlope ? def.slope : 0.0);
  xs_.clear();
  hs_.clear();
  if (def.kind == TerrainKind::kStep) {
    xs_ = {def.step_x - 0.5 * def.step_width, def.step_x + 0.5 * def.step_width};
    hs_ = {0.0, def.step_height};
  } else if (def.kind == TerrainKind::kRough) {
    for (size_t k = 0; k < def.profile.size(); ++k) {
      xs_.push_back(def.profile_x0 + def.profile_dx * static_cast<double>(k));
      hs_.push_back(def.profile[k]);
    }
  }
}

TerrainSample Terrain::At(double x) const {
  double h = tan_slope_ * x, dh = tan_slope_;
  if (!xs_.empty()) {
    if (x <= xs_.front()) {
      h += hs_.front();
    } else if (x >= xs_.back()) {
      h += hs_.back();
    } else {
      size_t k = static_cast<size_t>(std::upper_bound(xs_.begin(), xs_.end(), x) - xs_.begin());
      double w = (x - xs_[k - 1]) / (xs_[k] - xs_[k - 1]);
      double s = (hs_[k] - hs_[k - 1]) / (xs_[k] - xs_[k - 1]);
      h += hs_[k - 1] + w * (hs_[k] - hs_[k - 1]);
      dh += s;
    }
  }
  double inv = 1.0 / std::sqrt(1.0 + dh * dh);
  TerrainSample ts;
  ts.h = h;
  ts.t = Vec2(inv, dh * inv);
  ts.n = Vec2(-dh * inv, inv);
  return ts;
}

namespace {

int AddParticle(std::vector<double>& masses, std::vector<Vec2>& pos, double m, Vec2 p) {
  masses.push_back(m);
  pos.push_back(p);
  return static_cast<int>(masses.size()) - 1;
}

}  // namespace

Model CompileModel(const SceneDef& sc, const std::vector<std::string>& channel_names,
                   const std::vector<bool>& driven) {
  Model m;
  m.scene = sc;
  const ShellDef& sh = sc.shell;
  const CoilDef& cd = sc.coils;
  const Fidelity fid = sc.options.fidelity;
  m.terrain.Build(sc.terrain);
  m.gravity = sc.options.gravity;
  m.k_stretch = sh.k_stretch;
  m.b_stretch = sh.b_stretch;
  m.k_bend = sh.k_bend;
  m.b_bend = sh.b_bend;
  m.channel_count = static_cast<int>(channel_names.size());
  m.exact_hessian = sc.options.exact_hessian;
  m.stretch_constraint = sc.options.stretch == StretchMode::kConstraint;

  const int nseg = fid == Fidelity::kLumped ? 1 : cd.segments;
  const double s = static_cast<double>(cd.segments) / nseg;  // segments merged into one
  m.cp.k = cd.k / s;
  m.cp.b = cd.b / s;
  m.cp.c = cd.c / s;
  m.cp.k_memory = cd.k_memory / s;
  m.cp.slider = cd.slider_limit;
  m.cp.d_on = cd.d_on;
  m.cp.d_off = cd.d_off;
  m.cp.f_max = cd.f_max;
  m.cp.stop_lo = cd.contraction_stop;
  m.cp.stop_hi = cd.extension_stop;
  m.cp.cold = cd.cold;
  m.cp.active_in_dashpot = cd.active == ActiveForce::kDashpot;

  // Place the ring: lowest point `lift` above the terrain at init.x, along its normal.
  const int ns = sh.particles;
  const double R = sh.radius;
  TerrainSample ts = m.terrain.At(sc.init.x);
  Vec2 centre = Vec2(sc.init.x, ts.h) + (R + sc.init.lift) * ts.n;
  // The lowest shell particle must not start inside the terrain (steps, rough ground).
  std::vector<double> masses;
  std::vector<Vec2> pos;
  for (int i = 0; i < ns; ++i) {
    double phi = -M_PI / 2 + 2 * M_PI * i / ns + sc.init.angle;
    AddParticle(masses, pos, sh.mass / ns, centre + R * Vec2(std::cos(phi), std::sin(phi)));
  }
  double lowest = 1e9;
  for (const Vec2& p : pos) lowest = std::min(lowest, p.y() - m.terrain.At(p.x()).h);
  if (lowest < sc.init.lift - 1e-12) {
    Vec2 up(0, sc.init.lift - lowest);
    for (Vec2& p : pos) p += up;
    centre += up;
  }
  m.n_shell = ns;
  m.centre = AddParticle(masses, pos, cd.centre_mass, centre);

  for (int i = 0; i < ns; ++i)
    m.springs.push_back({i, (i + 1) % ns, (pos[(i + 1) % ns] - pos[i]).norm()});
  for (int j = 0; j < ns; ++j)
    m.bends.push_back({(j + ns - 1) % ns, j, (j + 1) % ns, 2 * M_PI / ns});

  auto channel_of = [&](char label) {
    for (size_t c = 0; c < channel_names.size(); ++c)
      if (channel_names[c] == std::string(1, label)) return static_cast<int>(c);
    return -1;
  };
  auto add_chain = [&](char label, int a, int b) {
    Coil coil;
    coil.label = label;
    coil.channel = channel_of(label);
    coil.seg0 = static_cast<int>(m.segs.size());
    coil.nseg = nseg;
    coil.length = (pos[b] - pos[a]).norm();
    int prev = a;
    double inner_total = cd.inner_mass * (cd.segments - 1);
    for (int k = 1; k <= nseg; ++k) {
      int next = b;
      if (k < nseg) {
        Vec2 p = pos[a] + (pos[b] - pos[a]) * (static_cast<double>(k) / nseg);
        next = AddParticle(masses, pos, cd.inner_mass, p);
      }
      double len = (pos[next] - pos[prev]).norm();
      CoilSeg sg;
      sg.i = prev;
      sg.j = next;
      sg.coil = static_cast<int>(m.coils.size());
      sg.xd0 = cd.max_contraction * len;
      sg.xv0 = len - sg.xd0;
      m.segs.push_back(sg);
      prev = next;
    }
    if (nseg == 1) {  // lumped: the massless inner particles' mass goes to the chain's ends
      masses[a] += 0.5 * inner_total;
      masses[b] += 0.5 * inner_total;
    }
    m.coils.push_back(coil);
  };
  for (int j = 0; j < 8; ++j) add_chain(cd.labels[j], j * ns / 8, m.centre);
  int ci = channel_of('I');
  bool chord = cd.chord == "on" || (cd.chord == "auto" && ci >= 0 && driven[ci]);
  if (chord) {
    add_chain('I', ns / 8, 7 * ns / 8);
    m.has_chord = true;
  }

  m.n = static_cast<int>(masses.size());
  m.mass.resize(2 * m.n);
  m.q0.resize(2 * m.n);
  for (int p = 0; p < m.n; ++p) {
    m.mass[2 * p] = m.mass[2 * p + 1] = masses[p];
    m.q0[2 * p] = pos[p].x();
    m.q0[2 * p + 1] = pos[p].y();
  }
  m.inv_mass = m.mass.cwiseInverse();

  // Jacobian pattern: 2x2 blocks for every particle pair an element couples.
  const int n = m.n;
  std::vector<std::vector<int>> nbr(n);
  auto link = [&](int a, int b) {
    if (std::find(nbr[a].begin(), nbr[a].end(), b) == nbr[a].end()) nbr[a].push_back(b);
    if (std::find(nbr[b].begin(), nbr[b].end(), a) == nbr[b].end()) nbr[b].push_back(a);
  };
  for (int p = 0; p < n; ++p) link(p, p);
  for (const Bend& b : m.bends) link(b.i, b.j), link(b.j, b.k), link(b.i, b.k);
  for (const CoilSeg& sg : m.segs) link(sg.i, sg.j);
  for (auto& v : nbr) std::sort(v.begin(), v.end());
  m.blk.assign(static_cast<size_t>(n) * n, -1);
  Csc& J = m.jac;
  J.n = 2 * n;
  J.p.assign(2 * n + 1, 0);
  // Columns 2a and 2a+1 hold rows 2b, 2b+1 for every neighbour b (sorted).
  for (int a = 0; a < n; ++a)
    for (int d = 0; d < 2; ++d) {
      J.p[2 * a + d + 1] = J.p[2 * a + d] + 2 * static_cast<int>(nbr[a].size());
      for (int b : nbr[a]) {
        J.i.push_back(2 * b);
        J.i.push_back(2 * b + 1);
      }
    }
  J.x.assign(J.i.size(), 0.0);
  for (int a = 0; a < n; ++a)
    for (size_t r = 0; r < nbr[a].size(); ++r) {
      int b = nbr[a][r];
      // Block (rows of b, cols of a): value index of (row 2b+dr, col 2a+dc).
      int slot = static_cast<int>(m.slot_val.size()) / 4;
      m.blk[static_cast<size_t>(b) * n + a] = slot;
      for (int dc = 0; dc < 2; ++dc) {
        m.slot_base.push_back(J.p[2 * a + dc] + 2 * static_cast<int>(r));
        for (int dr = 0; dr < 2; ++dr)
          m.slot_val.push_back(J.p[2 * a + dc] + 2 * static_cast<int>(r) + dr);
      }
    }
  return m;
}

static Vec2 P2(const Vec& q, int i) { return Vec2(q[2 * i], q[2 * i + 1]); }

State InitialState(const Model& m) {
  State s;
  s.t = 0.0;
  s.q = m.q0;
  s.v = Vec::Zero(2 * m.n);
  s.xd.resize(static_cast<int>(m.segs.size()));
  for (size_t k = 0; k < m.segs.size(); ++k) s.xd[static_cast<int>(k)] = m.segs[k].xd0;
  s.force = Vec::Zero(static_cast<int>(m.coils.size()));
  s.anchors.assign(m.n_shell, Anchor());
  for (int p = 0; p < m.n_shell; ++p) s.anchors[p].a = P2(m.q0, p);
  UpdateBendAngles(m, s.q, s.theta);
  return s;
}

}  // namespace smatwin
