"""Packings of spheres (disks in 2D) for the grain-scale solver: regular lattices, random packings
at a target porosity, gravity deposition by DEM, polydisperse sizes drawn from a gradation
curve, the filter-test column of the report (Fig. 69-70, Table 7) and porosity profiles (Fig. 59).

Random packing at a prescribed porosity (:func:`random_packing`) is a geometric algorithm of the
force-biased family (Jodrey & Tory 1985; Moscinski, Bargiel, Rycerz & Jacobs 1989): particles
start at random positions with radii scaled down, and the radii are inflated while every sweep
pushes overlapping pairs (and walls) apart along their centre line, weighted by volume. It is
not the event-driven Lubachevsky-Stillinger / Donev et al. (2005) algorithm the report used; it
reaches the same range of porosities (monodisperse random close packing, porosity ~0.36) and a
target above it exactly, and it reports an impossible target (the packing jams before the radii
reach full size) as an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import InputError, SimulationError
from . import contacts as ct


@dataclass
class Packing:
    """Sphere centres, radii and the box they were packed in (periodic axes wrap)."""

    position: np.ndarray  # (N, 3) [m]
    radius: np.ndarray  # (N,) [m]
    lo: np.ndarray  # (3,)
    lengths: np.ndarray  # (3,)
    periodic: tuple
    ndim: int = 3
    info: dict | None = None

    @property
    def count(self) -> int:
        return self.radius.size

    def solid_volume(self) -> float:
        if self.ndim == 2:
            return float(np.pi * (self.radius**2).sum())
        return float(4.0 / 3.0 * np.pi * (self.radius**3).sum())

    def box_volume(self) -> float:
        return float(np.prod(self.lengths[: self.ndim]))

    def porosity(self) -> float:
        """1 - solid volume / box volume (parts of spheres sticking out of a walled box count)."""
        return 1.0 - self.solid_volume() / self.box_volume()


def spatial_order(position, radius) -> np.ndarray:
    """Permutation that sorts particles by the cell (two mean diameters wide) they lie in, z
    slowest: neighbours end up close in memory, which speeds the contact loops (as LAMMPS's
    atom sorting does)."""
    if len(radius) == 0:
        return np.zeros(0, np.int64)
    cell = 4.0 * float(np.mean(radius))
    c = np.floor((position - position.min(axis=0)) / cell).astype(np.int64)
    return np.lexsort((c[:, 0], c[:, 1], c[:, 2]))


# --- sizes from a gradation curve --------------------------------------------------------------
def _passing_interpolant(sizes, passing):
    sizes = np.asarray(sizes, float)
    passing = np.asarray(passing, float)
    if sizes.ndim != 1 or sizes.size < 2 or sizes.size != passing.size:
        raise InputError("gradation", "needs at least two (size, percent passing) points of equal length", ">= 2 points")
    if (sizes <= 0).any():
        raise InputError("gradation.sizes", "sieve sizes must be positive", "> 0 m")
    order = np.argsort(sizes)
    sizes, passing = sizes[order], passing[order]
    if passing.max() > 1.0 + 1e-12:
        passing = passing / 100.0  # given in percent
    if (np.diff(passing) < -1e-12).any():
        raise InputError("gradation.passing", "percent passing must not decrease with size", "non-decreasing")
    if passing[-1] <= passing[0]:
        raise InputError("gradation.passing", "the curve is flat", "increasing between the smallest and largest size")
    return np.log(sizes), passing


def gradation_diameters(sizes, passing, solid_volume: float, rng=None, d_min: float | None = None,
                        d_max: float | None = None, ndim: int = 3) -> np.ndarray:
    """Diameters [m] whose *mass* gradation follows the curve ``(sizes, passing)`` (passing in %
    or as fractions, log-linear between sieves), truncated to [d_min, d_max], drawn until their
    solid volume reaches ``solid_volume``. The mass distribution is converted to a number
    distribution with weight 1/d^3 (1/d^2 in 2D) per size class, so fine grains are numerous."""
    rng = np.random.default_rng(rng)
    logd, frac = _passing_interpolant(sizes, passing)
    lo = math.log(d_min) if d_min else logd[0]
    hi = math.log(d_max) if d_max else logd[-1]
    lo = max(lo, logd[0])
    hi = min(hi, logd[-1])
    if not hi > lo:
        raise InputError("gradation.d_min", "the truncation leaves no sizes", f"d_min < {math.exp(logd[-1]):.4g} m")
    edges = np.linspace(lo, hi, 801)
    mass = np.diff(np.interp(edges, logd, frac))
    if mass.sum() <= 0:
        raise InputError("gradation", "no mass between d_min and d_max", "a curve rising inside the range")
    mid = np.exp(0.5 * (edges[1:] + edges[:-1]))
    power = 3 if ndim == 3 else 2
    number = mass / mid**power
    number /= number.sum()
    unit = (np.pi / 6.0) if ndim == 3 else (np.pi / 4.0)
    mean_vol = float((number * unit * mid**power).sum())
    out = []
    total = 0.0
    while total < solid_volume:
        k = max(16, int(1.1 * (solid_volume - total) / mean_vol) + 1)
        cls = rng.choice(mid.size, size=k, p=number)
        d = np.exp(edges[cls] + rng.random(k) * (edges[1] - edges[0]))
        vol = unit * d**power
        cum = total + np.cumsum(vol)
        take = int(np.searchsorted(cum, solid_volume)) + 1
        out.append(d[:take])
        total = float(cum[min(take, k) - 1])
    return np.concatenate(out)


def mass_passing(diameters, sizes, ndim: int = 3) -> np.ndarray:
    """Mass percent of ``diameters`` finer than each of ``sizes`` (a sieve analysis of a packing)."""
    d = np.asarray(diameters, float)
    w = d**3 if ndim == 3 else d**2
    return np.array([100.0 * w[d <= s].sum() / w.sum() for s in np.atleast_1d(sizes)])


# --- regular lattices ---------------------------------------------------------------------------
def regular_packing(kind: str, diameter: float, cells=(4, 4, 4), spacing: float | None = None) -> Packing:
    """``kind``: "sc", "bcc", "fcc" (3D), "square", "hex" (2D): ``cells`` unit cells per axis of
    touching spheres (or lattice ``spacing`` between nearest neighbours), periodic box."""
    r = 0.5 * diameter
    s = spacing or diameter
    cells = tuple(int(c) for c in cells)
    if kind in ("sc", "bcc", "fcc"):
        a = {"sc": s, "bcc": 2 * s / math.sqrt(3), "fcc": s * math.sqrt(2)}[kind]
        basis = {"sc": [(0, 0, 0)], "bcc": [(0, 0, 0), (0.5, 0.5, 0.5)],
                 "fcc": [(0, 0, 0), (0.5, 0.5, 0), (0.5, 0, 0.5), (0, 0.5, 0.5)]}[kind]
        grid = np.stack(np.meshgrid(*[np.arange(c) for c in cells[:3]], indexing="ij"), -1).reshape(-1, 3)
        pos = (grid[:, None, :] + np.asarray(basis)[None]).reshape(-1, 3) * a + 0.25 * a
        lengths = np.asarray(cells[:3], float) * a
        return Packing(pos, np.full(len(pos), r), np.zeros(3), lengths, (True, True, True), 3, {"kind": kind})
    if kind in ("square", "hex"):
        nx, ny = cells[0], cells[1]
        if kind == "square":
            g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij"), -1).reshape(-1, 2) * s + 0.5 * s
            lengths = np.array([nx * s, ny * s, 0.0])
        else:
            if ny % 2:
                raise InputError("cells[1]", "a periodic hexagonal packing needs an even number of rows", "even")
            dy = s * math.sqrt(3) / 2
            i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
            g = np.column_stack([(i + 0.5 * (j % 2)).ravel() * s + 0.25 * s, j.ravel() * dy + 0.5 * dy])
            lengths = np.array([nx * s, ny * dy, 0.0])
        pos = np.column_stack([g, np.zeros(len(g))])
        return Packing(pos, np.full(len(pos), r), np.zeros(3), lengths, (True, True, False), 2, {"kind": kind})
    raise InputError("packing.kind", f"unknown lattice {kind!r}", "sc, bcc, fcc, square, hex")


# --- random packing by inflation ------------------------------------------------------------------
@njit(cache=True)
def _relax(pos, radius, scale, start, nbr, lo, lengths, periodic, ndim, disp, ref):
    """One Jacobi sweep of overlap removal at radii scale x radius. Returns the largest overlap
    relative to the smaller scaled radius before the sweep, the mean relative overlap per
    particle, and the largest displacement from ``ref`` (the positions at the last list build)."""
    n = pos.shape[0]
    disp[:] = 0.0
    worst = 0.0
    total = 0.0
    for i in range(n):
        ri = scale * radius[i]
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            rj = scale * radius[j]
            dx, dy, dz = ct.separation(pos, i, j, lengths, periodic)
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            ov = ri + rj - d
            if ov <= 0.0:
                continue
            rel = ov / min(ri, rj)
            total += rel
            if rel > worst:
                worst = rel
            if d == 0.0:
                dx, dy, dz, d = 1e-9 * ri, 0.0, 0.0, 1e-9 * ri
            vi = ri**ndim
            vj = rj**ndim
            wi = vj / (vi + vj)  # the smaller particle moves more
            wj = vi / (vi + vj)
            # Gauss-Seidel: separate the pair at once (converges much faster than Jacobi near
            # jamming); each pair is separated exactly, weighted by volume
            f = 1.0 * ov / d
            pos[i, 0] += f * wi * dx
            pos[i, 1] += f * wi * dy
            pos[i, 2] += f * wi * dz
            pos[j, 0] -= f * wj * dx
            pos[j, 1] -= f * wj * dy
            pos[j, 2] -= f * wj * dz
    for i in range(n):
        for a in range(ndim):
            if not periodic[a] and lengths[a] > 0:
                r = scale * radius[i]
                lo_a = lo[a] + r
                hi_a = lo[a] + lengths[a] - r
                if pos[i, a] < lo_a:
                    rel = (lo_a - pos[i, a]) / r
                    if rel > worst:
                        worst = rel
                    pos[i, a] = lo_a
                elif pos[i, a] > hi_a:
                    rel = (pos[i, a] - hi_a) / r
                    if rel > worst:
                        worst = rel
                    pos[i, a] = hi_a
    moved = 0.0
    for i in range(n):
        m = 0.0
        for a in range(ndim):
            m += (pos[i, a] - ref[i, a]) ** 2
        if m > moved:
            moved = m
    return worst, total / n, math.sqrt(moved)


def random_packing(radius, lengths, periodic=(True, True, True), lo=(0.0, 0.0, 0.0), ndim: int = 3, rng=None,
                   overlap_tolerance: float = 1e-3, max_sweeps: int = 60_000, initial=None) -> Packing:
    """Random packing of spheres of radii ``radius`` in the box ``lo + [0, lengths]``
    (non-periodic axes are walls). The porosity is fixed by the radii and the box; a target
    that cannot be reached (the packing jams before the radii reach full size) raises
    :class:`InputError` with the porosity reached. ``initial``: starting centres (else uniform)."""
    rng = np.random.default_rng(rng)
    radius = np.ascontiguousarray(np.asarray(radius, float).ravel())
    n = radius.size
    lengths = np.asarray(lengths, float).copy()
    lo = np.asarray(lo, float)
    if ndim == 2:
        lengths[2] = 0.0
    if (lengths[:ndim] <= 0).any():
        raise InputError("packing.lengths", f"{lengths[:ndim]}", "> 0 m on every axis")
    per = np.array([bool(periodic[a]) and a < ndim for a in range(3)])
    for a in range(ndim):
        if not per[a] and lengths[a] < 2 * radius.max():
            raise InputError(f"packing.lengths[{a}]", "the box is narrower than the largest particle",
                             f">= {2 * radius.max():.4g} m")
    volume = np.prod(lengths[:ndim])
    unit = 4.0 / 3.0 * np.pi if ndim == 3 else np.pi
    solid = unit * float((radius**ndim).sum())
    target_porosity = 1.0 - solid / volume
    limit = 0.30 if ndim == 3 else 0.16
    if target_porosity < limit:
        raise InputError("packing.porosity", f"{target_porosity:.3f} is below what a random packing of "
                         "spheres reaches", f">= {limit} (random close packing ~0.36 monodisperse in 3D, ~0.16 in 2D)")
    if initial is None:
        pos = np.zeros((n, 3))
        pos[:, :ndim] = lo[:ndim] + rng.random((n, ndim)) * lengths[:ndim]
        for a in range(ndim):
            if not per[a]:
                pos[:, a] = np.clip(pos[:, a], lo[a] + radius, lo[a] + lengths[a] - radius)
    else:
        pos = np.ascontiguousarray(np.asarray(initial, float).reshape(n, 3)).copy()
    if ndim == 2:
        pos[:, 2] = 0.0
    phi = 1.0 - target_porosity
    scale = min(1.0, (0.2 / phi) ** (1.0 / ndim))
    growth = 0.01
    disp = np.zeros_like(pos)
    rmax = float(radius.max())
    sweeps = 0
    stuck = 0
    best = 0.0
    done = False
    while not done:
        for a in range(ndim):
            if per[a]:
                pos[:, a] = lo[a] + np.mod(pos[:, a] - lo[a], lengths[a])
        skin = 0.4 * rmax * scale
        start, nbr = _neighbours(pos, radius * scale, skin, lo, lengths, per, rmax * scale, ndim)
        ref = pos.copy()
        built_at = scale
        while True:
            worst, mean, moved = _relax(pos, radius, scale, start, nbr, lo, lengths, per, ndim, disp, ref)
            sweeps += 1
            if scale >= 1.0 and worst < overlap_tolerance:
                done = True
                break
            if worst < 10 * overlap_tolerance:
                best = max(best, scale)
            # grow while the typical overlap is small (the single worst pair of a large packing
            # must not hold everybody back); otherwise slow the growth down
            if scale < 1.0 and mean < 2e-3 and worst < 0.1:
                scale = min(1.0, scale * (1.0 + growth))
                growth = min(0.02, growth * 1.2)
                stuck = 0
            else:
                growth = max(1e-4, growth * 0.9)
                stuck += 1
            if sweeps > max_sweeps or stuck > 20000:
                break
            # the list holds while displacements and radius growth stay inside the skin
            if 2 * moved + 2 * rmax * (scale - built_at) > skin:
                break
        if done:
            break
        if sweeps > max_sweeps or stuck > 20000:
            reached = 1.0 - (1.0 - target_porosity) * best**ndim
            raise InputError("packing.porosity", f"the random packing jammed at porosity {reached:.4f} (overlaps "
                             f"below {10 * overlap_tolerance:.1%} of a radius) before reaching the target "
                             f"{target_porosity:.4f}; {sweeps} sweeps", f"> {reached:.3f} for these sizes "
                             "(or gravity_deposition for denser packs)")
    for a in range(ndim):
        if per[a]:
            pos[:, a] = lo[a] + np.mod(pos[:, a] - lo[a], lengths[a])
    info = {"algorithm": "force-biased inflation", "sweeps": sweeps, "max_overlap": float(worst)}
    order = spatial_order(pos, radius)
    return Packing(np.ascontiguousarray(pos[order]), np.ascontiguousarray(radius[order]), lo.copy(), lengths,
                   tuple(bool(x) for x in per), ndim, info)


def _neighbours(pos, radius, skin, lo, lengths, periodic, max_radius, ndim):
    from .dem import _rebuild

    return _rebuild(pos, radius, skin, lo, lengths, periodic, max_radius, ndim)


def random_packing_porosity(diameters_or_gradation, porosity: float, lengths, periodic=(True, True, True),
                            lo=(0.0, 0.0, 0.0), ndim: int = 3, rng=None, **kw) -> Packing:
    """Random packing of a box at ``porosity``: either a single diameter (monodisperse) or a
    gradation ``(sizes, percent_passing)`` from which enough grains are drawn."""
    if not (0.0 < porosity < 1.0):
        raise InputError("packing.porosity", f"{porosity}", "0 < porosity < 1")
    lengths = np.asarray(lengths, float)
    volume = float(np.prod(lengths[:ndim]))
    target = (1.0 - porosity) * volume
    rng = np.random.default_rng(rng)
    if np.isscalar(diameters_or_gradation):
        d = float(diameters_or_gradation)
        unit = np.pi / 6 * d**3 if ndim == 3 else np.pi / 4 * d**2
        n = max(1, int(round(target / unit)))
        radius = np.full(n, 0.5 * d)
    else:
        sizes, passing = diameters_or_gradation
        radius = 0.5 * gradation_diameters(sizes, passing, target, rng, ndim=ndim, d_min=kw.pop("d_min", None),
                                           d_max=kw.pop("d_max", None))
        unit = 4 / 3 * np.pi if ndim == 3 else np.pi
        radius *= (target / (unit * (radius**ndim).sum())) ** (1.0 / ndim)  # hit the porosity exactly
    return random_packing(radius, lengths, periodic, lo, ndim, rng, **kw)


# --- gravity deposition -------------------------------------------------------------------------
def _settle_pour(dem, fall: float, threshold: float, max_time: float | None, progress: bool) -> None:
    """Run a pour until it has settled: at least half the column's fall time (``fall`` [s]) and
    a kinetic energy below ``threshold`` [J], or ``max_time`` (default 10 falls), in chunks of
    2 % of a fall."""

    def settled(d):
        return d.time > 0.5 * fall and d.kinetic_energy() < threshold

    chunk = max(50, int(0.02 * fall / dem.dt))
    dem.run(max_time or 10 * fall, chunk=chunk, callback=settled, progress=progress)


def gravity_deposition(radius, lateral, ndim: int = 3, density: float = 2500.0, friction: float = 0.0,
                       restitution: float = 0.3, material: ct.ContactMaterial | None = None, gravity: float = 9.81,
                       terminal_velocity: float = 0.1, rough_floor: bool = True, rng=None,
                       settle_ratio: float = 1e-6, max_time: float | None = None,
                       progress: bool = False) -> tuple[Packing, dict]:
    """Pour spheres of radii ``radius`` under gravity onto a floor at z = 0 (y in 2D) in a box
    periodic in the lateral directions (``lateral`` lengths) and let them settle by DEM.

    The grains start at random at a 30 % solid fraction in a column and fall through a still
    fluid modelled by a background drag with ``terminal_velocity`` (as filters are placed
    under water), so impacts stay gentle. ``rough_floor``: the floor is a layer of fixed grains
    (a random 2D packing at area fraction 0.5) that stops the flat-wall crystallisation of
    monodisperse packs. Settled when the kinetic energy per grain is below ``settle_ratio``
    m g d. ``material`` defaults to a linear contact with ``friction`` and ``restitution`` and a
    stiffness keeping overlaps below about 0.2 % of a radius under the pack weight and 2 % at impact."""
    from .dem import DEM, DomainBox
    from .particles import Particles

    rng = np.random.default_rng(rng)
    radius = np.asarray(radius, float).ravel()
    lateral = np.atleast_1d(np.asarray(lateral, float))
    if lateral.size < ndim - 1 or (lateral[: ndim - 1] <= 0).any():
        raise InputError("deposition.lateral", f"{lateral}", f"{ndim - 1} positive lengths")
    if not terminal_velocity > 0:
        raise InputError("deposition.terminal_velocity", f"{terminal_velocity}", "> 0 m/s")
    up = ndim - 1
    n = radius.size
    unit = 4 / 3 * np.pi if ndim == 3 else np.pi
    solid = unit * float((radius**ndim).sum())
    area = float(np.prod(lateral[: ndim - 1]))
    h_settled = solid / (0.6 * area)
    lengths = np.zeros(3)
    lengths[: ndim - 1] = lateral[: ndim - 1]
    r_mean = float(radius.mean())
    floor_lift = 1.0 * r_mean if rough_floor else 0.0
    lengths[up] = max(h_settled / 0.3 * 0.6, 4 * radius.max())
    per = tuple(a != up and a < ndim for a in range(3))
    loose = random_packing(radius, lengths, periodic=per, ndim=ndim, rng=rng, overlap_tolerance=1e-4)
    loose.position[:, up] += floor_lift
    radius = loose.radius  # sorted spatially with the positions (a polydisperse pour needs the pairs kept)
    mass = density * (unit * radius**ndim)
    d_mean = 2 * r_mean
    drag = gravity / terminal_velocity
    if material is None:
        pressure = float(mass.sum()) * gravity / area
        k_static = pressure * (np.pi * r_mean**2 if ndim == 3 else 2 * r_mean) / (0.002 * float(radius.min()))
        m_min = float(mass.min())
        k_impact = m_min * terminal_velocity**2 / (0.02 * float(radius.min())) ** 2
        material = ct.ContactMaterial(model="linear", normal_stiffness=max(k_static, k_impact), restitution=restitution,
                                      friction=friction)
    pos = loose.position
    rad = radius
    fixed = np.zeros(n, bool)
    if rough_floor:
        r_floor = np.full(max(1, int(0.5 * area / (np.pi * r_mean**2 if ndim == 3 else 2 * r_mean))), r_mean)
        flat = np.zeros(3)
        flat[: ndim - 1] = lateral[: ndim - 1]
        if ndim == 3:
            fpos = random_packing(r_floor, flat, per, ndim=2, rng=rng).position.copy()
            fpos[:, up] = 0.0
        else:
            xs = np.arange(r_floor.size) * (lateral[0] / r_floor.size) + rng.random(r_floor.size) * 0.1 * r_mean
            fpos = np.column_stack([xs, np.zeros(r_floor.size), np.zeros(r_floor.size)])
        pos = np.vstack([pos, fpos])
        rad = np.concatenate([radius, r_floor])
        fixed = np.concatenate([fixed, np.ones(r_floor.size, bool)])
    part = Particles(pos.copy(), rad, density, fixed, ndim=ndim)
    box = DomainBox((0.0, 0.0, 0.0), tuple(lengths), per)
    normal = [0.0, 0.0, 0.0]
    normal[up] = 1.0
    g = [0.0, 0.0, 0.0]
    g[up] = -gravity
    dem = DEM(part, material, walls=[ct.Wall("plane", point=(0, 0, 0), normal=tuple(normal))], box=box, gravity=g,
              impact_velocity=2 * terminal_velocity, drag=drag)
    fall = lengths[up] / terminal_velocity
    threshold = settle_ratio * float(mass.mean()) * gravity * d_mean * n
    _settle_pour(dem, fall, threshold, max_time, progress)
    free = ~part.fixed
    info = {"steps": dem.steps, "time": dem.time, "dt": dem.dt, "kinetic_energy": dem.kinetic_energy(),
            "settled": bool(dem.kinetic_energy() < threshold), "worst_overlap": dem.stats.worst_overlap,
            "final_overlap": dem.stats.overlap, "stiffness": material.normal_stiffness, "floor_grains": int((~free).sum())}
    top = float((part.position[free, up] + radius).max())
    lengths_out = lengths.copy()
    lengths_out[up] = top
    pack = Packing(part.position[free].copy(), radius.copy(), np.zeros(3), lengths_out, per, ndim, info)
    return pack, info


POLYHEDRON_SHAPES = ("cube", "tetrahedron", "octahedron", "irregular")


def polyhedron_grain(shape: str, diameter: float, rng=None, points: int = 12) -> np.ndarray:
    """Corners (V, 3) of one grain of ``shape`` (one of ``POLYHEDRON_SHAPES``) whose volume is the
    sphere's of ``diameter`` (the equivalent diameter d_v): a cube, a regular tetrahedron or
    octahedron, or an "irregular" grain, the convex hull of ``points`` points uniform on a sphere
    (as the report's irregular grains and ``grains.irregular_bed``)."""
    from scipy.spatial import ConvexHull

    if shape == "cube":
        v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    elif shape == "tetrahedron":
        v = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    elif shape == "octahedron":
        v = np.vstack([np.eye(3), -np.eye(3)])
    elif shape == "irregular":
        if points < 4:
            raise InputError("deposition.points", f"{points}", ">= 4 points per irregular grain")
        v = np.random.default_rng(rng).normal(size=(points, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
    else:
        raise InputError("deposition.shape", f"{shape!r}", ", ".join(POLYHEDRON_SHAPES))
    volume = ConvexHull(v).volume
    return v * (math.pi / 6 * diameter**3 / volume) ** (1.0 / 3.0)


def polyhedron_deposition(shape: str, diameter, count: int | None, lateral, friction: float = 0.5,
                          restitution: float = 0.3, density: float = 2500.0, gravity: float = 9.81,
                          terminal_velocity: float = 0.1, stiffness: float | None = None, points: int = 12,
                          rng=None, settle_ratio: float = 1e-6, max_time: float | None = None,
                          progress: bool = False, container: str = "box") -> dict:
    """Pour ``count`` convex polyhedral grains (``polyhedron_grain``: equivalent diameter
    ``diameter``, or one diameter per grain, e.g. drawn from a gradation curve, with ``count``
    None; irregular grains each their own hull) onto a flat floor at z = 0 in a box
    periodic in x and y (``lateral`` lengths), or with ``container`` "cylinder" into a round
    column of diameter ``lateral[0]`` about the z axis (a permeameter's mould: a cylinder wall,
    :func:`~damcrack.grains.polyhedron_contacts.revolved_overlap`), and let them settle by the polyhedron DEM
    (:mod:`.polyhedron_contacts`, linear law on the mean depth, Coulomb ``friction`` on grains and
    floor). As :func:`gravity_deposition`: the grains start at random orientations in a loose
    column (their circumscribed spheres at a 30 % fraction) and fall through a still fluid (a
    background drag with ``terminal_velocity``); settled when the kinetic energy per grain is
    below ``settle_ratio`` m g d. The default stiffness keeps the mean depth under the pack's
    weight near 0.2 % of d and at impact near 2 %.

    Returns a dict: ``particles`` (the settled :class:`~damcrack.grains.particles.Particles`),
    ``geometry`` (their contact geometry at the end), ``lengths`` (box, z the highest corner),
    ``solid_fraction`` and ``porosity`` of the bulk (the slab from 2 d above the floor to 2 d
    below the highest corner, or the pack's middle half if it is thinner than 8 d, by exact
    clipping), and the run's figures."""
    from .dem import DEM, DomainBox
    from .particles import Particles

    rng = np.random.default_rng(rng)
    sizes = np.atleast_1d(np.asarray(diameter, float)).ravel()
    count = int(sizes.size if count is None else count)
    if count < 1:
        raise InputError("deposition.count", f"{count}", ">= 1 grain")
    if sizes.size == 1:
        sizes = np.full(count, sizes[0])
    if sizes.size != count:
        raise InputError("deposition.diameter", f"{sizes.size} diameters for {count} grains", "one, or one per grain")
    if not (np.isfinite(sizes).all() and (sizes > 0).all()):
        raise InputError("deposition.diameter", f"{sizes.min()}", "> 0 m")
    diameter = float(sizes[0]) if np.all(sizes == sizes[0]) else float(sizes.mean())
    lateral = np.atleast_1d(np.asarray(lateral, float))
    if container not in ("box", "cylinder"):
        raise InputError("deposition.container", container, "box (periodic sides) or cylinder")
    round_column = container == "cylinder"
    if round_column:
        if lateral.size < 1 or not lateral[0] > 0:
            raise InputError("deposition.lateral", f"{lateral}", "the column's diameter, > 0 m")
        lateral = np.array([lateral[0], lateral[0]])
    if lateral.size < 2 or (lateral[:2] <= 0).any():
        raise InputError("deposition.lateral", f"{lateral}", "2 positive lengths [m]")
    if not terminal_velocity > 0:
        raise InputError("deposition.terminal_velocity", f"{terminal_velocity}", "> 0 m/s")
    if shape == "irregular":
        corners = [polyhedron_grain(shape, d, rng, points) for d in sizes]
    elif np.all(sizes == sizes[0]):
        corners = [polyhedron_grain(shape, diameter)] * count
    else:
        unit = polyhedron_grain(shape, 1.0)
        corners = [unit * d for d in sizes]
    from .particles import polyhedron_properties

    props = [polyhedron_properties(v) for v in corners]
    circum = np.array([pr["circumradius"] for pr in props])
    if round_column:
        R = 0.5 * float(lateral[0])
        r_max = float(circum.max())
        if not R > 2.0 * r_max:
            raise InputError("deposition.lateral", f"a column {2 * R:g} m across for grains of circumradius "
                             f"{r_max:g} m", "a diameter > 4 circumradii")
        area = math.pi * R * R
        # the loose start: spheres of the largest circumradius at random in the square about the
        # column, those inside it kept, the lowest ``count`` taken
        spare = int(math.ceil(1.3 * count * 4.0 / math.pi * (R / (R - r_max)) ** 2)) + 8
        column = 4.0 / 3.0 * math.pi * r_max**3 * spare / (0.3 * 4.0 * R * R)
        lengths = np.array([2 * R, 2 * R, max(column, 4 * r_max)])
        loose = random_packing(np.full(spare, r_max), lengths, periodic=(False, False, False), lo=(-R, -R, 0.0),
                               rng=rng, overlap_tolerance=1e-4)
        inside = np.flatnonzero(np.hypot(loose.position[:, 0], loose.position[:, 1]) < R - r_max)
        if inside.size < count:
            raise SimulationError(f"deposition: the loose start found room for {inside.size} of {count} grains in "
                                  "the column")
        pos = loose.position[inside[np.argsort(loose.position[inside, 2], kind="stable")[:count]]]
        pos = pos[rng.permutation(count)]
    else:
        area = float(lateral[0] * lateral[1])
        column = 4.0 / 3.0 * math.pi * float((circum**3).sum()) / (0.3 * area)
        lengths = np.array([lateral[0], lateral[1], max(column, 4 * circum.max())])
        loose = random_packing(circum, lengths, periodic=(True, True, False), rng=rng, overlap_tolerance=1e-4)
        order = np.argsort(loose.radius, kind="stable")  # random_packing sorts spatially: keep each hull with its sphere
        radius_order = np.argsort(circum, kind="stable")
        pos = np.empty((count, 3))
        pos[radius_order] = loose.position[order]
    q = rng.normal(size=(count, 4))
    grains = Particles.polyhedra(pos, corners, density, orientation=q, properties=props)
    # each hull's centroid was put at its sphere's centre (the hull lies within the circumradius)
    mass = grains.mass
    drag = gravity / terminal_velocity
    if stiffness is None:
        pressure = float(mass.sum()) * gravity / area
        k_static = pressure * (math.pi / 4 * diameter**2) / (0.002 * float(sizes.min()))
        k_impact = float(mass.min()) * terminal_velocity**2 / (0.02 * float(sizes.min())) ** 2
        stiffness = max(k_static, k_impact)
    material = ct.ContactMaterial(model="linear", normal_stiffness=stiffness, restitution=restitution,
                                  friction=friction)
    walls = [ct.Wall("plane", point=(0, 0, 0), normal=(0, 0, 1))]
    if round_column:
        box = DomainBox((-R, -R, 0.0), tuple(lengths), (False, False, False))
        walls.append(ct.Wall("cylinder", point=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), radius=R, inside=True))
    else:
        box = DomainBox((0.0, 0.0, 0.0), tuple(lengths), (True, True, False))
    dem = DEM(grains, material, walls=walls, box=box, gravity=(0.0, 0.0, -gravity), drag=drag)
    fall = lengths[2] / terminal_velocity
    threshold = settle_ratio * float(mass.mean()) * gravity * diameter * count
    _settle_pour(dem, fall, threshold, max_time, progress)
    geo = dem.geometry
    geo.update(grains.position, grains.orientation)
    top = float(geo.extent(2)[1].max())
    skip = min(2.0 * diameter, 0.25 * top)  # a thin pack keeps its middle half
    lo, hi = skip, top - skip
    info = {"steps": dem.steps, "time": dem.time, "dt": dem.dt, "kinetic_energy": dem.kinetic_energy(),
            "settled": bool(dem.kinetic_energy() < threshold), "worst_overlap": dem.stats.worst_overlap,
            "final_overlap": dem.stats.overlap, "stiffness": stiffness, "top": top}
    below = geo.volumes_below([lo, hi])
    solid = float(below[1] - below[0]) / (area * (hi - lo))
    out_lengths = lengths.copy()
    out_lengths[2] = top
    info.update(particles=grains, geometry=geo, lengths=out_lengths, solid_fraction=solid, porosity=1.0 - solid,
                shape=shape, diameter=diameter, count=count, friction=friction, bulk_slab=(lo, hi),
                container=container, cross_section=area)
    if round_column:
        info["column_diameter"] = 2 * R
        info["radial_profile"] = polyhedron_radial_profile(geo, R, lo, hi, dem.wall_array[1, 10])
    return info


def polyhedron_radial_profile(geometry, radius: float, z_lo: float, z_hi: float, facets: int, bins: int = 40):
    """Porosity of a round column of polyhedra in rings about the z axis, between heights z_lo and
    z_hi: the solid beyond each ring radius is the grains' part outside a cylinder of that radius
    (:func:`~damcrack.grains.polyhedron_contacts.revolved_overlap`, the cylinder as its prism of
    ``facets`` sides, exact for the prism), clipped to the slab by two planes. Returns (ring
    centres [m], porosity)."""
    from . import contacts as ct
    from . import polyhedron_contacts as hc

    edges = np.linspace(0.0, radius, bins + 1)
    beyond = hc.solid_beyond_radii(geometry.vertices, geometry.n_vertices, geometry.loops, geometry.counts,
                                   geometry.n_planes, geometry.position, geometry.scale, edges[1:], float(z_lo),
                                   float(z_hi), int(facets), geometry.clip.faces[0], geometry.clip.counts[0],
                                   geometry.clip.tags[0], geometry.clip.cap[0], geometry.clip.angle[0],
                                   geometry.clip.runs[0], ct.WALL_WIDTH)
    below = geometry.volumes_below(np.array([z_lo, z_hi]))
    total = float(below[1] - below[0])
    inside = np.concatenate([[0.0], total - beyond])  # the solid within each edge radius
    ring = np.pi * np.diff(edges**2) * (z_hi - z_lo)
    return 0.5 * (edges[1:] + edges[:-1]), 1.0 - np.diff(inside) / ring


def polyhedron_porosity_profile(geometry, lengths, axis: int = 2, bins: int = 100, cross_section=None):
    """Slab porosity of polyhedra along ``axis`` (exact volumes between slab planes), over the
    box ``[0, lengths]`` (``cross_section`` [m^2]: the slabs' area, default the box's):
    (slab centres, porosity)."""
    edges = np.linspace(0.0, float(lengths[axis]), bins + 1)
    below = geometry.volumes_below(edges, axis)
    cross = float(np.prod([lengths[a] for a in range(3) if a != axis])) if cross_section is None else float(
        cross_section)
    solid = np.diff(below) / (cross * np.diff(edges))
    return 0.5 * (edges[1:] + edges[:-1]), 1.0 - solid


def write_polyhedron_packing(out, result: dict, bins: int = 100) -> dict:
    """Write a poured polyhedron pack: ``grains.vtu`` (every face, fan-triangulated, with the
    grain's index as cell data: ParaView draws the grains), ``grains.csv`` (centroid, quaternion
    body -> world, equivalent diameter), ``porosity_profile.csv``/``.png`` and ``packing.json``.
    Atomic writes."""
    from pathlib import Path

    import meshio

    from ..io import save_figure, write_json, write_meshio, write_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    p, geo = result["particles"], result["geometry"]
    pts, tris, owner = [], [], []
    base = 0
    for i in range(p.count):  # output only: one pass over the grains' faces
        for f in range(int(p.n_planes[i])):
            loop = geo.loops[i, f, : geo.counts[i, f]]
            v = geo.vertices[i, loop]
            pts.append(v)
            m = len(loop)
            tris.extend([(base, base + k, base + k + 1) for k in range(1, m - 1)])
            owner.extend([i] * (m - 2))
            base += m
    mesh = meshio.Mesh(np.vstack(pts), [("triangle", np.array(tris))], cell_data={"grain": [np.array(owner, np.int32)]})
    files = {"vtu": str(write_meshio(out / "grains.vtu", mesh))}
    d_eq = (6.0 / math.pi * p.volume) ** (1.0 / 3.0)
    lines = ["x_m,y_m,z_m,qw,qx,qy,qz,equivalent_diameter_m"]
    lines += [",".join(f"{x:.9e}" for x in (*p.position[i], *p.orientation[i], d_eq[i])) for i in range(p.count)]
    files["csv"] = str(write_text(out / "grains.csv", "\n".join(lines) + "\n"))
    z, eps = polyhedron_porosity_profile(geo, result["lengths"], 2, bins, result.get("cross_section"))
    prof = ["position_m,porosity"] + [f"{a:.9e},{b:.6f}" for a, b in zip(z, eps)]
    files["profile_csv"] = str(write_text(out / "porosity_profile.csv", "\n".join(prof) + "\n"))
    radial = result.get("radial_profile")
    if radial is not None:
        rows = ["radius_m,porosity"] + [f"{a:.9e},{b:.6f}" for a, b in zip(*radial)]
        files["radial_csv"] = str(write_text(out / "radial_porosity.csv", "\n".join(rows) + "\n"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2 if radial is not None else 1, figsize=(8 if radial is not None else 4, 5),
                             squeeze=False)
    ax = axes[0, 0]
    ax.plot(eps, z * 1e3, "-k", lw=1)
    for zb in result["bulk_slab"]:
        ax.axhline(zb * 1e3, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("porosity (slab average)")
    ax.set_ylabel("z [mm]")
    ax.set_xlim(0, 1)
    ax.set_title(f"{p.count} {result['shape']} grains, bulk porosity {result['porosity']:.3f}", fontsize=9)
    if radial is not None:
        ax = axes[0, 1]
        ax.plot(radial[0] * 1e3, radial[1], "-k", lw=1)
        ax.set_xlabel("distance from the column's axis [mm]")
        ax.set_ylabel("porosity (ring average, bulk slab)")
        ax.set_ylim(0, 1)
        ax.set_title(f"column {result['column_diameter'] * 1e3:.3g} mm across", fontsize=9)
    fig.tight_layout()
    files["profile_png"] = str(save_figure(out / "porosity_profile.png", fig))
    keys = ("shape", "count", "diameter", "friction", "porosity", "solid_fraction", "steps", "time", "dt",
            "kinetic_energy", "settled", "worst_overlap", "final_overlap", "stiffness", "top", "container")
    summary = {k: result[k] for k in keys}
    if radial is not None:
        summary["column_diameter_m"] = result["column_diameter"]
    summary.update(box_m=[float(x) for x in result["lengths"]], bulk_slab_m=list(result["bulk_slab"]), files=files)
    files["json"] = str(out / "packing.json")
    write_json(out / "packing.json", summary)
    return summary


def bulk_porosity(packing: Packing, axis: int, skip_bottom: float, skip_top: float, bins: int = 200) -> float:
    """Mean porosity of a poured pack away from the floor and the free surface (``skip_*`` [m])."""
    z, eps = porosity_profile(packing, axis, bins)
    top = packing.lo[axis] + packing.lengths[axis]
    sel = (z > packing.lo[axis] + skip_bottom) & (z < top - skip_top)
    if not sel.any():
        raise InputError("bulk_porosity", "the pack is thinner than the skipped layers", "a taller pack")
    return float(eps[sel].mean())


# --- filter column --------------------------------------------------------------------------------
def filter_column(filter_diameter: float = 1.5e-3, base_diameter: float = 0.4e-3, side: float = 1.5e-2,
                  filter_porosity: float = 0.38, base_porosity: float = 0.9, base_height: float | None = None,
                  filter_gradation=None, base_gradation=None, rng=None) -> tuple[Packing, np.ndarray]:
    """The report's clogging chamber (Figs. 69-70, Table 7): a random filter layer (side^3,
    periodic laterally; 1.5 mm grains at porosity 0.38) with base-soil grains (0.4 mm) placed
    at random above it at porosity 0.9 (solid concentration 0.1), in a box periodic in all
    directions. Returns the packing and a boolean mask of the base-soil grains.
    (The report's text calls the filter "porosity phi_1 = 0.62"; that is its solid fraction.)"""
    rng = np.random.default_rng(rng)
    base_height = base_height or 0.5 * side
    filt = random_packing_porosity(filter_gradation if filter_gradation is not None else filter_diameter,
                                   filter_porosity, (side, side, side), (True, True, True), rng=rng)
    lengths = np.array([side, side, side + base_height])
    base_volume = (1 - base_porosity) * side * side * base_height
    if base_gradation is not None:
        rb = 0.5 * gradation_diameters(*base_gradation, base_volume, rng)
    else:
        rb = np.full(max(1, int(round(base_volume / (np.pi / 6 * base_diameter**3)))), 0.5 * base_diameter)
    # base grains: random packing of their own layer (walls top and bottom keep them off the filter)
    base = random_packing(rb, (side, side, base_height), (True, True, False), lo=(0.0, 0.0, side), rng=rng)
    pos = np.vstack([filt.position, base.position])
    rad = np.concatenate([filt.radius, base.radius])
    mask = np.zeros(rad.size, bool)
    mask[filt.count:] = True
    info = {"filter_count": filt.count, "base_count": base.count, "filter_porosity": filt.porosity(),
            "base_porosity": 1 - base.solid_volume() / (side * side * base_height)}
    return Packing(pos, rad, np.zeros(3), lengths, (True, True, True), 3, info), mask


# --- porosity profiles ----------------------------------------------------------------------------
@njit(cache=True)
def _slab_solid(centre, radius, edges, ndim, out):
    """Solid volume (area in 2D, per unit depth) of spheres in each slab between edges along
    one axis, exact: the integral of the cross-section pi (r^2 - s^2) (2 sqrt(r^2 - s^2) in 2D)."""
    nb = edges.size - 1
    h = edges[1] - edges[0]
    for i in range(centre.size):
        r = radius[i]
        c = centre[i]
        b0 = max(0, int((c - r - edges[0]) / h))
        b1 = min(nb - 1, int((c + r - edges[0]) / h))
        for b in range(b0, b1 + 1):
            s0 = max(edges[b] - c, -r)
            s1 = min(edges[b + 1] - c, r)
            if s1 <= s0:
                continue
            if ndim == 3:
                out[b] += math.pi * (r * r * (s1 - s0) - (s1**3 - s0**3) / 3.0)
            else:
                f1 = s1 * math.sqrt(max(r * r - s1 * s1, 0.0)) + r * r * math.asin(max(-1.0, min(1.0, s1 / r)))
                f0 = s0 * math.sqrt(max(r * r - s0 * s0, 0.0)) + r * r * math.asin(max(-1.0, min(1.0, s0 / r)))
                out[b] += f1 - f0


def porosity_profile(packing: Packing, axis: int, bins: int = 100, lo: float | None = None,
                     hi: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Slab-averaged porosity eps(x_axis) (the report's Fig. 59: eps_1(z) = sum eps dx dy):
    (slab centres, porosity) with the solid volume of each slab integrated exactly."""
    lo = packing.lo[axis] if lo is None else lo
    hi = packing.lo[axis] + packing.lengths[axis] if hi is None else hi
    edges = np.linspace(lo, hi, bins + 1)
    solid = np.zeros(bins)
    c = np.ascontiguousarray(packing.position[:, axis])
    r = np.ascontiguousarray(packing.radius)
    if packing.periodic[axis]:
        L = packing.lengths[axis]
        c = packing.lo[axis] + np.mod(c - packing.lo[axis], L)
        for shift in (-L, 0.0, L):
            _slab_solid(c + shift, r, edges, packing.ndim, solid)
    else:
        _slab_solid(c, r, edges, packing.ndim, solid)
    others = [a for a in range(packing.ndim) if a != axis]
    area = float(np.prod(packing.lengths[others])) if others else 1.0
    porosity = 1.0 - solid / (area * (edges[1] - edges[0]))
    return 0.5 * (edges[1:] + edges[:-1]), porosity


# --- output ---------------------------------------------------------------------------------------
def write_packing(out, pack: Packing, base_mask=None, axis: int | None = None, bins: int = 100) -> dict:
    """Write ``packing.csv`` (x, y, z, radius [m], base flag), ``packing.vtu`` (points with a
    radius field: a ParaView Glyph filter scaled by ``radius`` draws the spheres),
    ``porosity_profile.csv`` and ``porosity_profile.png`` along ``axis`` (default: the vertical,
    z in 3D / y in 2D) and ``packing.json`` (counts, porosity, size statistics). Atomic writes."""
    from pathlib import Path

    import meshio

    from ..io import save_figure, write_json, write_meshio, write_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    axis = pack.ndim - 1 if axis is None else axis
    base = np.zeros(pack.count, bool) if base_mask is None else np.asarray(base_mask, bool)
    lines = ["x_m,y_m,z_m,radius_m,base_soil"]
    lines += [f"{x:.9e},{y:.9e},{z:.9e},{r:.9e},{int(b)}" for (x, y, z), r, b in zip(pack.position, pack.radius, base)]
    files = {"csv": str(write_text(out / "packing.csv", "\n".join(lines) + "\n"))}
    mesh = meshio.Mesh(pack.position, [("vertex", np.arange(pack.count).reshape(-1, 1))],
                       point_data={"radius": pack.radius, "base_soil": base.astype(np.int32)})
    files["vtu"] = str(write_meshio(out / "packing.vtu", mesh))
    z, eps = porosity_profile(pack, axis, bins)
    prof = ["position_m,porosity"] + [f"{a:.9e},{b:.6f}" for a, b in zip(z, eps)]
    files["profile_csv"] = str(write_text(out / "porosity_profile.csv", "\n".join(prof) + "\n"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4, 5))
    ax.plot(eps, z * 1e3, "-k", lw=1)
    ax.set_xlabel("porosity (slab average)")
    ax.set_ylabel(f"{'xyz'[axis]} [mm]")
    ax.set_xlim(0, 1)
    ax.set_title(f"{pack.count} grains, porosity {pack.porosity():.3f}")
    fig.tight_layout()
    files["profile_png"] = str(save_figure(out / "porosity_profile.png", fig))
    d = 2 * pack.radius
    summary = {"count": pack.count, "base_soil_count": int(base.sum()), "dimension": pack.ndim,
               "box_m": pack.lengths[: pack.ndim].tolist(), "periodic": list(pack.periodic[: pack.ndim]),
               "porosity": pack.porosity(), "diameter_min_m": float(d.min()), "diameter_max_m": float(d.max()),
               "diameter_mass_d50_m": float(_mass_quantile(d, 0.5, pack.ndim)),
               "info": {k: v for k, v in (pack.info or {}).items() if isinstance(v, (int, float, str, bool))},
               "files": files}
    write_json(out / "packing.json", summary)
    summary["files"]["json"] = str(out / "packing.json")
    return summary


def _mass_quantile(d, q, ndim):
    order = np.argsort(d)
    w = d[order] ** ndim
    c = np.cumsum(w) / w.sum()
    return d[order][min(int(np.searchsorted(c, q)), d.size - 1)]
