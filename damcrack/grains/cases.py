"""Canned grain-scale cases (``damcrack grains run settling|packed-bed|cubic-array``) and the
builder that turns a scenario into a solver.

- ``settling``: the report's falling disk (Figs. 61-62; Glowinski et al. 2001): d = 0.25 cm in a
  2 x 6 cm closed channel, rho_s / rho_f = 1.25, nu = 0.1 cm^2/s, released at rest at
  (1, 4) cm; 3D: a sphere in a 2 x 6 x 2 cm box (the report's Fig. 62). ``width_m`` widens the
  channel or the box's cross-section, the release point staying at its centre and 4 cm high.
- ``cubic-array``: Stokes flow through a simple cubic array of fixed spheres driven by a body
  force in a periodic cube (Zick & Homsy 1982).
- ``packed-bed``: a random bed of fixed spheres (random sequential addition above porosity 0.66,
  the force-biased random packing below; periodic) driven
  by a body force: permeability, Ergun friction coefficient (Eqs. 57-58), pressure profile.
- ``cylinder-channel``: the Schäfer & Turek (1996) 2D-1 benchmark: a fixed cylinder, D = 0.1 m,
  centred at (0.2, 0.2) m in a 2.2 x 0.41 m channel, parabolic inflow of centre-line velocity
  0.3 m/s, outflow at x = 2.2 m, nu = 1e-3 m^2/s (Re = 20 on the mean velocity 0.2 m/s),
  Crank-Nicolson viscosity, the report's correction or (``constraint = "exact"``) the exact
  multiplier: drag and lift coefficients, averaged over the last ``window_s`` of the run.
- ``settling-frame``: the ``settling`` disk held at a given particle Reynolds number in its own
  frame (walls and inflow moving at -U, outflow below): its steady drag against its buoyant
  weight tells which falling speed the fluid solver balances, independently of the free-body
  coupling.
- ``shear-rotation``: a neutrally buoyant ellipse, square, equilateral triangle or disk (2D), or
  a cube or sphere (3D, an H x H x H box periodic in x and z), at the centre of plane Couette flow
  (walls at y = 0 and H moving at -+U, periodic in x), creeping flow: Jeffery's (1922) orbit for
  the ellipse, dtheta/dt = -G (r^2 sin^2 theta + cos^2 theta) / (r^2 + 1), period
  2 pi (r + 1/r) / G; a shape with three-fold or higher symmetry (and a cube) turns at the
  fluid's rate -G/2 at every orientation (Bretherton 1962).
- ``sphere-stream``: a fixed sphere (3D) in a uniform stream at a given Reynolds number, the
  drag coefficient against Clift, Grace & Weber (1978): a box ``width`` diameters square and
  ``length`` long, the sphere ``upstream`` diameters behind the inflow side, the four side walls
  moving with the stream (inflow sides with zero normal velocity: the box moves with the fluid),
  outflow at the far end, the fluid started at the stream velocity; Crank-Nicolson viscosity, the
  exact multiplier by default.
- ``dkt``: drafting, kissing and tumbling of two disks (Glowinski, Pan, Hesla, Joseph &
  Periaux 2001): d = 0.2 cm in a 2 x 8 cm closed channel, rho_s = 1.01, rho_f = 1 g/cm^3,
  nu = 0.01 cm^2/s, released at rest at (1.0, 6.8) and (0.999, 7.2) cm, with DEM contacts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import InputError
from .diagnostics import jeffery_rate
from .grid import BOUNDARY_NAMES, INFLOW, OUTFLOW, PERIODIC, WALL, Grid
from .particles import Particles, z_quaternions
from .solver import FluidProperties, Numerics

CASE_NAMES = ("settling", "packed-bed", "cubic-array", "dkt", "cylinder-channel", "settling-frame", "shear-rotation",
              "sphere-stream")
SHEAR_SHAPES = ("ellipse", "square", "triangle", "disk", "cube", "sphere", "spheroid")  # the last three in 3D


@dataclass
class RunControl:
    end_time: float = math.inf
    max_steps: int = 100000
    output_interval: float = math.inf  # simulated seconds between history records
    steady_tolerance: float | None = None  # stop when |dU|/|U| per step falls below this
    checkpoint_interval: int = 500  # steps
    dt_fixed: float | None = None


@dataclass
class GrainCase:
    name: str
    grid: Grid
    fluid: FluidProperties
    particles: Particles
    numerics: Numerics
    run: RunControl
    body_force: tuple = (0.0, 0.0, 0.0)
    gravity: tuple = (0.0, 0.0, 0.0)
    info: dict = field(default_factory=dict)  # case-specific data the diagnostics need
    contacts: object = None  # a contacts.ContactMaterial: DEM contacts sub-stepped in the fluid step
    initial_velocity: tuple | None = None  # uniform initial fluid velocity [m/s] (default at rest)
    initial_shear: tuple | None = None  # (rate [1/s], y0 [m]): initial u_x = rate (y - y0) on top


def _param(params: dict, name: str, default, lo, hi, integer=False):
    v = params.get(name, default)
    try:
        v = int(v) if integer else float(v)
    except (TypeError, ValueError):
        raise InputError(f"parameters.{name}", f"{v!r} is not a number", f"{lo} to {hi}") from None
    if not (lo <= v <= hi):
        raise InputError(f"parameters.{name}", f"{v}", f"{lo} to {hi}")
    return v


def _constraint_param(params: dict, default: str) -> str:
    """The ``constraint`` parameter of the canned cases that offer both: "blend" or "exact"."""
    constraint = params.get("constraint", default)
    if constraint not in ("blend", "exact"):
        raise InputError("parameters.constraint", f"{constraint!r}", "blend, exact")
    return constraint


def _check_params(params: dict, allowed: set[str], case: str):
    extra = set(params) - allowed
    if extra:
        raise InputError(f"parameters.{sorted(extra)[0]}", f"not a parameter of the {case!r} case",
                         ", ".join(sorted(allowed)))


def settling_case(params: dict | None = None) -> GrainCase:
    params = dict(params or {})
    _check_params(params, {"cells_per_diameter", "dimension", "density_ratio", "kinematic_viscosity_m2_per_s",
                           "end_time_s", "cfl", "constraint", "width_m"}, "settling")
    cpd = _param(params, "cells_per_diameter", 16, 4, 128, integer=True)
    dim = _param(params, "dimension", 2, 2, 3, integer=True)
    ratio = _param(params, "density_ratio", 1.25, 0.5, 20.0)
    nu = _param(params, "kinematic_viscosity_m2_per_s", 1e-5, 1e-8, 1e-1)
    end = _param(params, "end_time_s", 0.4, 1e-6, 100.0)
    cfl = _param(params, "cfl", 0.5, 0.01, 0.85)
    constraint = _constraint_param(params, "blend")
    d = 0.0025
    # the channel's width (2D) or the square box's side (3D); 0.02 m is the report's and
    # Glowinski's; wider boxes measure the confinement (grains.settling_schiller_naumann)
    width = _param(params, "width_m", 0.02, 4 * d, 0.2)
    h = d / cpd
    nx, ny = int(round(width / h)), int(round(0.06 / h))
    nz = nx if dim == 3 else 1
    walls = ((WALL, WALL),) * 2 + (((WALL, WALL),) if dim == 3 else ((PERIODIC, PERIODIC),))
    grid = Grid((nx, ny, nz), h, boundaries=walls)
    rho_f = 1000.0
    centre = [width / 2, 0.04, width / 2 if dim == 3 else 0.0]
    particles = Particles([centre], d / 2, ratio * rho_f, False)
    return GrainCase("settling", grid, FluidProperties(rho_f, rho_f * nu), particles,
                     Numerics(cfl=cfl, dt_max=0.002, constraint=constraint),
                     RunControl(end_time=end, output_interval=end / 200), gravity=(0.0, -9.81, 0.0),
                     info={"diameter": d, "kinematic_viscosity": nu})


def cubic_array_case(params: dict | None = None) -> GrainCase:
    params = dict(params or {})
    _check_params(params, {"solid_fraction", "cells_per_diameter"}, "cubic-array")
    phi = _param(params, "solid_fraction", 0.125, 1e-3, 0.5)
    cpd = _param(params, "cells_per_diameter", 16, 4, 96)
    a_over_l = (3 * phi / (4 * math.pi)) ** (1 / 3)
    n = int(math.ceil(cpd / (2 * a_over_l)))
    length = 1e-3  # a 1 mm cell: the result is dimensionless
    h = length / n
    radius = a_over_l * length
    grid = Grid((n, n, n), h)
    particles = Particles([[length / 2] * 3], radius, 2500.0, True)
    mu = 1e-3
    # body force small enough for creeping flow (Re ~ 1e-4), advection off: Stokes
    gforce = 1e3
    return GrainCase("cubic-array", grid, FluidProperties(1000.0, mu), particles,
                     Numerics(advection=False, viscous="backward-euler", constraint="exact",
                              dt_max=1e4 * h * h * 1000.0 / mu, constraint_tolerance=1e-9),
                     RunControl(max_steps=300, steady_tolerance=1e-7), body_force=(gforce, 0.0, 0.0),
                     info={"solid_fraction": phi, "radius": radius, "cell_length": length})


@njit(cache=True)
def _rsa(count, radius, box, seed, max_tries):
    """Random sequential addition of equal spheres in a periodic box (Numba: each trial must
    see the spheres accepted before it)."""
    np.random.seed(seed)
    pos = np.zeros((count, 3))
    n = 0
    tries = 0
    min_d2 = (2.0 * radius) ** 2
    while n < count and tries < max_tries:
        tries += 1
        x = np.random.random(3) * box
        ok = True
        for j in range(n):
            d2 = 0.0
            for a in range(3):
                dx = x[a] - pos[j, a]
                dx -= box[a] * np.round(dx / box[a])
                d2 += dx * dx
            if d2 < min_d2:
                ok = False
                break
        if ok:
            pos[n] = x
            n += 1
    return pos, n


def packed_bed_case(params: dict | None = None) -> GrainCase:
    """Fixed random bed of equal spheres in a periodic box, driven by a body force (Stokes flow,
    exact constraint). Porosity >= 0.66: random sequential addition; below, the force-biased
    random packing of :func:`damcrack.grains.packing.random_packing` (down to 0.37).
    ``shape = "irregular"``: each sphere is replaced by the convex hull of ``vertices`` random
    points on it (crushed-looking grains inside the packed spheres, so the bed is looser than
    ``porosity``: the summary gives the true porosity and, with the hulls' specific surface S,
    Carman's Kozeny constant eps^3 / (k S^2 (1 - eps)^2))."""
    params = dict(params or {})
    _check_params(params, {"porosity", "count", "cells_per_diameter", "seed", "diameter_m", "shape", "vertices"},
                  "packed-bed")
    shape = params.get("shape", "sphere")
    if shape not in ("sphere", "irregular"):
        raise InputError("parameters.shape", f"{shape!r}", "sphere, irregular")
    vertices = _param(params, "vertices", 20, 4, 500, integer=True)
    porosity = _param(params, "porosity", 0.75, 0.37, 0.99)
    count = _param(params, "count", 16, 1, 2000, integer=True)
    cpd = _param(params, "cells_per_diameter", 12, 4, 64)
    seed = _param(params, "seed", 1, 0, 2**31 - 1, integer=True)
    d = _param(params, "diameter_m", 1.5e-3, 1e-6, 1.0)
    radius = d / 2
    box_len = (count * math.pi / 6 * d**3 / (1 - porosity)) ** (1 / 3)
    n = int(math.ceil(cpd * box_len / d))
    h = box_len / n
    box = np.full(3, n * h)
    if porosity >= 0.66:
        pos, got = _rsa(count, radius, box, seed, 2_000_000)  # RSA jams near porosity 0.62
        if got < count:
            raise InputError("parameters.porosity", f"random sequential addition placed only {got} of {count} spheres",
                             "a larger porosity or fewer spheres")
    else:
        from .packing import random_packing

        pos = random_packing(np.full(count, radius), tuple(box), periodic=(True, True, True), rng=seed).position
    grid = Grid((n, n, n), h)
    info = {"diameter": d, "porosity_target": porosity}
    if shape == "irregular":
        from .particles import polyhedron_properties

        rng = np.random.default_rng(seed)
        points = rng.normal(size=(count, vertices, 3))
        points *= radius / np.linalg.norm(points, axis=2, keepdims=True)  # uniform on each sphere
        props = [polyhedron_properties(v) for v in points]
        # each hull inside its packed sphere: its centroid sits off the sphere's centre
        centroids = np.array([pr["centroid"] for pr in props])
        particles = Particles.polyhedra(pos + centroids, list(points), 2650.0, True, properties=props)
        area = sum(pr["area"] for pr in props)
        info.update(shape="irregular", vertices=vertices, specific_surface=area / float(particles.volume.sum()))
    else:
        particles = Particles(pos, radius, 2650.0, True)
    mu = 1e-3
    gforce = 10.0
    # nu dt/h^2 = 1: the constraint tolerance is relative to the unconstrained predictor
    # u^n + dt G/rho, which at 1e4 was ~2,400x the steady velocity (the superficial velocity then
    # wandered by 3e-4 a step); at 1 it is ~6x, and the beds reach 1e-6 in 28-45 steps
    return GrainCase("packed-bed", grid, FluidProperties(1000.0, mu), particles,
                     Numerics(advection=False, viscous="backward-euler", constraint="exact", dt_max=1.0 * h * h * 1000.0 / mu,
                              constraint_tolerance=1e-7),
                     RunControl(max_steps=60, steady_tolerance=1e-6), body_force=(gforce, 0.0, 0.0), info=info)


def dkt_case(params: dict | None = None) -> GrainCase:
    from .contacts import ContactMaterial

    params = dict(params or {})
    _check_params(params, {"cells_per_diameter", "end_time_s", "offset_m", "cfl", "contact_stiffness_n_per_m",
                           "restitution", "friction", "lubrication", "mirror_exact"}, "dkt")
    cpd = _param(params, "cells_per_diameter", 12, 6, 64, integer=True)
    end = _param(params, "end_time_s", 6.0, 1e-4, 30.0)
    offset = _param(params, "offset_m", 1e-5, -1e-3, 1e-3)
    cfl = _param(params, "cfl", 0.5, 0.01, 0.85)
    stiffness = _param(params, "contact_stiffness_n_per_m", 10.0, 1e-3, 1e9)
    e = _param(params, "restitution", 0.5, 0.01, 1.0)
    mu = _param(params, "friction", 0.1, 0.0, 2.0)
    lub = bool(_param(params, "lubrication", 0, 0, 1, integer=True))  # 1: lubrication below one cell
    # 1: bitwise mirror symmetry in x (Numerics.mirror_exact), so that an in-line release stays in line
    mirror = bool(_param(params, "mirror_exact", 1, 0, 1, integer=True))
    d = 0.002
    h = d / cpd
    nx, ny = int(round(0.02 / h)), int(round(0.08 / h))
    grid = Grid((nx, ny, 1), h, boundaries=((WALL, WALL), (WALL, WALL), (PERIODIC, PERIODIC)))
    rho_f = 1000.0
    nu = 1e-6
    # the leading (lower) disk and the trailing one, offset sideways by 0.001 cm in the paper;
    # x on the grid's mid-plane as the mirror-exact integrals take it: (nx/2) h, 0.01 m to
    # rounding (to the last bit at 11 and 12 cells per diameter)
    mid = 0.5 * nx * h
    pos = [[mid, 0.068, 0.0], [mid - offset, 0.072, 0.0]]
    particles = Particles(pos, d / 2, 1010.0, False)
    contacts = ContactMaterial(model="linear", normal_stiffness=stiffness, restitution=e, friction=mu, lubrication=lub)
    return GrainCase("dkt", grid, FluidProperties(rho_f, rho_f * nu), particles,
                     Numerics(cfl=cfl, dt_max=0.01, constraint="blend", mirror_exact=mirror),
                     RunControl(end_time=end, output_interval=0.01), gravity=(0.0, -9.81, 0.0),
                     info={"diameter": d, "kinematic_viscosity": nu, "offset": offset}, contacts=contacts)


def _averaging_params(params: dict, end_default: float, window_default: float) -> tuple[float, float, float]:
    """end_time_s, window_s (the averaging window at the end of the run, shorter than the run)
    and cfl of the fixed-body cases."""
    end = _param(params, "end_time_s", end_default, 0.01, 100.0)
    window = _param(params, "window_s", window_default, 0.0, 100.0)
    cfl = _param(params, "cfl", 0.5, 0.01, 0.85)
    if window >= end:
        raise InputError("parameters.window_s", f"{window} is not shorter than end_time_s = {end}",
                         f"0 to {end} (exclusive)")
    return end, window, cfl


def cylinder_channel_case(params: dict | None = None) -> GrainCase:
    """Schäfer & Turek (1996) benchmark 2D-1 (steady, Re = 20); see the module docstring."""
    params = dict(params or {})
    _check_params(params, {"cells_per_diameter", "end_time_s", "window_s", "cfl", "constraint"}, "cylinder-channel")
    cpd = _param(params, "cells_per_diameter", 20, 4, 128, integer=True)
    constraint = _constraint_param(params, "blend")
    end, window, cfl = _averaging_params(params, 4.0, 1.0)
    d, height, length, u_max = 0.1, 0.41, 2.2, 0.3
    ny = int(round(height / (d / cpd)))
    h = height / ny  # the channel height fixes the cell: D/h = cpd to within 1 %
    nx = int(round(length / h))
    inflow = np.zeros((3, 2, 3))
    inflow[0, 0, 0] = u_max
    grid = Grid((nx, ny, 1), h, boundaries=((INFLOW, OUTFLOW), (WALL, WALL), (PERIODIC, PERIODIC)),
                inflow_velocity=inflow, inflow_profile={(0, 0): "parabolic"})
    rho = 1.0
    particles = Particles([[0.2, 0.2, 0.0]], d / 2, 1.0, True)
    return GrainCase("cylinder-channel", grid, FluidProperties(rho, rho * 1e-3), particles,
                     Numerics(cfl=cfl, constraint=constraint), RunControl(end_time=end, output_interval=0.0),
                     info={"diameter": d, "reference_velocity": 2.0 * u_max / 3.0, "window": window,
                           "drag_axis": 0, "lift_axis": 1, "drag_sign": 1.0})


def settling_frame_case(params: dict | None = None) -> GrainCase:
    """The ``settling`` disk (2D) held fixed in a stream at its own falling speed; see the module
    docstring."""
    params = dict(params or {})
    _check_params(params, {"cells_per_diameter", "reynolds", "density_ratio", "end_time_s", "window_s", "cfl"},
                  "settling-frame")
    cpd = _param(params, "cells_per_diameter", 16, 4, 128, integer=True)
    reynolds = _param(params, "reynolds", 17.3, 0.01, 200.0)
    ratio = _param(params, "density_ratio", 1.25, 1.0001, 20.0)
    end, window, cfl = _averaging_params(params, 1.5, 0.5)
    d, width, nu, rho_f = 0.0025, 0.02, 1e-5, 1000.0
    speed = reynolds * nu / d
    h = d / cpd
    above, below = 0.02, 0.06  # the disk's distances to the inflow (top) and outflow (bottom) sides
    nx, ny = int(round(width / h)), int(round((above + below) / h))
    inflow = np.zeros((3, 2, 3))
    inflow[0, 0, 1] = inflow[0, 1, 1] = -speed  # the side walls move past the disk
    inflow[1, 1, 1] = -speed  # fluid at rest far above the disk enters at -U
    grid = Grid((nx, ny, 1), h, boundaries=((INFLOW, INFLOW), (OUTFLOW, INFLOW), (PERIODIC, PERIODIC)),
                inflow_velocity=inflow)
    particles = Particles([[width / 2, below, 0.0]], d / 2, ratio * rho_f, True)
    weight = (ratio - 1.0) * rho_f * 9.81 * math.pi * d * d / 4.0  # per unit depth
    return GrainCase("settling-frame", grid, FluidProperties(rho_f, rho_f * nu), particles,
                     Numerics(cfl=cfl, constraint="blend"), RunControl(end_time=end, output_interval=0.0),
                     info={"diameter": d, "reference_velocity": speed, "window": window, "drag_axis": 1,
                           "lift_axis": 0, "drag_sign": -1.0, "buoyant_weight_per_m": weight},
                     initial_velocity=(0.0, -speed, 0.0))


def sphere_stream_case(params: dict | None = None) -> GrainCase:
    """A fixed sphere in a uniform stream (3D); see the module docstring. d = 1 mm, U = 1 cm/s
    (d/U = 0.1 s), nu = U d / Re; times in seconds."""
    params = dict(params or {})
    _check_params(params, {"reynolds", "cells_per_diameter", "width", "length", "upstream", "end_time_s",
                           "window_s", "cfl", "constraint"}, "sphere-stream")
    reynolds = _param(params, "reynolds", 10.0, 0.1, 500.0)
    cpd = _param(params, "cells_per_diameter", 8, 4, 64, integer=True)
    width = _param(params, "width", 6.0, 2.0, 40.0)
    length = _param(params, "length", 12.0, 3.0, 80.0)
    upstream = _param(params, "upstream", length / 3.0, 1.0, length - 1.0)
    constraint = _constraint_param(params, "exact")
    end, window, cfl = _averaging_params(params, 1.0, 0.2)
    d, speed, rho = 1e-3, 0.01, 1000.0
    h = d / cpd
    nt, nx = max(int(round(width * cpd)), 4), max(int(round(length * cpd)), 4)
    inflow = np.zeros((3, 2, 3))
    inflow[0, 0, 0] = speed
    inflow[1, :, 0] = inflow[2, :, 0] = speed  # side walls moving with the stream
    grid = Grid((nx, nt, nt), h, boundaries=((INFLOW, OUTFLOW), (INFLOW, INFLOW), (INFLOW, INFLOW)),
                inflow_velocity=inflow)
    particles = Particles([[upstream * d, nt * h / 2, nt * h / 2]], d / 2, rho, True)
    return GrainCase("sphere-stream", grid, FluidProperties(rho, rho * speed * d / reynolds), particles,
                     Numerics(cfl=cfl, constraint=constraint), RunControl(end_time=end, output_interval=0.0),
                     info={"diameter": d, "reference_velocity": speed, "window": window, "drag_axis": 0,
                           "lift_axis": 1, "drag_sign": 1.0, "reynolds": reynolds},
                     initial_velocity=(speed, 0.0, 0.0))


def shear_rotation_case(params: dict | None = None) -> GrainCase:
    """A free, neutrally buoyant 2D body at the centre of plane Couette flow; see the module
    docstring. Sizes are in its equal-area diameter d (the ellipse: semi-axes d sqrt(r) / 2 and
    d / (2 sqrt(r)); the square: side d sqrt(pi) / 2; the triangle likewise by area);
    ``reynolds`` = G (d/2)^2 / nu; ``height`` = H / d, the box 2 H long; ``turns`` = run time in
    Jeffery periods (ellipse) or in 2 pi / (G/2) (the others)."""
    params = dict(params or {})
    _check_params(params, {"shape", "aspect_ratio", "cells_per_diameter", "reynolds", "height", "turns", "angle_deg",
                           "cfl", "constraint"}, "shear-rotation")
    shape = params.get("shape", "ellipse")
    if shape not in SHEAR_SHAPES:
        raise InputError("parameters.shape", f"{shape!r}", ", ".join(SHEAR_SHAPES))
    constraint = _constraint_param(params, "blend")
    ratio = _param(params, "aspect_ratio", 2.0, 1.0, 10.0)
    cpd = _param(params, "cells_per_diameter", 16, 6, 128, integer=True)
    reynolds = _param(params, "reynolds", 0.1, 1e-4, 50.0)
    solid = shape in ("cube", "sphere", "spheroid")  # 3D: an H x H x H box, periodic in x and z
    height = _param(params, "height", 6.0 if solid else 8.0, 3.0, 64.0)
    turns = _param(params, "turns", 0.5, 0.01, 20.0)
    angle = math.radians(_param(params, "angle_deg", 0.0, -360.0, 360.0))
    cfl = _param(params, "cfl", 0.5, 0.01, 0.85)
    d, rho, rate = 1e-3, 1000.0, 1.0  # G = 1/s: times are in units of 1/G
    nu = rate * (d / 2) ** 2 / reynolds
    h = d / cpd
    ny = int(round(height * cpd))
    nx = ny if solid else 2 * ny
    nz = ny if solid else 1
    H = ny * h
    centre = [nx * h / 2, H / 2, nz * h / 2 if solid else 0.0]
    if shape == "cube":
        side = d * (math.pi / 6) ** (1 / 3)  # the equal-volume diameter is d
        corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]) * side
        particles = Particles.polyhedra([centre], corners, rho, orientation=z_quaternions(angle, 1))
        period = 4 * math.pi / rate
    elif shape == "sphere":
        particles = Particles([centre], d / 2, rho, False)
        period = 4 * math.pi / rate
    elif shape == "spheroid":
        # a prolate spheroid of axis ratio r and equal-volume diameter d (semi-axes d r^(2/3) / 2
        # along its axis, d r^(-1/3) / 2 across), as the 1280-face geodesic polyhedron scaled; its
        # axis in the flow-gradient plane, where Jeffery's orbit is the ellipse's
        from .particles import geodesic_sphere

        semi = 0.5 * d * np.array([ratio ** (2 / 3), ratio ** (-1 / 3), ratio ** (-1 / 3)])
        particles = Particles.polyhedra([centre], geodesic_sphere(3) * semi, rho, orientation=z_quaternions(angle, 1))
        period = 2 * math.pi * (ratio + 1 / ratio) / rate
    elif shape == "ellipse":
        particles = Particles.ellipses([centre], [d * math.sqrt(ratio) / 2, d / (2 * math.sqrt(ratio))], rho,
                                       angle=angle)
        period = 2 * math.pi * (ratio + 1 / ratio) / rate
    elif shape == "disk":
        particles = Particles([centre], d / 2, rho, False)
        period = 4 * math.pi / rate
    else:
        sides = 4 if shape == "square" else 3
        # regular polygon of area pi d^2 / 4: circumradius R with (sides/2) R^2 sin(2 pi / sides) = area
        R = math.sqrt(math.pi * d * d / 4 / (0.5 * sides * math.sin(2 * math.pi / sides)))
        phi = np.arange(sides) * 2 * math.pi / sides + (math.pi / 4 if sides == 4 else math.pi / 2)
        particles = Particles.polygons([centre], R * np.column_stack([np.cos(phi), np.sin(phi)]), rho, angle=angle)
        period = 4 * math.pi / rate
    # the body starts turning at its creeping-flow rate (Jeffery's at the start angle; G/2 for the
    # others), so the run measures the orbit and not the spin-up from rest
    particles.omega[:, 2] = jeffery_rate(angle, rate, ratio) if shape in ("ellipse", "spheroid") else -0.5 * rate
    inflow = np.zeros((3, 2, 3))
    inflow[1, 0, 0] = -rate * H / 2  # u = G (y - H/2): the lower wall moves to -x, the upper to +x
    inflow[1, 1, 0] = rate * H / 2
    grid = Grid((nx, ny, nz), h, boundaries=((PERIODIC, PERIODIC), (INFLOW, INFLOW), (PERIODIC, PERIODIC)),
                inflow_velocity=inflow)
    return GrainCase("shear-rotation", grid, FluidProperties(rho, rho * nu), particles,
                     Numerics(cfl=cfl, constraint=constraint),
                     RunControl(end_time=turns * period, output_interval=0.0),
                     info={"shape": shape, "aspect_ratio": ratio if shape in ("ellipse", "spheroid") else 1.0,
                           "shear_rate": rate,
                           # rotational symmetry order (binning of the rate; a disk's is any, 8 bins)
                           "symmetry": {"ellipse": 2, "square": 4, "triangle": 3, "disk": 8, "cube": 4,
                                        "sphere": 8, "spheroid": 2}[shape],
                           "period": period, "diameter": d, "reynolds": reynolds, "height": height},
                     initial_shear=(rate, H / 2))


