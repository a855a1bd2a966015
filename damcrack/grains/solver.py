"""Fractional-step incompressible flow with rigid particles by a distributed Lagrange multiplier.

One step (report Eqs. 43-48, 55), t^n -> t^{n+1}:

1. *Fluid* (Eqs. 43-44): explicit advection (conservative MUSCL/van Leer, Adams-Bashforth 2),
   viscous term Crank-Nicolson (or backward Euler) by the transform Helmholtz solver, the
   boundary values of walls, inflow and outflow sides lifted into its right-hand side, or
   forward Euler, body force; then the projection ``Lap(phi) = div(u*)``,
   ``u~ = u* - grad(phi)``; u~ is divergence free to round-off on the MAC grid.
   Pressure (``numerics.pressure_correction``): non-incremental, ``p = rho_f phi / dt``, or
   incremental, the predictor carrying ``-dt grad(p^n) / rho_f`` and
   ``p^{n+1} = p^n + rho_f phi / dt`` (van Kan 1986), whose steady state does not depend on dt.
   With an implicit viscous term the non-incremental form leaves a splitting error
   ``theta dt nu Lap grad(p)`` in the steady momentum balance. It vanishes in periodic boxes,
   where the transforms commute and the discrete pressure is harmonic in the fluid (the cubic
   array's K agrees to 1e-12 between the two forms), but not next to walls or open sides:
   plane Poiseuille flow through an inflow and an outflow side (64 x 16 cells) gave 0.0056 U at
   the outflow for dt = 0.016 and 0.0033 U for dt = 0.0005, where the incremental form gives
   0.00318 U at any dt, the same as forward Euler; the fixed cylinder between walls of
   examples/grains_channel_cylinder.toml (backward Euler, dt = 1 s) took 7 % less drag
   non-incrementally (4.502e-8 against 4.842e-8 N). ``auto`` is incremental with a wall or open
   side, implicit viscosity, and the exact multiplier (or no particles); non-incremental
   otherwise: in periodic boxes it reaches the same steady state in fewer large steps (that
   example: 21 against 105 steps), and the report's correction (blend) leaves u^{n+1} divergent
   in the mixed cells, so increments there would accumulate.

   Deviation from Eq. 43: the predictor uses the fluid density rho_f everywhere (the fluid
   fills the particles, as in Sharma & Patankar 2005), which keeps the pressure problem a
   constant-coefficient one that the fast transforms solve exactly. Gravity acts on the
   particles only through their buoyant weight (M - rho_f V) g: the hydrostatic part of the
   mixture-density gravity term is absorbed in the pressure.
2. *Rigid-body constraint* (Eqs. 46-48): with phi_p the face volume fractions at t^n,

       M (U^{n+1} - U^n)  = rho_f sum phi (u~ - u_s^n) dV + (M - rho_f V) g dt + F_ext dt
       I (W^{n+1} - W^n)  = rho_f sum r x phi (u~ - u_s^n) dV + T_ext dt

   (the momentum integrals of Eqs. 46-47 taken relative to the rigid motion at t^n, which is
   the form that stays stable for density ratios down to about 0.5; with rho_s = rho_f it
   reduces to Eq. 46 exactly). The hydrodynamic force is the first right-hand term over dt.
   Then Eq. 48 on every face: u^{n+1} = phi u_s + (1 - phi) u~ (weights phi rather than
   rho_s phi / rho, consistent with the rho_f predictor).
3. *Positions* (Eq. 55): X^{n+1} = X^n + dt (U^{n+1} + U^n) / 2; orientations by the exact
   quaternion rotation.

Contacts (the report's third step, Eqs. 51-54): with ``contacts`` (a
:class:`~damcrack.grains.contacts.ContactMaterial`) the particle update of step 3 is done by the
DEM of :mod:`damcrack.grains.dem`, sub-stepped inside the fluid step with the hydrodynamic
acceleration held, so contacts can use physical stiffness (the report had to soften it 100 to
10,000 times because it integrated contacts at the fluid step). ``particles.force_external``
remains for other external forces.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConvergenceError, InputError, SimulationError
from . import kernels
from .grid import (GHOSTS, OUTFLOW, PERIODIC, WALL, Grid, TransformSolver, fill_ghosts, helmholtz_inner_slices,
                   helmholtz_lifting, pressure_kinds, velocity_kinds)
from .particles import ELLIPSE, POLYGON, POLYHEDRON, SPHERE, Particles, quaternion_step, rigid_drift

G = GHOSTS
SHIFT = 1e-7


@dataclass
class FluidProperties:
    density: float  # rho_f [kg/m^3]
    viscosity: float  # dynamic mu [Pa s]

    @property
    def kinematic_viscosity(self) -> float:
        return self.viscosity / self.density


@dataclass
class Numerics:
    cfl: float = 0.5  # Courant number (0 < cfl <= 0.85)
    viscous: str = "auto"  # "auto" | "crank-nicolson" | "backward-euler" | "explicit"
    advection: bool = True  # False: unsteady Stokes (creeping-flow cases)
    subsamples: int = 4  # sub-cell samples per direction for volume fractions
    dt_max: float = math.inf
    # explicit viscous: dt <= viscous_number * h^2 / (2 ndim nu). With an outflow side, plane
    # Poiseuille flow (64 x 16 cells) went unstable at the outflow from 0.69 to 0.73 of the pure
    # diffusion limit with Adams-Bashforth advection, and was stable at 0.67 and below
    viscous_number: float = 0.5
    min_dt_fraction: float = 1e-6  # a step this much below the first one counts as collapsed
    workers: int = -1  # FFT threads
    constraint: str = "auto"  # "blend": Eq. 48; "exact": Krylov-solved multiplier; auto: exact if all fixed
    # "incremental" | "non-incremental" | "auto" (see the module docstring): auto is incremental
    # with implicit viscosity, a wall or open side, and the exact multiplier or no particles
    pressure_correction: str = "auto"
    constraint_tolerance: float = 1e-5  # constraint residual of the exact solve, relative to sqrt(n) max|u|
    # bitwise mirror symmetry in x (the in-line drafting-kissing-tumbling release): the x
    # transforms by grid.MirrorTransform and the particles' momentum integrals as correctly
    # rounded sums (kernels.particle_impulse_mirror); "blend" constraint, x sides alike
    mirror_exact: bool = False


@dataclass
class StepTimings:
    """Wall time by part of the step: ``poisson`` the projection (divergence, pressure solve,
    gradient), ``viscous`` the semi-implicit viscous solves of the predictor (Crank-Nicolson,
    one Helmholtz solve per component), ``particles`` the rigid-body constraint, face lists and
    contacts, ``fluid`` the rest (advection, right-hand sides, boundaries). Until 2026-12-17
    ``poisson`` also held the viscous solves."""
    fluid: float = 0.0
    poisson: float = 0.0
    viscous: float = 0.0
    particles: float = 0.0
    steps: int = 0

    def as_dict(self) -> dict:
        total = self.fluid + self.poisson + self.viscous + self.particles
        n = max(self.steps, 1)
        return {"steps": self.steps, "seconds_per_step": total / n, "fluid_per_step": self.fluid / n,
                "poisson_per_step": self.poisson / n, "viscous_per_step": self.viscous / n,
                "particles_per_step": self.particles / n,
                "poisson_share": self.poisson / total if total > 0 else 0.0,
                "viscous_share": self.viscous / total if total > 0 else 0.0}


@dataclass
class History:
    time: list = field(default_factory=list)
    dt: list = field(default_factory=list)
    superficial_velocity: list = field(default_factory=list)
    max_divergence: list = field(default_factory=list)
    kinetic_energy: list = field(default_factory=list)
    position: list = field(default_factory=list)
    velocity: list = field(default_factory=list)
    omega: list = field(default_factory=list)
    orientation: list = field(default_factory=list)
    force_hydro: list = field(default_factory=list)
    torque_hydro: list = field(default_factory=list)


def _polyhedra_overlap(p: Particles, rot: np.ndarray, i: int, j: int, offset: np.ndarray) -> float:
    """Diameter of the largest ball inside both convex polyhedra i and j (0 if they do not
    intersect): particle j's centroid at ``offset`` from i's (the periodic image). A linear
    programme over the faces of both, the Chebyshev centre of the intersection."""
    from scipy.optimize import linprog

    rows, rhs = [], []
    for q, centre in ((i, np.zeros(3)), (j, offset)):
        planes = p.planes[q, : p.n_planes[q]]
        n_w = planes[:, :3] @ rot[q].T  # world-frame normals
        rows.append(n_w)
        rhs.append(planes[:, 3] + n_w @ centre)
    a = np.vstack(rows)
    res = linprog([0.0, 0.0, 0.0, -1.0], A_ub=np.column_stack([a, np.linalg.norm(a, axis=1)]), b_ub=np.concatenate(rhs),
                  bounds=[(None, None)] * 3 + [(0, None)])
    return 2.0 * float(res.x[3]) if res.success else 0.0


class FlowSolver:
    """The grain-scale solver. ``grid`` fixes the domain and boundaries; ``particles`` may be empty.

    ``body_force`` [Pa/m] drives the flow like a mean pressure gradient (applied to the whole
    domain, so for fixed particles the total constraint force equals body_force x box volume);
    ``gravity`` [m/s^2] acts on the particles' buoyant weight.
    """

    def __init__(self, grid: Grid, fluid: FluidProperties, particles: Particles | None = None,
                 body_force=(0.0, 0.0, 0.0), gravity=(0.0, 0.0, 0.0), numerics: Numerics | None = None,
                 tubes=(), flow_rate=None, contacts=None, walls=(), dem_dt: float | None = None):
        self.grid = grid
        self.fluid = fluid
        self.numerics = numerics or Numerics()
        self.body_force = np.asarray(body_force, dtype=float)
        self.gravity = np.asarray(gravity, dtype=float)
        if particles is None:
            particles = Particles(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0, bool))
        particles.ndim = grid.ndim
        particles.depth = grid.spacing
        self.particles = particles
        self.ndim = grid.ndim
        # fixed circular tube walls (axis, centre_1, centre_2, radius), exact constraint only
        self.tubes = [tuple(float(v) if i else int(v) for i, v in enumerate(t)) for t in tubes]
        # flow_rate = (axis, mean velocity, mask or None): the mean pressure gradient along axis
        # becomes an unknown chosen so that the mean velocity over mask (default: the box) is the
        # given one (the report prescribes the superficial velocity this way)
        self.flow_rate = flow_rate
        self.driving_gradient = None
        self._contacts = contacts
        # the padded arrays' cells that carry the solution: in 2D the one z plane (the z ghost
        # layers are not part of it: only their own x and y ghost rows are filled, and only the
        # maximum-velocity check reads them)
        self._plane = (slice(None), slice(None), slice(G, G + 1)) if grid.ndim == 2 else (slice(None),) * 3
        self._check_inputs()
        self.u = [np.zeros(grid.component_shape(c)) for c in range(3)]
        self.pressure = np.zeros(grid.shape)
        self.time = 0.0
        self.step_count = 0
        self.dt_prev = None
        self._explicit_prev = [None, None, None]
        self._scratch_adv = [np.zeros(grid.component_shape(c)) for c in range(3)]
        self._scratch_lap = [np.zeros(grid.component_shape(c)) for c in range(3)]
        self._div = np.zeros(grid.shape)
        mirror = bool(self.numerics.mirror_exact)
        self.pressure_solver = TransformSolver(grid.shape, pressure_kinds(grid), grid.spacing, self.numerics.workers,
                                               mirror_axis0=mirror)
        mode = self.numerics.viscous
        if mode == "auto":
            mode = "crank-nicolson"
        if mode not in ("crank-nicolson", "backward-euler", "explicit"):
            raise InputError("numerics.viscous", f"unknown {mode!r}", "auto, crank-nicolson, backward-euler, explicit")
        self.viscous_mode = mode
        # implicit weight of the viscous term: 1/2 Crank-Nicolson (time accurate), 1 backward
        # Euler (L-stable: steady states with large steps)
        self.theta = {"crank-nicolson": 0.5, "backward-euler": 1.0, "explicit": 0.0}[mode]
        constraint = self.numerics.constraint
        if constraint not in ("blend", "exact", "auto"):
            raise InputError("numerics.constraint", f"unknown {constraint!r}", "auto, blend, exact")
        if constraint == "auto":
            fixed_bed = (self.particles.count > 0 or bool(self.tubes)) and bool(self.particles.fixed.all())
            constraint = "exact" if fixed_bed and self.theta > 0 else "blend"
        if (self.tubes or self.flow_rate is not None) and constraint != "exact":
            raise InputError("numerics.constraint", "tube walls and a prescribed flow rate need the exact multiplier",
                             "'exact' (fixed particles, periodic or wall sides)")
        if self.tubes and not all(grid.periodic(a) for a in range(3)):
            raise InputError("tubes", "tube walls are supported in fully periodic boxes", "periodic sides")
        if constraint == "exact" and self.theta == 0:
            raise InputError("numerics.constraint", "'exact' needs an implicit viscous term",
                             "'blend' with explicit viscosity, or numerics.viscous = 'crank-nicolson' or "
                             "'backward-euler'")
        self.constraint_mode = constraint
        if mirror and constraint != "blend":
            raise InputError("numerics.mirror_exact", f"with the {constraint!r} constraint",
                             "the 'blend' constraint (Eq. 48), whose integrals the mirror-exact sums replace")
        # incremental pressure correction (module docstring): implicit viscosity, and the exact
        # multiplier or no particles at all
        no_bodies = self.particles.count == 0 and not self.tubes and self.flow_rate is None
        pc = self.numerics.pressure_correction
        if pc not in ("auto", "incremental", "non-incremental"):
            raise InputError("numerics.pressure_correction", f"unknown {pc!r}", "auto, incremental, non-incremental")
        if pc == "incremental" and (self.theta == 0 or not (constraint == "exact" or no_bodies)):
            raise InputError("numerics.pressure_correction", "incremental needs implicit viscosity and the exact "
                             "multiplier (or no particles)", "auto or non-incremental")
        bounded = any(k != PERIODIC for b in grid.boundaries for k in b)
        self.incremental_pressure = pc == "incremental" or (
            pc == "auto" and bounded and self.theta > 0 and (constraint == "exact" or no_bodies))
        # -dt grad(p^n)/rho per component (incremental form only: three full arrays)
        self._grad_scratch = ([np.zeros(grid.component_shape(c)) for c in range(self.ndim)]
                              if self.incremental_pressure else [])
        self.velocity_solvers = []
        self._homogeneous = False  # inside the multiplier's matvec: boundary values taken as zero
        if self.theta > 0:
            for c in range(self.ndim):
                kinds, n = velocity_kinds(grid, c)
                self.velocity_solvers.append(TransformSolver(n, kinds, grid.spacing, self.numerics.workers,
                                                             mirror_axis0=mirror))
        self.periodic = np.array([grid.periodic(a) for a in range(3)])
        self.shape_arr = np.array(grid.shape, dtype=np.int64)
        self.origin = np.asarray(grid.origin, dtype=float)
        self._faces_valid = False
        self.timings = StepTimings()
        self.history = History()
        self.first_dt = None
        for c in range(3):
            fill_ghosts(grid, c, self.u[c])
        self.dem = None
        if contacts is not None and self.particles.count:
            self._setup_dem(contacts, walls, dem_dt)

    # --- input checks ---------------------------------------------------------------------
    def _check_inputs(self):
        g, p, num = self.grid, self.particles, self.numerics
        if not (0 < num.cfl <= 0.85):
            raise InputError("numerics.cfl", f"{num.cfl}", "0 < cfl <= 0.85")
        if num.subsamples < 1 or num.subsamples > 16:
            raise InputError("numerics.subsamples", f"{num.subsamples}", "1 to 16")
        if self.fluid.density <= 0 or self.fluid.viscosity <= 0:
            raise InputError("fluid", "density and viscosity must be positive", "> 0")
        if min(g.shape[: self.ndim]) < 4:
            raise InputError("grid.cells", f"{g.shape}", "at least 4 cells per axis")
        if p.count == 0:
            return
        h = g.spacing
        cells_per_d = 2 * p.inner_radius.min() / h
        if cells_per_d < 4:
            raise InputError("particles.radius", f"{cells_per_d:.2f} cells per (inscribed) diameter is below the "
                             "resolution limit", ">= 4 cells per diameter")
        if not p.spherical:
            # the contact laws are written for spheres; ellipses and convex polygons are 2D shapes,
            # convex polyhedra 3D ones, with the report's correction only (the exact multiplier's
            # ghost rows and rigid-body unknowns are written for 2D shapes and spheres)
            flat = (p.shape_id == ELLIPSE) | (p.shape_id == POLYGON)
            if self.ndim != 2 and flat.any():
                raise InputError("particles.shape", "ellipses and polygons are 2D shapes", "sphere or polyhedron in 3D")
            if self.ndim == 2 and (p.shape_id == POLYHEDRON).any():
                raise InputError("particles.shape", "polyhedra are 3D shapes", "disk, ellipse or polygon in 2D")
            planar = self.ndim == 2 and np.all(flat | (p.shape_id == SPHERE))
            solid = self.ndim == 3 and np.all((p.shape_id == POLYHEDRON) | (p.shape_id == SPHERE))
            if self._contacts is not None and not (planar or solid):
                raise InputError("contacts", "DEM contacts with these shapes",
                                 "spheres/disks, 2D convex polygons and ellipses (with or without disks; ellipses "
                                 "with the mean-depth-potential law), or 3D convex polyhedra (with or without "
                                 "spheres)")
        lo = np.asarray(g.origin)
        hi = lo + g.lengths
        corners = None
        if self._contacts is not None and p.count and self.ndim == 3 and (p.shape_id == POLYHEDRON).any():
            # with contacts a polyhedron may start resting on a side (the steps check its corners
            # too, DEM.polyhedron_extent): its corners, not its circumscribed sphere
            from .polyhedron_contacts import Geometry

            corners = Geometry(p)
            corners.update(p.position, p.orientation)
        for a in range(self.ndim):
            if g.periodic(a):
                continue
            if corners is not None:
                low, high = corners.extent(a)
            else:
                low, high = p.position[:, a] - p.radius, p.position[:, a] + p.radius
            out = (low < lo[a] - 1e-12) | (high > hi[a] + 1e-12)
            if out.any():
                i = int(np.flatnonzero(out)[0])
                raise InputError(f"particles[{i}].position", f"particle crosses the {'xyz'[a]} boundary at start "
                                 f"(centre {p.position[i, a]:.4g} m, radius {p.radius[i]:.4g} m)",
                                 f"{lo[a]:.4g} + r to {hi[a]:.4g} - r")
        if (p.density <= 0).any():
            raise InputError("particles.density", "must be positive", "> 0")
        free = ~p.fixed
        if free.any() and (p.density[free] < 0.5 * self.fluid.density).any():
            raise InputError("particles.density", "a free particle lighter than half the fluid density is "
                             "unstable in this coupling", f">= {0.5 * self.fluid.density:g} kg/m^3")
        overlap = self._worst_overlap()
        if overlap is not None and overlap[0] > 0.01:
            i, j = overlap[1]
            raise InputError("particles", f"particles {i} and {j} overlap by {overlap[0]:.1%} of the smaller radius "
                             "at start", "overlap <= 1 % of the radius")
        if self.ndim == 2:
            p.position[:, 2] = g.origin[2] + 0.5 * h

    def _worst_overlap(self):
        p = self.particles
        if p.count < 2:
            return None
        from scipy.spatial import cKDTree

        pos = p.position[:, : self.ndim].copy()
        box = None
        if all(self.grid.periodic(a) for a in range(self.ndim)):
            box = self.grid.lengths[: self.ndim]
            pos = np.mod(pos - np.asarray(self.grid.origin)[: self.ndim], box)
        tree = cKDTree(pos, boxsize=box)
        pairs = tree.query_pairs(2 * p.radius.max(), output_type="ndarray")
        if len(pairs) == 0:
            return None
        d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
        if box is not None:
            d -= box * np.round(d / box)
        dist = np.linalg.norm(d, axis=1)
        gap = (p.radius[pairs[:, 0]] + p.radius[pairs[:, 1]] - dist) / np.minimum(p.radius[pairs[:, 0]], p.radius[pairs[:, 1]])
        poly = (p.shape_id[pairs[:, 0]] == POLYHEDRON) & (p.shape_id[pairs[:, 1]] == POLYHEDRON) & (gap > 0.01)
        if poly.any():
            # the bounding spheres of two polyhedra may overlap where the bodies do not: measure
            # their true interpenetration (a start-up check, over the flagged pairs only)
            rot = p.rotation_matrices()
            for k in np.flatnonzero(poly):
                i, j = pairs[k]
                gap[k] = _polyhedra_overlap(p, rot, i, j, -d[k]) / min(p.inner_radius[i], p.inner_radius[j])
        k = int(np.argmax(gap))
        return float(gap[k]), (int(pairs[k, 0]), int(pairs[k, 1]))

    # --- particle geometry ----------------------------------------------------------------
    def _update_boxes(self, integrals=None):
        """The particles' boxes and face lists (:func:`kernels.particle_face_lists`) at the
        current positions. With ``integrals`` = (impulse, angular, solid_volume), arrays (n, 3),
        the same pass fills them as :meth:`_face_integrals` would from the new lists, at the
        particles' current velocities."""
        p, h = self.particles, self.grid.spacing
        n = p.count
        lo = np.floor((p.position - p.radius[:, None] - self.origin) / h).astype(np.int64) - 1 + G
        nb = np.ceil(2 * p.radius / h).astype(np.int64)[:, None] + 3 + np.zeros((1, 3), dtype=np.int64)
        if self.ndim == 2:
            lo[:, 2] = G
            nb[:, 2] = 1
        self.box_lo = np.ascontiguousarray(lo)
        self.box_n = np.ascontiguousarray(nb)
        boxes = np.prod(nb, axis=1)
        self.box_offset = (np.concatenate([[0], np.cumsum(self.ndim * boxes)[:-1]]).astype(np.int64)
                           if n else np.zeros(0, np.int64))
        total = int(self.ndim * boxes.sum()) if n else 0
        if n and int(nb.max()) >= 1 << kernels.LOCAL_BITS:
            raise InputError("particles.radius", f"{float(p.radius.max()):.6g} m ({int(nb.max())} faces across its box)",
                             f"a box of fewer than {1 << kernels.LOCAL_BITS} faces a side")
        if getattr(self, "face_local", None) is None or self.face_local.size != total:
            self.face_local = np.zeros(total, np.int32)
            self.face_frac = np.zeros(total)
        self.face_position = p.position.copy()  # the centres the lists' offsets refer to
        seg = np.zeros(3 * n, np.int64)
        for c in range(self.ndim):
            seg[c::3] = self.box_offset + c * boxes
        self.face_starts = seg
        self.face_counts = np.zeros(3 * n, np.int64)
        integrate = integrals is not None
        if not integrate:
            integrals = (np.zeros((0, 3)),) * 3  # not written
        kernels.particle_face_lists(p.position, p.radius, self.box_lo, self.box_n, self.box_offset, self.origin, h,
                                    self.shape_arr, self.periodic, self.ndim, self.numerics.subsamples,
                                    self.face_local, self.face_frac, self.face_counts, *self._shape_args(),
                                    integrate, self.u[0].ravel(), self.u[1].ravel(), self.u[2].ravel(), p.velocity,
                                    p.omega, self.grid.cell_volume, *integrals)
        self._faces_valid = True

    def face_list(self, particle: int, component: int):
        """The faces particle ``particle`` covers for velocity component ``component``, decoded
        from the packed lists (:func:`kernels._put_face`): (padded flat indices into
        ``u[component].ravel()``, volume fractions, offsets (m, 3) from the centre the lists
        were built at). For inspection and tests; the kernels decode the same way."""
        if not self._faces_valid:
            self._update_boxes()
        seg = 3 * particle + component
        k0, m = int(self.face_starts[seg]), int(self.face_counts[seg])
        code = self.face_local[k0:k0 + m].astype(np.int64)
        mask = (1 << kernels.LOCAL_BITS) - 1
        place = [code & mask, (code >> kernels.LOCAL_BITS) & mask, code >> (2 * kernels.LOCAL_BITS)]
        shape = self.u[component].shape
        index = np.zeros(m, np.int64)
        offset = np.zeros((m, 3))
        for a in range(self.ndim):
            i = self.box_lo[particle, a] + place[a]
            half = 0.0 if a == component else 0.5
            offset[:, a] = self.origin[a] + (i - G + half) * self.grid.spacing - self.face_position[particle, a]
            n = self.grid.shape[a]
            wrapped = (i - G) % n + G if self.periodic[a] else i
            index = index * shape[a] + wrapped if a else wrapped
        if self.ndim == 2:
            index = index * shape[2] + G
        return index, self.face_frac[k0:k0 + m].copy(), offset

    def solid_fraction(self) -> np.ndarray:
        """Cell-centred solid volume fraction (sum over particles; > 1 where particles overlap)."""
        out = np.zeros(self.grid.shape)
        p = self.particles
        if p.count:
            if not self._faces_valid:
                self._update_boxes()
            kernels.solid_fraction_cells(p.position, p.radius, self.box_lo, self.box_n, self.origin, self.grid.spacing,
                                         self.shape_arr, self.periodic, self.ndim, self.numerics.subsamples, out,
                                         *self._shape_args())
        return out

    def _surface_args(self):
        """Shape arrays of :func:`kernels.ghost_rows`."""
        shape_id, _, semi, planes, n_planes, rot = self._shape_args()
        return shape_id, semi, planes, n_planes, rot

    def _shape_args(self):
        """Shape arrays of the volume-fraction kernels (see :func:`kernels._body_fraction`)."""
        p = self.particles
        if self.ndim == 3:
            # polyhedra: the body -> world matrix, row by row (spheres do not read it)
            rot = (np.ascontiguousarray(p.rotation_matrices().reshape(-1, 9)) if not p.spherical
                   else np.zeros((p.count, 9)))
        else:
            theta = p.angle()
            rot = np.ascontiguousarray(np.column_stack([np.cos(theta), np.sin(theta)]))
        return (p.shape_id, p.inner_radius, np.ascontiguousarray(p.semi_axes), np.ascontiguousarray(p.planes),
                p.n_planes, rot)

    # --- time step ------------------------------------------------------------------------
    def max_velocity(self) -> float:
        # over the domain's cells and faces, boundary faces included, ghosts left out: a ghost beside
        # a moving wall holds up to 2 V (the interior mirrored about the wall value), and in 2D the
        # out-of-plane ghost layers hold such values too; until 2026-12-16 the maximum included
        # them, which halved the step of 2D runs with inflow or moving-wall sides
        shape = self.grid.shape
        interior = [tuple(slice(G, G + n + (1 if a == c else 0)) for a, n in enumerate(shape)) for c in range(self.ndim)]
        vmax = max(kernels.max_abs(self.u[c][interior[c]]) for c in range(self.ndim))
        p = self.particles
        if p.count:
            vp = np.abs(p.velocity).max() + (np.linalg.norm(p.omega, axis=1) * p.radius).max()
            vmax = max(vmax, vp)
        return vmax

    def stable_dt(self) -> float:
        h = self.grid.spacing
        num = self.numerics
        vmax = self.max_velocity()
        if not math.isfinite(vmax):
            raise self._fail("the velocity became NaN or infinite (the run diverged)")
        dt = num.dt_max
        moving = num.advection or (self.particles.count and not self.particles.fixed.all())
        if vmax > 0 and moving:  # unsteady Stokes past fixed grains has no Courant limit
            dt = min(dt, num.cfl * h / vmax)
        if self.viscous_mode == "explicit":
            dt = min(dt, num.viscous_number * h * h / (2 * self.ndim * self.fluid.kinematic_viscosity))
        if not math.isfinite(dt):
            # fluid at rest with no other limit: the viscous scale bounds the first step
            dt = h * h / self.fluid.kinematic_viscosity
        return dt

    # --- the step -------------------------------------------------------------------------
    def _unknown_slices(self, c):
        start, stop = self.grid.unknown_face_range(c)
        sl = []
        for a in range(3):
            if a == c:
                sl.append(slice(G + start, G + stop))
            else:
                sl.append(slice(G, G + self.grid.shape[a]))
        return tuple(sl)

    def _explicit_part(self, dt):
        """Right-hand sides of the momentum predictor on the unknown faces, without forcing:
        u^n + dt AB2(-div(u u) + f/rho) + dt nu Lap u^n (explicit) or + dt/2 nu Lap u^n (CN)."""
        grid, nu, rho = self.grid, self.fluid.kinematic_viscosity, self.fluid.density
        ndim = self.ndim
        explicit_now, base = [], []
        for c in range(ndim):
            shp = grid.component_shape(c)
            lo = np.array([G, G, G], dtype=np.int64)
            hi = np.array([s - G for s in shp], dtype=np.int64)
            kernels.momentum_terms(self.u[c], self.u[0], self.u[1], self.u[2], c, lo, hi, grid.spacing,
                                   self.numerics.advection, ndim, self._scratch_adv[c], self._scratch_lap[c],
                                   self._blend_bands())
        weight = 1.0 - self.theta
        for c in range(ndim):
            sl = self._unknown_slices(c)
            shape = tuple(t.stop - t.start for t in sl)
            e = np.empty(shape)
            b = np.empty(shape)
            prev = self._explicit_prev[c]
            ab2 = prev is not None and self.dt_prev is not None and bool(self.numerics.advection)
            r = dt / self.dt_prev if ab2 else 0.0
            # one pass over the faces (kernels.explicit_rhs) instead of seven NumPy temporaries:
            # e = f/rho - div(u u), then AB2 and u^n + dt (e + (1 - theta) nu Lap u^n)
            kernels.explicit_rhs(self.u[c], self._scratch_adv[c], self._scratch_lap[c], prev if ab2 else e,
                                 sl[0].start, sl[1].start, sl[2].start, self.body_force[c] / rho, dt,
                                 1.0 + 0.5 * r, 0.5 * r, ab2, weight * nu, e, b)
            explicit_now.append(e)
            base.append(b)
        self._explicit_prev = explicit_now
        if self.incremental_pressure:
            q = np.ascontiguousarray(self.pressure * (dt / rho))
            for c in range(ndim):
                g = self._grad_scratch[c]
                g.fill(0.0)
                lo, hi = grid.boundaries[c]
                kernels.subtract_gradient(g, q, c, self.shape_arr, lo, hi, grid.spacing)  # g = -dt grad(p^n)/rho
                base[c] += g[self._unknown_slices(c)]
        return base

    def _predict_and_project(self, dt, base, forcing):
        """u* from the predictor (with the direct forcing, if any), then the projection."""
        grid, nu, rho = self.grid, self.fluid.kinematic_viscosity, self.fluid.density
        t0 = _time.perf_counter()
        for c in range(self.ndim):
            sl = self._unknown_slices(c)
            rhs = base[c] if forcing is None else base[c] + dt * forcing[c][sl]
            if self.theta > 0:
                self._implicit_viscous(c, sl, rhs, self.theta * dt * nu)
            else:
                self.u[c][sl] = rhs
                self._outflow_faces(c)
            self._fill(c)
        t1 = _time.perf_counter()
        self.timings.viscous += t1 - t0
        kernels.divergence(self.u[0], self.u[1], self.u[2], *grid.shape, grid.spacing, self.ndim, self._div)
        phi = self.pressure_solver.solve(self._div, 0.0, 1.0)
        self._apply_gradient(phi)
        if not self.incremental_pressure:
            self.pressure = rho * phi / dt
        self.timings.poisson += _time.perf_counter() - t1
        return phi

    def _fill(self, c):
        fill_ghosts(self.grid, c, self.u[c], homogeneous=self._homogeneous)

    def _implicit_viscous(self, c, sl, rhs, beta):
        """(I - beta Lap) u_c = rhs by transforms, on the unknowns of :func:`grid.velocity_kinds`
        (the boundary faces of an outflow side are not among them: the rhs there is dropped, and
        the face takes the zero-gradient value of the solution)."""
        grid = self.grid
        inner = helmholtz_inner_slices(grid, c)
        if inner[c] == sl[c]:
            x = rhs
        else:  # outflow boundary faces are in sl but not in inner: cut them off
            start = inner[c].start - sl[c].start
            cut = [slice(None)] * 3
            cut[c] = slice(start, start + inner[c].stop - inner[c].start)
            x = rhs[tuple(cut)]
        lift = helmholtz_lifting(grid, c, self.u[c], self._homogeneous)
        if lift is not None:
            x = x + beta * lift
        self.u[c][inner] = self.velocity_solvers[c].solve(x, 1.0, -beta)
        self._outflow_faces(c)

    def _outflow_faces(self, c):
        """Normal velocity on an outflow side: the zero-gradient value u_n = u_{n-1} of the
        predictor, which the projection then corrects; the same in the explicit and the implicit
        path (the implicit solve has no unknown there)."""
        grid = self.grid
        if grid.periodic(c):
            return
        for side, (face, nb) in enumerate(((G, G + 1), (G + grid.shape[c], G + grid.shape[c] - 1))):
            if grid.boundaries[c][side] == OUTFLOW:
                dst = [slice(None)] * 3
                src = [slice(None)] * 3
                dst[c], src[c] = face, nb
                self.u[c][tuple(dst)] = self.u[c][tuple(src)]

    def _apply_gradient(self, phi):
        grid = self.grid
        phi = np.ascontiguousarray(phi)
        for c in range(self.ndim):
            lo, hi = grid.boundaries[c]
            kernels.subtract_gradient(self.u[c], phi, c, self.shape_arr, lo, hi, grid.spacing)
            self._fill(c)

    def _rigid_velocities(self, dt, integrals=None):
        """Eqs. 46-47 (relative form, see the module docstring): new U, W of the free particles
        and the hydrodynamic force and torque of every particle, from u~. ``integrals``: the
        face integrals (impulse, angular, solid_volume) when the face-list pass made them
        already (:meth:`_update_boxes`)."""
        p = self.particles
        n = p.count
        if integrals is None:
            integrals = (np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)))
            self._face_integrals(p.velocity, p.omega, *integrals)
        impulse, angular, solid_volume = integrals
        rho = self.fluid.density
        impulse *= rho
        angular *= rho
        p.force_hydro = impulse / dt
        p.torque_hydro = angular / dt
        p.extra["discrete_volume"] = solid_volume
        free = ~p.fixed
        if free.any() and not (p.shape_id[free] == POLYHEDRON).any():
            # Eqs. 46-47's update per particle in one loop (the NumPy form below, 3 ms for 6400 disks
            # in temporaries and fancy indexing; the same expressions, so the same bits)
            kernels.rigid_kick(np.flatnonzero(free), p.mass, p.volume, p.inertia, rho, self.gravity, impulse, angular,
                               p.force_external, p.torque_external, dt, p.velocity, p.omega, self.ndim)
        elif free.any():
            m = p.mass[free][:, None]
            buoyant = (p.mass[free] - rho * p.volume[free])[:, None] * self.gravity[None, :]
            p.velocity[free] += (impulse[free] + dt * (buoyant + p.force_external[free])) / m
            dL = angular[free] + dt * p.torque_external[free]
            dW = dL / p.inertia[free][:, None]
            poly = p.shape_id[free] == POLYHEDRON
            if poly.any():
                # a polyhedron's inertia is a tensor: dW = (R diag(1/I) R^T) dL at the current
                # orientation (then _move keeps L = I_world omega through the rotation)
                dW[poly] = np.einsum("nij,nj->ni", p.world_inverse_inertia(np.flatnonzero(free)[poly]), dL[poly])
            p.omega[free] += dW
            if self.ndim == 2:
                p.velocity[:, 2] = 0.0
                p.omega[:, :2] = 0.0

    def _face_integrals(self, velocity, omega, impulse, angular, solid_volume):
        """sum phi (u - u_s) dV and its moment per particle over the face lists (Eqs. 46-47)."""
        kernel = kernels.particle_impulse_mirror if self.numerics.mirror_exact else kernels.particle_impulse
        kernel(self.u[0].ravel(), self.u[1].ravel(), self.u[2].ravel(), self.face_starts,
                                 self.face_counts, self.face_local, self.face_frac, self.box_lo, self.face_position,
                                 self.origin, self.grid.spacing, self.shape_arr, self.periodic, velocity, omega,
                                 self.ndim, self.grid.cell_volume, impulse, angular, solid_volume)

    def _blend(self):
        """Eq. 48 on every face covered by a particle."""
        p = self.particles
        kernels.particle_blend(self.u[0].ravel(), self.u[1].ravel(), self.u[2].ravel(), self.face_starts,
                               self.face_counts, self.face_local, self.face_frac, self.box_lo, self.box_n,
                               self.face_position,
                               self.origin, self.grid.spacing, self.shape_arr, self.periodic, p.velocity, p.omega,
                               self.ndim, self._blend_bands())
        for c in range(self.ndim):
            fill_ghosts(self.grid, c, self.u[c])

    def _blend_bands(self):
        """Bands of the first axis for the parallel blend and the momentum terms: two per thread
        (a settled bed or a cluster leaves some bands nearly empty), at most one per cell row.
        Neither result depends on the number."""
        import numba

        return int(max(1, min(2 * numba.get_num_threads(), self.grid.shape[0])))

    def _advance(self, dt):
        """One step: predictor + projection, rigid-body constraint (``numerics.constraint``:
        "blend" = Eqs. 46-48 as in the report, "exact" = :meth:`_advance_exact`), positions."""
        p = self.particles
        base = self._explicit_part(dt)
        if p.count == 0 and not self.tubes and self.flow_rate is None:
            phi = self._predict_and_project(dt, base, None)
            if self.incremental_pressure:
                self.pressure += self.fluid.density * phi / dt
            return
        t0 = _time.perf_counter()
        if self.constraint_mode == "exact":
            self._advance_exact(dt, base)
            self.timings.particles += _time.perf_counter() - t0
            return
        free = ~p.fixed
        self._predict_and_project(dt, base, None)
        t1 = _time.perf_counter()
        old_velocity = p.velocity.copy()
        old_omega = p.omega.copy()
        integrals = None
        if not self._faces_valid or free.any():
            # the lists at t^n (the projection does not use them), and Eqs. 46-47's integrals over
            # u~ in the same pass (mirror-exact: by their own kernel, from the lists)
            if self.numerics.mirror_exact:
                self._update_boxes()
            else:
                integrals = (np.zeros((p.count, 3)), np.zeros((p.count, 3)), np.zeros((p.count, 3)))
                self._update_boxes(integrals)
        self._rigid_velocities(dt, integrals)
        # positions (and contacts) first: Eq. 48 then imposes the post-contact rigid motion (the
        # face lists and their offsets are those of t^n, so the blend is unaffected by the move)
        self._move(np.flatnonzero(free), old_velocity[free], dt, old_omega[free])
        self._blend()
        self.timings.particles += _time.perf_counter() - t1

    def _constraint_rows(self):
        """Per component: the sparse ghost-point constraint operator C_c (rows: ghost faces, see
        :func:`kernels.ghost_rows`), the face each row's multiplier sits on, its particle, and
        the surface point and face centre relative to that particle's centre. Cached while all
        particles are fixed; rebuilt every step otherwise."""
        if getattr(self, "_exact_rows", None) is not None:
            return self._exact_rows
        import scipy.sparse as sp

        p = self.particles
        if not self._faces_valid:
            self._update_boxes()
        out = []
        self.direct_rows = 0  # rows made direct near contacts, in this build (a diagnostic)
        width = 1 + 2**self.ndim
        for c in range(self.ndim):
            shp = np.array(self.u[c].shape, dtype=np.int64)
            # bound on the rows: every face in a particle box, plus every face per tube wall
            cap = int(np.prod(self.box_n, axis=1).sum()) + len(self.tubes) * int(np.prod(shp))
            faces = np.zeros(cap, np.int64)
            owner = np.zeros(cap, np.int64)
            cols = np.zeros((cap, width), np.int64)
            weights = np.zeros((cap, width))
            counts = np.zeros(cap, np.int64)
            r_surface = np.zeros((cap, 3))
            r_face = np.zeros((cap, 3))
            nrow = kernels.ghost_rows(c, p.position, p.radius, self.box_lo, self.box_n, self.origin, self.grid.spacing,
                                      self.shape_arr, self.periodic, shp, self.ndim, faces, owner, cols, weights, counts,
                                      r_surface, r_face, *self._surface_args())
            if p.count > 1 and nrow:
                self._direct_rows_near_contact(owner[:nrow], r_surface[:nrow], r_face[:nrow], weights, counts)
            for axis, c1, c2, rad in self.tubes:
                nrow = kernels.tube_rows(c, axis, c1, c2, rad, self.origin, self.grid.spacing, self.shape_arr, shp,
                                         self.ndim, p.count, faces, owner, cols, weights, counts, r_surface, r_face, nrow)
            cnt = counts[:nrow]
            mask = np.arange(width)[None, :] < cnt[:, None]
            row_idx = np.repeat(np.arange(nrow), width).reshape(nrow, width)[mask]
            mat = sp.csr_matrix((weights[:nrow][mask], (row_idx, cols[:nrow][mask])), shape=(nrow, int(np.prod(shp))))
            out.append((mat, faces[:nrow].copy(), owner[:nrow].copy(), r_surface[:nrow].copy(), r_face[:nrow].copy()))
        if p.fixed.all():
            self._exact_rows = out
        return out

    def _direct_rows_near_contact(self, owner, r_surface, r_face, weights, counts):
        """Rows whose image point (or its interpolation stencil) reaches into another particle
        become direct rows u_ghost = u_s (first order). A mirrored row there would interpolate
        faces that belong to the neighbour (its ghost or free interior faces): in a dense bed
        with gaps under a cell that made GMRES stagnate near 1e-5 after thousands of iterations,
        while the same centres with radii shrunk by 5 % (gaps of 1.2 cells) converge in 280."""
        from scipy.spatial import cKDTree

        p = self.particles
        g = self.grid
        h = g.spacing
        lengths = np.array(g.lengths, float)
        lengths = np.where(np.arange(3) < self.ndim, lengths, 1.0)
        per = np.array([bool(self.periodic[a]) and a < self.ndim for a in range(3)])
        span = 4.0 * lengths.max() + 4.0 * float(p.radius.max())

        def local(x):
            y = x - self.origin
            y = np.where(per, np.mod(y, lengths), y + 0.5 * span)  # non-periodic: shifted into [0, span)
            if self.ndim == 2:
                y[..., 2] = 0.5
            return y

        box = np.where(per, lengths, 2.0 * span)
        tree = cKDTree(local(p.position), boxsize=box)
        image = p.position[owner] + 2.0 * r_surface - r_face
        k = min(4, p.count)
        dist, idx = tree.query(local(image), k=k)
        dist = dist.reshape(len(owner), k)
        idx = idx.reshape(len(owner), k)
        reach = 0.5 * math.sqrt(self.ndim) * h  # the interpolation cell around the image point
        near = ((idx != owner[:, None]) & (dist < p.radius[idx] + reach)).any(axis=1)
        rows = np.flatnonzero(near)
        weights[rows, 0] = 1.0
        counts[rows] = 1
        self.direct_rows += int(rows.size)

    @staticmethod
    def _rigid_at(c, U, W, r):
        """Component c of U + W x r for rows (U, W, r: (nrow, 3))."""
        if c == 0:
            return U[:, 0] + W[:, 1] * r[:, 2] - W[:, 2] * r[:, 1]
        if c == 1:
            return U[:, 1] + W[:, 2] * r[:, 0] - W[:, 0] * r[:, 2]
        return U[:, 2] + W[:, 0] * r[:, 1] - W[:, 1] * r[:, 0]

    def _advance_exact(self, dt, base):
        """The distributed Lagrange multiplier solved exactly (Glowinski et al. 1999), with a
        second-order sharp interface (ghost points) instead of the one-shot correction of
        Eq. 48. Unknowns: the multiplier f on the ghost faces and, for free particles, U^{n+1}
        and W^{n+1}; equations, solved together by GMRES:

            C P H^{-1} (b + dt R^T f) - u_s(U, W) = 0                      (no slip on the surface)
            M (U - U^n) - rho_f (Q^{n+1} - Q^n) + dt rho_f dV sum f = dt ((M - rho_f V) g + F_ext)
            I (W - W^n) - rho_f (L^{n+1} - L^n) + dt rho_f dV sum r x f = dt T_ext

        (P: projection, H: viscous operator, C: ghost rows, R^T: multiplier placed on the
        ghost faces; Q, L: sum phi u dV and sum phi r x u dV of the fluid filling the particle,
        which is left free inside the ghost layer). The hydrodynamic force is
        -rho_f dV sum f + rho_f (Q^{n+1} - Q^n)/dt. Solving the coupling implicitly keeps it stable at any density ratio above 1/2
        and removes the O(sqrt(nu dt)) slip the one-shot correction leaves, so steady beds may
        take large backward-Euler steps."""
        from . import krylov

        p = self.particles
        if (~p.fixed).any() or not self._faces_valid:
            self._update_boxes()
        rows = self._constraint_rows()
        nd = self.ndim
        nrot = 1 if nd == 2 else 3
        rot_axes = [2] if nd == 2 else [0, 1, 2]
        sizes = [r[0].shape[0] for r in rows]
        offs = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        nf = int(offs[-1])
        free_idx = np.flatnonzero(~p.fixed)
        nfree = free_idx.size
        slot = -np.ones(p.count + 1, np.int64)  # the last entry: tube walls (fixed)
        slot[free_idx] = np.arange(nfree)
        flow = self.flow_rate
        ng = 1 if flow is not None else 0
        if flow is not None:
            f_axis, f_target, f_mask = flow
            sl = [slice(G, G + m) for m in self.grid.shape]
            f_slice = tuple(sl)
            f_weight = (np.ones(self.grid.shape) if f_mask is None else np.asarray(f_mask, float))
            f_weight = f_weight / f_weight.sum()

            def mean_flow():
                return float((self.u[f_axis][f_slice] * f_weight).sum())
        rho, dv = self.fluid.density, self.grid.cell_volume
        mass, vol, inertia, radius = p.mass, p.volume, p.inertia, p.radius
        b_lin = dt * rho * dv / mass
        b_rot = dt * rho * dv * radius / inertia
        # the rotational unknowns are r W; an angular impulse dL changes them by r I^-1 dL: for
        # polyhedra with the world inverse inertia tensor at this step's orientation (their rows
        # are overwritten below; the scalar form is kept for the others, bit for bit)
        poly_free = np.flatnonzero(p.shape_id[free_idx] == POLYHEDRON)
        inv_world = p.world_inverse_inertia(free_idx[poly_free]) if poly_free.size else None

        def poly_rows(v):
            """r I^-1 v for the free polyhedra's angular vectors v (n_poly, 3)."""
            return radius[free_idx[poly_free], None] * np.einsum("nij,nj->ni", inv_world, v)

        forcing = [np.zeros_like(self.u[c]) for c in range(3)]
        zero_base = [np.zeros_like(b) for b in base]
        row_slot = [slot[rows[c][2]] for c in range(nd)]
        row_free = [row_slot[c] >= 0 for c in range(nd)]

        def split(x):
            f = x[:nf]
            q = x[nf:nf + nfree * (nd + nrot)].reshape(nfree, nd + nrot) if nfree else np.zeros((0, nd + nrot))
            return f, q

        def velocities(q):
            """(U, W) per particle as (count + 1, 3) arrays from the free unknowns (fixed: zero); the
            last row is the tube walls' owner index, at rest."""
            U = np.zeros((p.count + 1, 3))
            W = np.zeros((p.count + 1, 3))
            if nfree:
                U[free_idx, :nd] = q[:, :nd]
                W[free_idx[:, None], rot_axes] = q[:, nd:] / radius[free_idx, None]
            return U, W

        def sums(f):
            """Per free particle: sum f per component and sum r x f (torque axes)."""
            lin = np.zeros((nfree, nd))
            ang = np.zeros((nfree, 3))
            for c in range(nd):
                fc = f[offs[c]:offs[c + 1]]
                m = row_free[c]
                s = row_slot[c][m]
                lin[:, c] = np.bincount(s, weights=fc[m], minlength=nfree)
                rf = rows[c][4][m]
                e = np.zeros((m.sum(), 3))
                e[:, c] = fc[m]
                torque = np.cross(rf, e)
                for j in range(3):
                    ang[:, j] += np.bincount(s, weights=torque[:, j], minlength=nfree)
            return lin, ang[:, rot_axes]

        def matvec(x):
            f, q = split(x)
            for c in range(nd):
                if ng:
                    forcing[c].fill(x[-1] if c == f_axis else 0.0)
                    forcing[c].ravel()[rows[c][1]] += f[offs[c]:offs[c + 1]]
                else:
                    forcing[c].ravel()[rows[c][1]] = f[offs[c]:offs[c + 1]]
            self._homogeneous = True
            try:
                self._last_phi = self._predict_and_project(dt, zero_base, forcing)
            finally:
                self._homogeneous = False
            U, W = velocities(q)
            ya = []
            for c in range(nd):
                yc = rows[c][0] @ self.u[c].ravel()
                if nfree:
                    own = rows[c][2]
                    yc = yc - np.where(row_free[c], self._rigid_at(c, U[own], W[own], rows[c][3]), 0.0)
                ya.append(yc)
            out = [np.concatenate(ya) + eps * f]
            if nfree:
                lin, ang = sums(f)
                mom, angm = interior()
                yb = q[:, :nd] - (rho / mass[free_idx])[:, None] * mom[:, :nd] + b_lin[free_idx, None] * lin
                yr = q[:, nd:] - (rho * radius[free_idx] / inertia[free_idx])[:, None] * angm + b_rot[free_idx, None] * ang
                if inv_world is not None:
                    yr[poly_free] = q[poly_free, nd:] - poly_rows(rho * angm[poly_free] - dt * rho * dv * ang[poly_free])
                out.append(np.column_stack([yb, yr]).ravel())
            if ng:
                out.append(np.array([mean_flow()]))
            return np.concatenate(out)

        def interior():
            """sum phi u dV and sum phi r x u dV of the current field over each free particle."""
            lin_m = np.zeros((p.count, 3))
            ang_m = np.zeros((p.count, 3))
            vol_m = np.zeros((p.count, 3))
            zero = np.zeros((p.count, 3))
            self._face_integrals(zero, zero, lin_m, ang_m, vol_m)
            return lin_m[free_idx], ang_m[free_idx][:, rot_axes]

        if nfree:
            mom_n, ang_n = interior()  # the fluid filling the particles at t^n
        phi0 = self._predict_and_project(dt, base, None)
        u0 = [self.u[c].copy() for c in range(nd)]
        rhs_a = []
        vel_ext = np.vstack([p.velocity, np.zeros((1, 3))])  # the tube walls are at rest
        omega_ext = np.vstack([p.omega, np.zeros((1, 3))])
        for c in range(nd):
            own = rows[c][2]
            us_fixed = self._rigid_at(c, vel_ext[own], omega_ext[own], rows[c][3])
            rhs_a.append(np.where(row_free[c], 0.0, us_fixed) - rows[c][0] @ u0[c].ravel())
        rhs = [np.concatenate(rhs_a)]
        if nfree:
            fi = free_idx
            buoy = (mass[fi] - rho * vol[fi])[:, None] * self.gravity[None, :nd]
            mom0, ang0 = interior()  # of u0, the unforced predictor
            yb = p.velocity[fi, :nd] + (rho * (mom0[:, :nd] - mom_n[:, :nd]) + dt * (buoy + p.force_external[fi, :nd])) / mass[fi, None]
            w_now = p.omega[fi][:, rot_axes] * radius[fi, None]
            d_ang = rho * (ang0 - ang_n) + dt * p.torque_external[fi][:, rot_axes]
            yr = w_now + d_ang * (radius[fi] / inertia[fi])[:, None]
            if inv_world is not None:
                yr[poly_free] = w_now[poly_free] + poly_rows(d_ang[poly_free])
            rhs.append(np.column_stack([yb, yr]).ravel())
        if ng:
            rhs.append(np.array([f_target - mean_flow()]))
        rhs = np.concatenate(rhs)
        n = rhs.size
        # The multiplier is unique only up to gradient fields supported on the ghost layer (the
        # projection removes them). A tiny Tikhonov shift eps on the f block pins that part to
        # zero, so the last step's solution can start the next solve without its null-space
        # part growing until round-off stalls it; the bias is eps |f|, far below the tolerance.
        eps = 0.0  # matvec reads it: the probe below measures the unshifted operator
        if getattr(self, "_exact_shift", None) is None:
            probe = np.zeros(n)
            probe[:nf] = 1.0
            self._exact_shift = SHIFT * float(np.linalg.norm(matvec(probe)[:nf])) / np.sqrt(max(nf, 1))
        eps = self._exact_shift
        x0 = getattr(self, "_exact_guess", None)
        if x0 is not None and x0.size != n:
            x0 = None
        if x0 is None and nfree:
            x0 = np.zeros(n)
            q0 = np.column_stack([p.velocity[free_idx, :nd], p.omega[free_idx][:, rot_axes] * radius[free_idx, None]]).ravel()
            x0[nf:nf + q0.size] = q0  # a prescribed flow rate adds one more unknown at the end (starts at 0)
        # tolerance against the size of the velocity itself: near steady state the residual to
        # remove is tiny next to u0, and round-off in u0 sets a floor relative to |u0|
        vmax = max(max(float(np.abs(u0[c]).max()) for c in range(nd)), float(np.abs(p.velocity).max(initial=0.0)))
        scale = max(float(np.linalg.norm(rhs)), np.sqrt(n) * vmax, 1e-300)
        atol = self.numerics.constraint_tolerance * scale
        # a long restart cycle: GMRES(60) stagnates near 1e-5 on beds of 4 or more spheres (the
        # spectrum spreads with the number of bodies) where GMRES(300) converges in 130-270
        # iterations; the Krylov basis is capped at about 160 MB
        restart = int(np.clip(2e7 / max(n, 1), 60, 400))
        sol, ok, history = krylov.gmres(matvec, rhs, x0, atol=atol, restart=restart, max_restarts=max(4, 2400 // restart))
        self.constraint_iterations = len(history)
        self.constraint_history = history
        if not ok:
            raise ConvergenceError(f"rigid-body constraint (GMRES) did not converge in {len(history)} iterations "
                                   f"at t = {self.time:.6g} s", [h / scale for h in history])
        # a moving particle changes the ghost set: then the next solve starts from the particle
        # velocities only
        self._exact_guess = sol if p.fixed.all() else None
        matvec(sol)
        # the step's projection potential is that of u0 plus that of the multiplier's part (the
        # matvecs only set the latter)
        if self.incremental_pressure:
            self.pressure += rho * (phi0 + self._last_phi) / dt
        else:
            self.pressure = rho * (phi0 + self._last_phi) / dt
        for c in range(nd):
            # in 2D the z ghost layers are neither filled nor read: adding u0 there as well would
            # double them every step (they hold the last full state), and they would overflow
            self.u[c][self._plane] += u0[c][self._plane]
            fill_ghosts(self.grid, c, self.u[c])
        f, q = split(sol)
        force = np.zeros((p.count + 1, 3))  # the last row: the tube walls
        torque = np.zeros((p.count + 1, 3))
        for c in range(nd):
            fc = -rho * dv * f[offs[c]:offs[c + 1]]
            own = rows[c][2]
            np.add.at(force[:, c], own, fc)
            e = np.zeros((own.size, 3))
            e[:, c] = fc
            np.add.at(torque, own, np.cross(rows[c][4], e))
        if nfree:
            U, W = velocities(q)
            mom1, ang1 = interior()
            force[free_idx, :nd] += rho * (mom1[:, :nd] - mom_n[:, :nd]) / dt
            torque[free_idx[:, None], rot_axes] += rho * (ang1 - ang_n) / dt
            old = p.velocity[free_idx].copy()
            old_w = p.omega[free_idx].copy()
            p.velocity[free_idx] = U[free_idx]
            p.omega[free_idx] = W[free_idx]
            self._move(free_idx, old, dt, old_w)
        p.force_hydro = force[:-1]
        p.torque_hydro = torque[:-1]
        self.tube_force = force[-1]
        if ng:
            self.driving_gradient = rho * float(sol[-1])  # the mean pressure gradient [Pa/m]

    def _setup_dem(self, contacts, walls, dem_dt):
        """DEM contacts between the particles and with the domain's no-slip sides (planes) and any
        extra ``walls``; gravity reaches the DEM through the held hydrodynamic acceleration."""
        from .contacts import Wall
        from .dem import DEM, DomainBox

        g = self.grid
        lo = np.asarray(g.origin, float)
        hi = lo + np.asarray(g.lengths, float)
        planes = []
        for a in range(self.ndim):
            if g.periodic(a):
                continue
            for side, point in ((0, lo), (1, hi)):
                normal = np.zeros(3)
                normal[a] = 1.0 if side == 0 else -1.0
                planes.append(Wall("plane", point=tuple(point), normal=tuple(normal)))
        box = DomainBox(tuple(lo), tuple(np.where(self.periodic, g.lengths, 0.0)), tuple(bool(x) for x in self.periodic))
        if contacts.lubrication:
            import dataclasses

            # the film below one cell is what the grid cannot resolve: the correction covers it
            contacts = dataclasses.replace(
                contacts, lubrication_viscosity=contacts.lubrication_viscosity or self.fluid.viscosity,
                lubrication_cutoff=contacts.lubrication_cutoff or g.spacing)
        vmax = max(float(np.abs(self.particles.velocity).max()), 0.0)
        self.dem = DEM(self.particles, contacts, walls=planes + list(walls), box=box, dt=dem_dt,
                       impact_velocity=max(vmax, 0.05))
        self.dem_substeps = []

    def _move(self, idx, old_velocity, dt, old_omega=None):
        """Eq. 55 for the particles ``idx`` (trapezoidal in the velocity) and the exact rotation of
        their orientation; then the domain check.

        With contacts (the report's third step, Eqs. 53-54): the change of U, W the fluid step
        gave is held as a constant acceleration while the DEM integrates the contacts over
        ceil(dt / dt_DEM) sub-steps from (X^n, U^n); with no contact this reproduces Eq. 55
        exactly (constant acceleration, velocity Verlet)."""
        if idx.size == 0:
            return
        p = self.particles
        if self.dem is not None:
            acc = np.zeros_like(p.velocity)
            ang = np.zeros_like(p.omega)
            acc[idx] = (p.velocity[idx] - old_velocity) / dt
            if old_omega is not None:
                ang[idx] = (p.omega[idx] - old_omega) / dt
                p.omega[idx] = old_omega
            p.velocity[idx] = old_velocity
            # sub-step only when a contact can act during this step: if every gap exceeds what
            # the fastest approach could close, one step of dt is exact (constant acceleration)
            reach = float(np.linalg.norm(old_velocity, axis=1).max() + np.linalg.norm(acc[idx], axis=1).max() * dt) * dt
            gap_needed = 2.0 * reach + self.dem.lubrication_cutoff + 1e-12
            if self.dem.stats_arr[0] + self.dem.stats_arr[1] == 0 and self.dem.min_gap() > gap_needed:
                n_sub = 1
            else:
                n_sub = max(1, int(math.ceil(dt / self.dem.dt - 1e-9)))
            self.dem.advance(n_sub, dt / n_sub, external_acceleration=acc, external_angular=ang)
            self.dem_substeps.append(n_sub)
            if not (self.dem.polygons or self.dem.polyhedra):  # those DEMs turn them inside the sub-steps
                p.orientation[idx] = quaternion_step(p.orientation[idx], p.omega[idx], dt)
            self._check_inside()
            return
        poly = idx[p.shape_id[idx] == POLYHEDRON]
        momentum = np.einsum("nij,nj->ni", p.world_inertia(poly), p.omega[poly]) if poly.size else None
        # trapezoidal in the velocity and in the angular velocity (second order; only shapes other
        # than spheres feel the orientation)
        rigid_drift(np.ascontiguousarray(idx, dtype=np.int64), p.position, p.velocity,
                    np.ascontiguousarray(old_velocity, dtype=float), p.omega,
                    np.ascontiguousarray(old_velocity if old_omega is None else old_omega, dtype=float),
                    old_omega is not None, p.orientation, float(dt))
        if poly.size:
            # torque-free between the fluid's kicks, a body keeps its angular momentum while its
            # world inertia turns with it: omega = I_world(q^{n+1})^-1 L (Euler's equations'
            # gyroscopic term; nothing changes for an isotropic body such as a cube)
            p.omega[poly] = np.einsum("nij,nj->ni", p.world_inverse_inertia(poly), momentum)
        self._check_inside()

    def _check_inside(self):
        p, g = self.particles, self.grid
        lo = np.asarray(g.origin)
        hi = lo + g.lengths
        for a in range(self.ndim):
            if g.periodic(a):
                continue
            # with wall contacts a grain may press slightly into a side (its face box must stay
            # inside the ghost layers: less than one cell)
            slack = 0.0 if self.dem is None else np.minimum(0.5 * p.radius, 0.9 * g.spacing)
            if self.dem is not None and self.dem.polygons:
                # a polygon resting on a side reaches it with its face, not its circumscribed circle
                low, high = self.dem.polygon_extent(a)
            elif self.dem is not None and self.dem.polyhedra:
                low, high = self.dem.polyhedron_extent(a)
            else:
                low, high = p.position[:, a] - p.radius, p.position[:, a] + p.radius
            out = (low < lo[a] - slack) | (high > hi[a] + slack)
            if out.any():
                i = int(np.flatnonzero(out)[0])
                why = "contacts are not enabled" if self.dem is None else "through the wall contact"
                raise self._fail(f"particle {i} reached the {'xyz'[a]} boundary ({why})")

    def step(self, dt: float | None = None) -> float:
        if dt is None:
            dt = self.stable_dt()
        if self.first_dt is None:
            self.first_dt = dt
        elif dt < self.numerics.min_dt_fraction * self.first_dt:
            raise self._fail(f"the time step collapsed to {dt:.3e} s")
        if self._snapshot_state is None or self.step_count - self._snapshot_state[1] >= self.snapshot_interval:
            # the last good state to save when a later step diverges (every few steps: a copy
            # of every field each step would cost as much as the advection)
            self._snapshot_state = self._snapshot()
        t0 = _time.perf_counter()
        before = self.timings.poisson + self.timings.viscous + self.timings.particles
        self._advance(dt)
        after = self.timings.poisson + self.timings.viscous + self.timings.particles
        self.timings.fluid += _time.perf_counter() - t0 - (after - before)
        self.time += dt
        self.step_count += 1
        self.dt_prev = dt
        self.timings.steps += 1
        return dt

    # --- state ----------------------------------------------------------------------------
    snapshot_interval = 20
    _snapshot_state = None

    def _snapshot(self):
        # the pressure is state of the incremental correction
        return (self.time, self.step_count, [u.copy() for u in self.u], self.particles.copy(), self.pressure.copy())

    def _restore(self, snap):
        self.time, self.step_count, u, part, pressure = snap
        self.u = u
        self.pressure = pressure
        part.extra = self.particles.extra
        self.particles = part
        if self.dem is not None:
            self.dem.particles = part
            self.dem.reset()
        self._faces_valid = False

    failure_state_path: Path | None = None

    def _fail(self, message: str) -> SimulationError:
        path = None
        if self._snapshot_state is not None and not all(np.isfinite(u).all() for u in self.u):
            self._restore(self._snapshot_state)
        if self.failure_state_path is not None:
            try:
                self.save_state(self.failure_state_path)
                path = self.failure_state_path
            except OSError:
                path = None
        return SimulationError(message, self.time, path)

    def save_state(self, path) -> Path:
        from ..io import atomic_write

        data = {f"u{c}": self.u[c] for c in range(3)}
        data.update({f"particle_{k}": v for k, v in self.particles.state_arrays().items()})
        data.update(time=self.time, step=self.step_count, dt_prev=self.dt_prev if self.dt_prev else 0.0,
                    pressure=self.pressure)
        for c in range(self.ndim):
            if self._explicit_prev[c] is not None:
                data[f"explicit_prev{c}"] = self._explicit_prev[c]
        if self.dem is not None:
            data.update({f"dem_{k}": v for k, v in self.dem.state_arrays().items()})

        def _w(tmp):
            with open(tmp, "wb") as fh:
                np.savez(fh, **data)

        return atomic_write(path, _w)

    def load_state(self, path) -> None:
        with np.load(path) as d:
            for c in range(3):
                if d[f"u{c}"].shape != self.u[c].shape:
                    raise InputError("resume", f"checkpoint {path} is for another grid")
                self.u[c] = d[f"u{c}"].copy()
            p = self.particles
            if d["particle_position"].shape != p.position.shape:
                raise InputError("resume", f"checkpoint {path} has {d['particle_position'].shape[0]} particles, "
                                 f"the case {p.count}")
            for k in ("position", "velocity", "omega", "orientation", "force_hydro", "torque_hydro"):
                setattr(p, k, d[f"particle_{k}"].copy())
            self.time = float(d["time"])
            self.step_count = int(d["step"])
            self.dt_prev = float(d["dt_prev"]) or None
            self.pressure = d["pressure"].copy()
            self._explicit_prev = [d[f"explicit_prev{c}"].copy() if f"explicit_prev{c}" in d else None
                                   for c in range(3)]
            dem_state = {k[4:]: d[k] for k in d.files if k.startswith("dem_")}
        if self.dem is not None:
            if dem_state:
                self.dem.load_state_arrays(dem_state)  # the tangential springs go on where they were
            else:
                self.dem.reset()  # a checkpoint without contacts: springs start from zero
        self._faces_valid = False

    # --- diagnostics ----------------------------------------------------------------------
    def superficial_velocity(self) -> np.ndarray:
        """Volume-averaged velocity over the whole box (solid included, where it is the particle
        velocity): the Darcy velocity of a fixed bed."""
        out = np.zeros(3)
        for c in range(self.ndim):
            n = self.grid.shape[c]
            sl = [slice(G, G + m) for m in self.grid.shape]
            sl[c] = slice(G, G + n)  # faces 0..n-1: one per cell
            out[c] = self.u[c][tuple(sl)].mean()
        return out

    def wall_force(self) -> np.ndarray:
        """Viscous force of the fluid on the no-slip walls [N]: sum of mu du_t/dn dA with the
        wall-image gradient 2 u_first / h (zero-velocity walls)."""
        g, h, mu = self.grid, self.grid.spacing, self.fluid.viscosity
        out = np.zeros(3)
        for a in range(self.ndim):
            for side, kind in enumerate(g.boundaries[a]):
                if kind != WALL:
                    continue
                for c in range(self.ndim):
                    if c == a:
                        continue
                    sl = [slice(G, G + m) for m in g.shape]
                    sl[a] = G if side == 0 else G + g.shape[a] - 1
                    out[c] += mu * 2.0 / h * float(self.u[c][tuple(sl)].sum()) * h * h
        return out

    def max_divergence(self) -> float:
        kernels.divergence(self.u[0], self.u[1], self.u[2], *self.grid.shape, self.grid.spacing, self.ndim, self._div)
        return float(np.abs(self._div).max())

    def kinetic_energy(self) -> float:
        e = 0.0
        for c in range(self.ndim):
            sl = [slice(G, G + m) for m in self.grid.shape]
            e += 0.5 * self.fluid.density * float((self.u[c][tuple(sl)] ** 2).sum()) * self.grid.cell_volume
        return e

    def cell_velocity(self) -> np.ndarray:
        """Velocity interpolated to cell centres, shape (nx, ny, nz, 3)."""
        out = np.zeros(self.grid.shape + (3,))
        for c in range(self.ndim):
            n = self.grid.shape[c]
            sl0 = [slice(G, G + m) for m in self.grid.shape]
            sl1 = list(sl0)
            sl0[c] = slice(G, G + n)
            sl1[c] = slice(G + 1, G + n + 1)
            out[..., c] = 0.5 * (self.u[c][tuple(sl0)] + self.u[c][tuple(sl1)])
        return out

    def record(self):
        h = self.history
        h.time.append(self.time)
        h.dt.append(self.dt_prev or 0.0)
        h.superficial_velocity.append(self.superficial_velocity())
        h.max_divergence.append(self.max_divergence())
        h.kinetic_energy.append(self.kinetic_energy())
        p = self.particles
        h.position.append(p.position.copy())
        h.velocity.append(p.velocity.copy())
        h.omega.append(p.omega.copy())
        h.orientation.append(p.orientation.copy())
        h.force_hydro.append(p.force_hydro.copy())
        h.torque_hydro.append(p.torque_hydro.copy())
