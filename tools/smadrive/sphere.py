"""Geometry of the spherical robot (paper section 5): coils, octants, contacts, quasi-static roll.

The sphere is three orthogonal 90 mm rings C1 (x-y plane), C2 (z-x), C3 (y-z). Coil A_abc is
a spoke from the centre to the ring point toward (a, b, c) (18 crawl coils: 6 axial, 12
diagonal); the jump coils B10-1, B01-1, B-10-1, B0-1-1 are the edges of the square of the
ends of A10-1, A01-1, A-10-1, A0-1-1 around the bottom pole A00-1. Stable orientation S_abc:
the body's down direction (gravity in body coordinates) lies in the octant (a, b, c).

Two levels, used by docs/sphere-patterns.md and tests/python/test_sphere_patterns.py:

- **Rigid geometry** (exact): the height of the centre above flat ground with body down
  direction d is the rings' support function h(d) = R * sqrt(1 - min_i d_i^2); its minima
  are the 8 octant centres d = (a, b, c)/sqrt(3), where each ring touches the ground at its
  point nearest d: the ends of the three *diagonal* coils of the octant (A_ab0, A_a0c, A_0bc),
  not the axial ends (those are 0.24 R = 10.8 mm above the ground). Crossing to a neighbour
  octant (one sign flipped) pivots over one of those diagonal ends; crossing to the octant
  opposite at a vertex (two signs flipped) rolls on two rings through the axial end between.
- **Quasi-static rolling model** (first order, a design aid, not the twin): a contracted coil
  pulls its ring point in by `contraction` and each ring carrying it deforms in the
  inextensible thin-ring modes n = 2..8 of a point load (the classic shape: the pulled point
  goes in, the points 90 degrees away bulge out by about as much); rings deform independently
  (their coupling at the shared axial points is ignored) and the hub stays at the centre. The
  body then rolls without slipping, by small rotations about its lowest point, while that
  lowers the centre of mass (gravity potential), on flat ground or an incline. Momentum,
  friction limits and the coils' 1 s force ramps are outside it: the twin has them.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

R_MM = 45.0  # ring radius: 90 mm sphere
RING_POINTS = 720  # samples per ring (0.5 degree)
_LABEL = re.compile(r"^([AB])(-?[01])(-?[01])(-?[01])$")

# Channel order of tools/patterns/sphere.toml (docs/pattern-source.md "Sphere channel map").
AXIAL = ["A100", "A-100", "A010", "A0-10", "A001", "A00-1"]
DIAGONAL = [
    "A110", "A1-10", "A-110", "A-1-10",
    "A101", "A10-1", "A-101", "A-10-1",
    "A011", "A01-1", "A0-11", "A0-1-1",
]  # fmt: skip
CRAWL = AXIAL + DIAGONAL
JUMP = ["B10-1", "B01-1", "B-10-1", "B0-1-1"]
CHANNELS = CRAWL + JUMP
# Each jump coil runs from the end of one lower diagonal to the next, turning about A00-1.
JUMP_ENDS = {
    "B10-1": ("A10-1", "A01-1"),
    "B01-1": ("A01-1", "A-10-1"),
    "B-10-1": ("A-10-1", "A0-1-1"),
    "B0-1-1": ("A0-1-1", "A10-1"),
}
# Ring name -> unit normal of its plane.
RINGS = {"C1": (0.0, 0.0, 1.0), "C2": (0.0, 1.0, 0.0), "C3": (1.0, 0.0, 0.0)}


def digits(name: str) -> tuple[int, int, int]:
    """(a, b, c) of a coil label A_abc / B_abc (a '-' before a digit is the paper's overbar)."""
    m = _LABEL.match(name)
    if not m:
        raise ValueError(f"{name!r} is not a sphere coil label like A1-10 or B0-1-1")
    v = tuple(int(g) for g in m.groups()[1:])
    if v == (0, 0, 0):
        raise ValueError(f"{name!r}: a coil needs a direction (not 000)")
    return v  # type: ignore[return-value]


def direction(name: str) -> np.ndarray:
    """Unit vector from the centre toward the end of crawl coil `name`."""
    v = np.array(digits(name), dtype=float)
    return v / np.linalg.norm(v)


def coil_name(v) -> str:
    return "A" + "".join(str(int(round(x))) for x in v)


def octant(d) -> str:
    """Label S_abc of the octant holding direction d (signs; a zero component is an error)."""
    s = []
    for x in d:
        if abs(x) < 1e-9:
            raise ValueError(f"direction {tuple(d)} lies on a ring plane, in no octant")
        s.append("1" if x > 0 else "-1")
    return "S" + "".join(s)


def octant_down(label: str) -> np.ndarray:
    """Unit down direction (body coordinates) at the centre of octant S_abc."""
    m = re.match(r"^S(-?1)(-?1)(-?1)$", label)
    if not m:
        raise ValueError(f"{label!r} is not an octant label like S1-11")
    v = np.array([int(g) for g in m.groups()], dtype=float)
    return v / np.linalg.norm(v)


def octants() -> list[str]:
    return [f"S{a}{b}{c}" for a in ("1", "-1") for b in ("1", "-1") for c in ("1", "-1")]


def rings_of(name: str) -> list[str]:
    """The rings that carry crawl coil `name` (two for an axial coil, one for a diagonal)."""
    v = direction(name)
    return [r for r, n in RINGS.items() if abs(float(np.dot(v, n))) < 1e-9]


def diagonal_contacts(label: str) -> list[str]:
    """The three coils whose ends touch flat ground in stable orientation S_abc (rigid body)."""
    a, b, c = (int(x) for x in re.findall(r"-?1", label[1:]))
    return [coil_name((a, b, 0)), coil_name((a, 0, c)), coil_name((0, b, c))]


def vertices(label: str) -> list[str]:
    """The axial coils at the three vertices of octant S_abc."""
    a, b, c = (int(x) for x in re.findall(r"-?1", label[1:]))
    return [coil_name((a, 0, 0)), coil_name((0, b, 0)), coil_name((0, 0, c))]


def rigid_height(d) -> float:
    """Height of the centre over flat ground, body down direction d (mm): R sqrt(1 - min d_i^2)."""
    d = np.asarray(d, dtype=float)
    d = d / np.linalg.norm(d)
    return R_MM * math.sqrt(1.0 - float(np.min(d * d)))


# ---- the deformable body (first-order model) ----

_MODES = np.arange(2, 9)
_MODE_W = 1.0 / (_MODES**2 - 1.0) ** 2
_MODE_W = _MODE_W / _MODE_W.sum()  # shape(0) = 1: the pulled point moves in by `contraction`


def point_load_shape(phi: np.ndarray) -> np.ndarray:
    """Radial displacement (per unit inward pull) of an inextensible ring at angle phi from a
    point load, modes 2..8 with weights 1/(n^2-1)^2; 1 at the load, about -0.9 at 90 degrees."""
    return np.cos(np.outer(phi, _MODES)) @ _MODE_W


def _ring_basis(ring: str) -> tuple[np.ndarray, np.ndarray]:
    n = np.array(RINGS[ring])
    u = np.roll(n, 1)  # C1 (n=z): u=x; C2 (n=y): u=z; C3 (n=x): u=y
    w = np.cross(n, u)
    return u, w


@dataclass
class Body:
    """The three rings, sampled, deformed by the given coil contractions (mm)."""

    contractions: dict[str, float] = field(default_factory=dict)
    points: np.ndarray = field(init=False)  # (3 * RING_POINTS, 3) mm
    com: np.ndarray = field(init=False)  # rings' centre of mass (uniform mass per length)
    ends: dict[str, np.ndarray] = field(init=False)  # crawl coil -> its ring end (mm)

    def __post_init__(self) -> None:
        theta = np.linspace(0.0, 2 * math.pi, RING_POINTS, endpoint=False)
        pts = []
        self.ends = {}
        for ring in RINGS:
            u, w = _ring_basis(ring)
            r = np.full(RING_POINTS, R_MM)
            for coil, delta in self.contractions.items():
                if coil.startswith("B") or ring not in rings_of(coil):
                    continue
                v = direction(coil)
                alpha = math.atan2(float(v @ w), float(v @ u))
                r -= delta * point_load_shape(theta - alpha)
            ring_pts = (r[:, None]) * (np.outer(np.cos(theta), u) + np.outer(np.sin(theta), w))
            pts.append(ring_pts)
            for coil in CRAWL:
                if ring in rings_of(coil) and coil not in self.ends:
                    v = direction(coil)
                    alpha = math.atan2(float(v @ w), float(v @ u)) % (2 * math.pi)
                    self.ends[coil] = ring_pts[int(round(alpha / (2 * math.pi) * RING_POINTS))]
        self.points = np.vstack(pts)
        # segment lengths around each closed ring (uniform mass per length)
        lengths = np.concatenate(
            [np.linalg.norm(np.roll(rp, -1, axis=0) - rp, axis=1) for rp in pts]
        )
        self.com = (self.points * lengths[:, None]).sum(axis=0) / lengths.sum()

    def height(self, d) -> float:
        """Height of the centre of mass above flat ground, body down direction d (mm)."""
        d = np.asarray(d, dtype=float)
        d = d / np.linalg.norm(d)
        return float((self.points @ d).max() - self.com @ d)


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def _yaw_frame(down: np.ndarray, yaw_deg: float) -> np.ndarray:
    """Body->world rotation putting body `down` on world -z, with the body x axis's horizontal
    part along world +x turned by yaw (z up)."""
    zb = -down / np.linalg.norm(down)  # body direction that points up
    xb = np.array([1.0, 0.0, 0.0]) - zb * zb[0]
    if np.linalg.norm(xb) < 1e-9:
        xb = np.array([0.0, 1.0, 0.0]) - zb * zb[1]
    xb /= np.linalg.norm(xb)
    yb = np.cross(zb, xb)
    q0 = np.vstack([xb, yb, zb])  # rows: world axes in body coordinates
    return _rot(np.array([0.0, 0.0, 1.0]), math.radians(yaw_deg)) @ q0


def _rots(axes: np.ndarray, angle: float) -> np.ndarray:
    return np.stack([_rot(a, angle) for a in axes])


@dataclass
class Roller:
    """The robot on a plane (incline `slope_deg` rising toward world +x; z up), rolling
    quasi-statically: state Q (body -> world) and X (body origin, world, mm)."""

    start: str = "S111"
    yaw_deg: float = 0.0
    slope_deg: float = 0.0
    Q: np.ndarray = field(init=False)
    X: np.ndarray = field(init=False)
    body: Body = field(init=False)

    def __post_init__(self) -> None:
        s = math.radians(self.slope_deg)
        self.normal = np.array([-math.sin(s), 0.0, math.cos(s)])  # ground normal, world
        tilt = _rot(np.array([0.0, 1.0, 0.0]), -s)  # level frame -> incline frame
        self.Q = tilt @ _yaw_frame(octant_down(self.start), self.yaw_deg)
        self.X = np.zeros(3)
        self.body = Body()
        self._touch()
        self.settle()

    # ---- state ----
    def down(self) -> np.ndarray:
        """Body direction toward the ground (normal to the plane), unit."""
        return self.Q.T @ -self.normal

    def octant(self) -> str:
        return octant(self.down())

    def com_world(self) -> np.ndarray:
        return self.X + self.Q @ self.body.com

    def contacts(self, tol_mm: float = 1.0) -> list[str]:
        """Crawl coils whose ring ends are within tol of the ground plane."""
        world = {c: (self.X + self.Q @ p) @ self.normal for c, p in self.body.ends.items()}
        low = float(((self.X + self.body.points @ self.Q.T) @ self.normal).min())
        return sorted(c for c, h in world.items() if h - low < tol_mm)

    def _touch(self) -> None:
        low = ((self.X + self.points_world_rel()) @ self.normal).min()
        self.X = self.X - low * self.normal

    def points_world_rel(self) -> np.ndarray:
        return self.body.points @ self.Q.T

    def potential(self, Q: np.ndarray, X: np.ndarray) -> float:
        return float((X + Q @ self.body.com)[2])

    # ---- motion ----
    def settle(self, max_iter: int = 5000) -> int:
        """Roll while a small rotation about the lowest point lowers the centre of mass: each
        iteration tries 24 horizontal axes at once and takes the best; the angle halves from 2
        to 0.02 degrees when none lowers it. Returns the iterations used."""
        t1 = np.cross(self.normal, [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(self.normal, t1)
        angles = np.linspace(0, 2 * math.pi, 24, endpoint=False)
        axes = np.cos(angles)[:, None] * t1 + np.sin(angles)[:, None] * t2
        step = math.radians(2.0)
        mats = _rots(axes, step)
        pts, com = self.body.points, self.body.com
        u = self.potential(self.Q, self.X)
        n = 0
        while n < max_iter and step > math.radians(0.02):
            pw = self.X + pts @ self.Q.T
            c = pw[int(np.argmin(pw @ self.normal))]  # lowest point: the pivot (no slip)
            Qs = mats @ self.Q  # (24, 3, 3)
            Xs = c + (mats @ (self.X - c))  # (24, 3)
            nb = np.einsum("kij,i->kj", Qs, self.normal)  # the plane normal in body coordinates
            heights = nb @ pts.T + (Xs @ self.normal)[:, None]
            Xs = Xs - heights.min(axis=1)[:, None] * self.normal  # back onto the plane
            pot = Xs[:, 2] + np.einsum("kij,j->ki", Qs, com)[:, 2]
            k = int(np.argmin(pot))
            if pot[k] < u - 1e-9:
                u, self.Q, self.X = float(pot[k]), Qs[k], Xs[k]
            else:
                step /= 2
                mats = _rots(axes, step)
            n += 1
        return n

    def apply(self, contractions: dict[str, float]) -> None:
        """Deform the body (coils -> contraction in mm; others relaxed), keep the lowest point on
        the ground, and roll to rest."""
        self.body = Body(dict(contractions))
        self._touch()
        self.settle()


def where(d, tol: float = 0.05) -> str:
    """Where body down direction d points: an octant "S1-11", a vertex "vertex A001" (two
    components within tol of 0) or an edge "edge A011" (one component within tol)."""
    d = np.asarray(d, dtype=float)
    d = d / np.linalg.norm(d)
    small = [i for i in range(3) if abs(d[i]) < tol]
    if not small:
        return octant(d)
    v = [0 if i in small else (1 if d[i] > 0 else -1) for i in range(3)]
    return ("vertex " if len(small) == 2 else "edge ") + coil_name(v)


def _signs(label: str) -> list[int]:
    return [int(x) for x in re.findall(r"-?1", label[1:])]


def _neg(name: str) -> str:
    return coil_name([-c for c in digits(name)])


def pivot_steps(start: str, target: str) -> list[list[str]]:
    """The geometric design of a pivot between neighbouring octants (one sign flipped), over
    the end X of the diagonal coil they share (docs/sphere-patterns.md), as three coil sets:

    1. squash along X (X and its opposite): the body tips up onto X;
    2. overlap: the squashes of step 3 build up while step 1's still holds;
    3. squash along the two other contacts of the target face (each with its opposite): the
       body falls from X onto the target face, whose contacts these are.

    Step 3 holds the squash of the next pivot (over one of those contacts), so pivots chain
    with no rest between them (as the ring's BF hands one squash to the next).
    """
    s, t = _signs(start), _signs(target)
    flips = [i for i in range(3) if s[i] != t[i]]
    if len(flips) != 1:
        raise ValueError(f"{start} -> {target}: not neighbours (one sign must differ)")
    cross = coil_name([0 if i in flips else s[i] for i in range(3)])
    near = [c for c in diagonal_contacts(target) if c != cross]
    pairs = [c for n in near for c in (n, _neg(n))]
    return [[cross, _neg(cross)], [cross, _neg(cross), *pairs], pairs]


def vertex_steps(start: str, target: str, middle: str | None = None) -> list[list[str]]:
    """The design of a transition between octants opposite at a vertex V (two signs flipped):
    two pivots around V, over the two edges that meet at V (V stays a vertex of every face
    visited), as five coil sets: the first pivot's three steps, then the second pivot's steps
    2 and 3 (its step 1, the squash on its pivot, is already held by the first pivot's step 3).

    `middle`: the octant between (a neighbour of both); default: flip the first differing
    sign first (S111 -> S-111 -> S-1-11 around A001).

    A direct roll over V (the down direction through V, the centre at height R) was tried
    first: the twin does not produce it (docs/sphere-patterns.md)."""
    s, t = _signs(start), _signs(target)
    flips = [i for i in range(3) if s[i] != t[i]]
    if len(flips) != 2:
        raise ValueError(f"{start} -> {target}: not opposite at a vertex (two signs must differ)")
    if middle is None:
        m = list(s)
        m[flips[0]] = t[flips[0]]
        middle = "S" + "".join(str(x) for x in m)
    ms = _signs(middle)
    if (
        sum(a != b for a, b in zip(s, ms, strict=True)) != 1
        or sum(a != b for a, b in zip(ms, t, strict=True)) != 1
    ):
        raise ValueError(f"{middle} is not between {start} and {target}")
    first, second = pivot_steps(start, middle), pivot_steps(middle, target)
    return first + second[1:]


def transition_steps(start: str, target: str) -> list[list[str]]:
    """Neighbours: `pivot_steps`; opposite at a vertex: `vertex_steps`."""
    s, t = _signs(start), _signs(target)
    n = sum(a != b for a, b in zip(s, t, strict=True))
    if n == 1:
        return pivot_steps(start, target)
    if n == 2:
        return vertex_steps(start, target)
    raise ValueError(f"{start} -> {target}: not neighbours nor opposite at a vertex")


def vertex_of(start: str, target: str) -> str:
    """The axial coil at the vertex shared by two octants opposite at a vertex."""
    s, t = _signs(start), _signs(target)
    return coil_name([s[i] if s[i] == t[i] else 0 for i in range(3)])


def play(steps, start: str = "S111", contraction_mm: float = 12.0, yaw_deg: float = 0.0,
         slope_deg: float = 0.0, relax: bool = True) -> list[dict]:  # fmt: skip
    """Quasi-static play of a pattern's steps (lists of coils on): after each step (and, with
    `relax`, after all coils are off at the end) the octant, the contacts and the centre of mass.
    Jump coils are ignored (the model has no chords)."""
    r = Roller(start, yaw_deg, slope_deg)
    out = [_snapshot(r, "start")]
    for k, on in enumerate(steps):
        r.apply({c: contraction_mm for c in on if c.startswith("A")})
        out.append(_snapshot(r, f"step {k + 1}"))
    if relax:
        r.apply({})
        out.append(_snapshot(r, "relaxed"))
    return out


def _snapshot(r: Roller, what: str) -> dict:
    d = r.down()
    try:
        label = octant(d)
    except ValueError:
        label = None
    return {
        "what": what,
        "down": d.round(4).tolist(),
        "octant": label,
        "where": where(d),
        "contacts": r.contacts(),
        "com_mm": r.com_world().round(2).tolist(),
    }