BUILDERS = {"settling": settling_case, "packed-bed": packed_bed_case, "cubic-array": cubic_array_case,
            "dkt": dkt_case, "cylinder-channel": cylinder_channel_case, "settling-frame": settling_frame_case,
            "shear-rotation": shear_rotation_case, "sphere-stream": sphere_stream_case}


def build_case(name: str, params: dict | None = None) -> GrainCase:
    if name not in BUILDERS:
        raise InputError("case", f"unknown case {name!r}", ", ".join(CASE_NAMES) + " or a scenario file")
    return BUILDERS[name](params)


def case_from_scenario(scn) -> GrainCase:
    """A :class:`damcrack.scenario.GrainsScenario` -> GrainCase (canned case with parameters, or
    a fully specified custom case)."""
    if scn.case != "custom":
        case = build_case(scn.case, scn.parameters)
        if scn.run is not None:
            case.run = _run_control(scn.run, case.run)
        return case
    g = scn.grid
    cells = list(g.cells) + ([1] if len(g.cells) == 2 else [])
    bnames = dict(g.boundaries)
    boundaries = []
    for axis in "xyz":
        pair = bnames.get(axis, ["periodic", "periodic"])
        boundaries.append((BOUNDARY_NAMES[pair[0]], BOUNDARY_NAMES[pair[1]]))
    inflow = np.zeros((3, 2, 3))
    for key, vec in (g.inflow_velocity_m_per_s or {}).items():
        axis, side = key.split("_")
        inflow["xyz".index(axis), 0 if side == "low" else 1] = vec
    profile = {("xyz".index(key[0]), 0 if key.endswith("low") else 1): kind for key, kind in g.inflow_profile.items()}
    grid = Grid(tuple(cells), g.spacing_m, tuple(g.origin_m), tuple(boundaries), inflow, profile)
    plist = scn.particles
    if plist:
        particles = _scenario_particles(plist)
    else:
        particles = Particles(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0, bool))
    n = scn.numerics
    numerics = Numerics(cfl=n.cfl, viscous=n.viscous, advection=n.advection, subsamples=n.subsamples,
                        dt_max=n.dt_max_s if n.dt_max_s is not None else math.inf, constraint=n.constraint,
                        constraint_tolerance=n.constraint_tolerance, pressure_correction=n.pressure_correction,
                        mirror_exact=n.mirror_exact)
    f = scn.fluid
    return GrainCase("custom", grid, FluidProperties(f.density_kg_per_m3, f.viscosity_pa_s), particles, numerics,
                     _run_control(scn.run, RunControl()), body_force=tuple(f.body_force_pa_per_m),
                     gravity=tuple(f.gravity_m_per_s2),
                     contacts=scn.contacts.material() if scn.contacts is not None else None)


def _scenario_particles(plist) -> Particles:
    """Particles of a custom scenario: spheres, (2D) ellipses and convex polygons, or (3D) convex
    polyhedra."""
    pos = np.array([list(p.center_m) + [0.0] * (3 - len(p.center_m)) for p in plist])
    vel = np.array([list(p.velocity_m_per_s) + [0.0] * (3 - len(p.velocity_m_per_s)) for p in plist])
    dens = np.array([p.density_kg_per_m3 for p in plist])
    fixed = np.array([p.fixed for p in plist])
    if all(p.shape == "sphere" for p in plist):
        return Particles(pos, [p.radius_m for p in plist], dens, fixed, velocity=vel)
    if any(len(p.center_m) == 3 for p in plist if p.shape in ("ellipse", "polygon")):
        raise InputError("particles.shape", "ellipses and polygons are 2D shapes", "a 2D grid with [x, y] centres")
    parts = []
    for i, p in enumerate(plist):  # a handful of particles, each with its own shape arrays
        one = dict(position=pos[i:i + 1], density=dens[i], fixed=bool(fixed[i]), velocity=vel[i:i + 1])
        if p.shape == "ellipse":
            parts.append(Particles.ellipses(angle=math.radians(p.angle_deg), semi_axes=p.semi_axes_m, **one))
        elif p.shape == "polygon":
            parts.append(Particles.polygons(angle=math.radians(p.angle_deg), vertices=p.vertices_m, **one))
        elif p.shape == "polyhedron":
            axis = np.asarray(p.rotation_axis, float)
            half = 0.5 * math.radians(p.angle_deg)
            q = np.concatenate([[math.cos(half)], math.sin(half) * axis / np.linalg.norm(axis)])
            parts.append(Particles.polyhedra(orientation=q, vertices=p.vertices_m, **one))
        else:
            parts.append(Particles(pos[i:i + 1], p.radius_m, dens[i], bool(fixed[i]), velocity=vel[i:i + 1]))
    return Particles.concatenate(parts)


def _run_control(run, base: RunControl) -> RunControl:
    if run is None:
        return base
    return RunControl(end_time=run.end_time_s if run.end_time_s is not None else base.end_time,
                      max_steps=run.max_steps if run.max_steps is not None else base.max_steps,
                      output_interval=run.output_interval_s if run.output_interval_s is not None else base.output_interval,
                      steady_tolerance=run.steady_tolerance if run.steady_tolerance is not None else base.steady_tolerance,
                      checkpoint_interval=run.checkpoint_interval_steps or base.checkpoint_interval)
