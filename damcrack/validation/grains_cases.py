"""Validation cases of the particle-resolved solver (ids ``grains.*``)."""

from __future__ import annotations

import functools
import math

import numpy as np

from ..grains import diagnostics as dg
from ..grains.cases import build_case
from ..grains.grid import INFLOW, OUTFLOW, PERIODIC, WALL, Grid, fill_ghosts
from ..grains.run import run_case
from ..grains.solver import FlowSolver, FluidProperties, Numerics
from .registry import Row, case, comparison_row, relative_row

G = 2


def _order_row(name, quantity, order, expected, tol, source, note=""):
    ok = bool(math.isfinite(order) and abs(order - expected) <= tol)
    return Row(name, quantity, float(order), float(expected), "-", f"absolute {tol:g}", ok, source,
               note or f"observed order {order:.2f}")


@case("grains.projection")
def projection():
    """The MAC projection leaves a discretely divergence-free field whatever the boundaries."""
    name = "grains.projection"
    rows = []
    setups = {
        "inflow/outflow x, walls y, periodic z": ((INFLOW, OUTFLOW), (WALL, WALL), (PERIODIC, PERIODIC)),
        "walls everywhere": ((WALL, WALL),) * 3,
        "periodic everywhere": ((PERIODIC, PERIODIC),) * 3,
    }
    rng = np.random.default_rng(3)
    for label, bcs in setups.items():
        inflow = np.zeros((3, 2, 3))
        if bcs[0][0] == INFLOW:
            inflow[0, 0, 0] = 1.0
        g = Grid((16, 12, 10), 0.1, boundaries=bcs, inflow_velocity=inflow)
        s = FlowSolver(g, FluidProperties(1.0, 0.01), numerics=Numerics(viscous="explicit"))
        for c in range(3):
            s.u[c] += rng.standard_normal(s.u[c].shape)
            fill_ghosts(g, c, s.u[c])
        s.step(0.01)
        div = s.max_divergence() * g.spacing / max(s.max_velocity(), 1e-300)
        rows.append(Row(name, f"max |div u| h / max|u| after one step ({label})", div, 0.0, "-", "below 1e-11",
                        bool(div < 1e-11), "exact discrete projection (MAC grid)"))
    return rows


@case("grains.taylor_green")
def taylor_green():
    """Decaying Taylor-Green vortex (exact Navier-Stokes solution): advection, pressure and
    viscous terms together, second order in space and time."""
    name = "grains.taylor_green"
    errs, hs = [], []
    for n in (16, 32, 64):
        L = 2 * np.pi
        h = L / n
        nu = 0.01
        g = Grid((n, n, 1), h)
        s = FlowSolver(g, FluidProperties(1.0, nu), numerics=Numerics(cfl=0.3))
        xf = np.arange(n + 1) * h
        xc = (np.arange(n) + 0.5) * h
        s.u[0][G:G + n + 1, G:G + n, G] = np.sin(xf)[:, None] * np.cos(xc)[None, :]
        s.u[1][G:G + n, G:G + n + 1, G] = -np.cos(xc)[:, None] * np.sin(xf)[None, :]
        for c in range(2):
            fill_ghosts(g, c, s.u[c])
        T = 2.0
        while s.time < T - 1e-12:
            s.step(min(s.stable_dt(), T - s.time))
        decay = math.exp(-2 * nu * s.time)
        exact = np.sin(xf)[:, None] * np.cos(xc)[None, :] * decay
        errs.append(float(np.abs(s.u[0][G:G + n + 1, G:G + n, G] - exact).max()) / decay)
        hs.append(h)
    order = math.log(errs[1] / errs[2]) / math.log(2)
    return [Row(name, "max velocity error / amplitude at 64^2, t = 2", errs[2], 0.0, "-", "below 2e-3",
                bool(errs[2] < 2e-3), "Taylor & Green (1937) exact solution", f"errors {errs[0]:.2e}, {errs[1]:.2e}, {errs[2]:.2e}"),
            _order_row(name, "observed order (32 -> 64)", order, 2.0, 0.25, "second-order scheme")]


@case("grains.poiseuille_walls")
def poiseuille_walls():
    """Body-force-driven channel between no-slip walls: the wall images are second order."""
    name = "grains.poiseuille_walls"
    errs = []
    for ny in (8, 16, 32):
        h = 1.0 / ny
        g = Grid((4, ny, 1), h, boundaries=((PERIODIC, PERIODIC), (WALL, WALL), (PERIODIC, PERIODIC)))
        s = FlowSolver(g, FluidProperties(1.0, 1.0), body_force=(1.0, 0, 0),
                       numerics=Numerics(dt_max=0.05, viscous="backward-euler", advection=False))
        for _ in range(200):
            s.step()
        y = (np.arange(ny) + 0.5) * h
        errs.append(float(np.abs(s.u[0][G, G:G + ny, G] - 0.5 * y * (1 - y)).max()) / 0.125)
    order = math.log(errs[1] / errs[2]) / math.log(2)
    return [_order_row(name, "observed order of the centreline profile (16 -> 32)", order, 2.0, 0.2,
                       "plane Poiseuille u = G y (H - y) / (2 mu)", f"relative errors {errs[0]:.2e}, {errs[1]:.2e}, {errs[2]:.2e}")]


def _zick_homsy(phi, cpd=16):
    _, sm = run_case(build_case("cubic-array", {"solid_fraction": phi, "cells_per_diameter": cpd}))
    return sm


@case("grains.zick_homsy_cubic")
def zick_homsy():
    """Stokes flow through a simple cubic array of fixed spheres at >= 16 cells per diameter."""
    name = "grains.zick_homsy_cubic"
    rows = []
    for phi, ref in dg.ZICK_HOMSY_SIMPLE_CUBIC.items():
        sm = _zick_homsy(phi)
        rows.append(relative_row(name, f"drag K = F / (6 pi mu a U), solid fraction {phi}", sm["zick_homsy_K"], ref, "-",
                                 0.03, "Zick & Homsy (1982), Table 2",
                                 f"{sm['steps']} steps to steady, drag balance {sm['drag_balance_relative_error']:.1e}; "
                                 f"error {sm['zick_homsy_K'] / ref - 1:+.2%}"))
    return rows


@case("grains.polyhedral_sphere")
def polyhedral_sphere():
    """The convex-polyhedron path (hull, fractions, ghost rows of the nearest face, exact
    multiplier) on a body with a published answer: geodesic polyhedra of the sphere with 320 and
    1280 faces, scaled to the sphere's volume, fixed in the simple cubic array at solid fraction
    0.125, 16 cells per diameter (the ``cubic-array`` case with the sphere replaced). K uses the
    equal-volume radius. About 3 s."""
    from ..grains.particles import Particles, geodesic_sphere, polyhedron_properties

    name = "grains.polyhedral_sphere"
    phi, ref = 0.125, dg.ZICK_HOMSY_SIMPLE_CUBIC[0.125]
    sphere = _zick_homsy(phi)["zick_homsy_K"]
    rows = []
    for level in (2, 3):
        case_ = build_case("cubic-array", {"solid_fraction": phi, "cells_per_diameter": 16})
        v = geodesic_sphere(level)
        v = v * case_.info["radius"] * (4 / 3 * math.pi / polyhedron_properties(v)["volume"]) ** (1 / 3)
        case_.particles = Particles.polyhedra(case_.particles.position, v, 2500.0, True)
        _, sm = run_case(case_)
        faces = int(case_.particles.n_planes[0])
        K = sm["zick_homsy_K"]
        note = (f"{K / sphere - 1:+.2%} from the sphere's {sphere:.4f} at the same resolution; {sm['steps']} steps, "
                f"drag balance {sm['drag_balance_relative_error']:.1e}")
        if level == 3:
            rows.append(relative_row(name, f"drag K of a {faces}-face polyhedral sphere, solid fraction {phi}, exact "
                                     "multiplier", K, ref, "-", 0.03, "Zick & Homsy (1982), Table 2",
                                     f"error {K / ref - 1:+.2%}; " + note))
        else:
            rows.append(comparison_row(name, f"drag K of a {faces}-face polyhedral sphere, solid fraction {phi}", K,
                                       ref, "-", "Zick & Homsy (1982), Table 2 (for the sphere)", note))
    return rows


@case("grains.irregular_bed", quick=False)
def irregular_bed():
    """Stokes permeability of a random bed of 24 irregular grains: each sphere of the issue-7
    packing at porosity 0.40 replaced by the convex hull of 60 random points on it (a looser
    bed, porosity about 0.51), exact multiplier, 12 and 16 cells per sphere diameter, against
    Carman's form with the grains' own specific surface S, k = eps^3 / (c S^2 (1 - eps)^2),
    c = 5. Reported, not judged: Carman's constant is an empirical value for packed beds, and
    no tolerance for non-spherical grains was found to cite. About 4 min."""
    name = "grains.irregular_bed"
    src = "Carman (1937): Kozeny constant c = 5 with the grains' specific surface"
    values = {}
    rows = []
    for cpd in (12, 16):
        _, sm = run_case(build_case("packed-bed", {"porosity": 0.40, "count": 24, "cells_per_diameter": cpd, "seed": 1,
                                                   "shape": "irregular", "vertices": 60}))
        values[cpd] = sm["kozeny_constant"]
        rows.append(Row(name, f"drag balance, {cpd} cells per diameter", sm["drag_balance_relative_error"], 0.0, "-",
                        "below 1e-6", bool(sm["drag_balance_relative_error"] < 1e-6 and sm["stopped_by"] == "steady"),
                        "particle drag = G x box volume at steady state",
                        f"{sm['steps']} steps; porosity {sm['porosity']:.4f}, S = {sm['specific_surface_per_m']:.1f} /m"))
        rows.append(comparison_row(name, f"Kozeny constant, {cpd} cells per diameter", values[cpd], 5.0, "-", src,
                                   f"permeability {sm['permeability_m2']:.4e} m^2"))
    extrap = values[16] + (values[16] - values[12]) / ((16 / 12) ** 2 - 1)
    rows.append(comparison_row(name, "Kozeny constant, extrapolated (order 2)", extrap, 5.0, "-", src,
                               "the same extrapolation as grains.ergun_pack"))
    return rows


@case("grains.convergence_cubic", quick=False)
def convergence_cubic():
    """Observed order of the drag of the simple cubic array (solid fraction 0.125) on 8, 16 and
    32 cells per diameter (the report: 1.86 at Re = 18, 1.8 at Re = 900, Figs. 52, 54)."""
    name = "grains.convergence_cubic"
    cpds = (8, 16, 32)
    Ks, hs = [], []
    for cpd in cpds:
        sm = _zick_homsy(0.125, cpd)
        Ks.append(sm["zick_homsy_K"])
        hs.append(1.0 / cpd)
    order, K0 = dg.observed_order(np.array(hs), np.array(Ks))
    return [_order_row(name, "observed order of K (8, 16, 32 cells per diameter)", order, 2.0, 1.0,
                       "second-order sharp interface (report: 1.86 and 1.8)", f"K = {Ks[0]:.4f}, {Ks[1]:.4f}, {Ks[2]:.4f}"),
            relative_row(name, "Richardson-extrapolated K, solid fraction 0.125", K0, 4.292, "-", 0.01,
                         "Zick & Homsy (1982), Table 2")]


GLOWINSKI_RE = 17.3


@functools.lru_cache(maxsize=None)
def _settling(cpd):
    """The falling disk's summary (read only): glowinski_disk, settling_refinement and
    settling_frame all need d/h = 16, run once per process."""
    _, sm = run_case(build_case("settling", {"cells_per_diameter": cpd}))
    return sm


@case("grains.glowinski_disk", known_miss="the falling disk settles at Re_p 14.5 against the published 17.3 "
      "(both the report's correction and the exact multiplier give about 14; see docs/grains.md)")
def glowinski_disk():
    """The report's 2D falling disk (Glowinski et al. 2001): d = 0.25 cm, 2 x 6 cm closed
    channel, rho_s / rho_f = 1.25, nu = 0.1 cm^2/s. The particle Reynolds number after 0.4 s is
    compared with the published maximum (about 17.3; Glowinski et al. 2001, Wan & Turek 2006)."""
    name = "grains.glowinski_disk"
    sm = _settling(16)
    re = sm["max_particle_reynolds"]
    rows = [relative_row(name, "particle Reynolds number, d/h = 16 (the report's correction, Eq. 48)", re, GLOWINSKI_RE,
                         "-", 0.03, "Glowinski et al. (2001); Wan & Turek (2006)",
                         f"error {re / GLOWINSKI_RE - 1:+.1%}; {sm['steps']} steps")]
    # a physical cross-check of the computed drag: the terminal drag coefficient against the
    # unbounded-cylinder drag curve (the channel walls at 8 diameters add blockage drag)
    d, nu, rho = 0.0025, 1e-5, 1000.0
    v = re * nu / d
    weight = 250.0 * 9.81 * math.pi * d * d / 4
    cd = weight / (0.5 * rho * v * v * d)
    cd_unbounded = 1 + 10 * re ** (-2 / 3)  # White (1991) fit to cylinder data, 1 < Re < 2e5
    rows.append(comparison_row(name, "terminal drag coefficient of the disk vs. the unbounded cylinder", cd, cd_unbounded,
                               "-", "White (1991), C_d = 1 + 10 Re^(-2/3)",
                               "the published Re = 17.3 implies C_d = 2.01, below the unbounded value 2.49"))
    return rows


@case("grains.settling_refinement", quick=False, known_miss="converges to Re_p about 14, not 17.3")
def glowinski_refinement():
    """Monotone convergence of the falling disk over d/h = 16, 32, 64."""
    name = "grains.settling_refinement"
    res = [_settling(c)["max_particle_reynolds"] for c in (16, 32, 64)]
    monotone = (res[0] - res[1]) * (res[1] - res[2]) > 0
    rows = [Row(name, "Re_p sequence monotone over d/h = 16, 32, 64", float(monotone), 1.0, "-", "monotone", bool(monotone),
                "Glowinski et al. (2001) procedure", f"Re_p = {res[0]:.3f}, {res[1]:.3f}, {res[2]:.3f}")]
    rows.append(relative_row(name, "particle Reynolds number, d/h = 64", res[2], GLOWINSKI_RE, "-", 0.03,
                             "Glowinski et al. (2001); Wan & Turek (2006)"))
    return rows


@case("grains.settling_frame", quick=False)
def settling_frame():
    """The falling disk of ``grains.glowinski_disk`` held fixed in its own frame (side walls and
    inflow moving at -U, outflow below): the steady drag at the published terminal Re = 17.3 and
    at our free-fall Re, against the disk's buoyant weight. A disk falling steadily at Re has
    drag = weight; the rows show which Re the fluid solver balances, without the free-body
    coupling, so they separate the two candidate causes of the disk miss."""
    name = "grains.settling_frame"
    src = "steady fall: drag = buoyant weight (rho_s - rho_f) g pi d^2 / 4"
    free_re = _settling(16)["max_particle_reynolds"]
    rows = []
    for re, what in ((GLOWINSKI_RE, "the published Re = 17.3"), (free_re, f"our free-fall Re = {free_re:.2f}")):
        _, sm = run_case(build_case("settling-frame", {"cells_per_diameter": 16, "reynolds": re}))
        rows.append(comparison_row(name, f"drag / buoyant weight of the disk held at {what}, d/h = 16",
                                   sm["drag_over_buoyant_weight"], 1.0, "-", src,
                                   f"C_d = {sm['drag_coefficient']:.3f}; mean over the last "
                                   f"{sm['averaging_window_s']:.2f} s ({sm['averaged_records']} steps); previous window "
                                   f"C_d = {sm.get('drag_coefficient_previous_window', float('nan')):.3f}"))
    return rows


JEFFERY_SRC = "Jeffery (1922), 2D ellipse: half turn pi (r + 1/r) / G in creeping shear flow"


def _shear(params):
    _, sm = run_case(build_case("shear-rotation", params))
    return sm


def _half_turn_rows(name, label, sm, rtol=0.03):
    rot = sm["rotation"]
    t_half, ref = rot["half_turn_time"], rot["jeffery_half_turn_time"]
    computed = t_half if t_half is not None else float("nan")
    return relative_row(name, f"ellipse r = 2 half-turn time, {label}", computed, ref, "1/G", rtol, JEFFERY_SRC,
                        f"error {computed / ref - 1:+.2%}; {sm['steps']} steps, Re = G (d/2)^2 / nu = "
                        f"{sm['particle_reynolds_shear']:g}, walls at 4 d either side")


@case("grains.jeffery_ellipse")
def jeffery_ellipse():
    """A free, neutrally buoyant ellipse (axis ratio 2) at the centre of plane Couette flow, 2D,
    the report's correction (Eq. 48), Crank-Nicolson viscosity, d/h = 16 (d the equal-area
    diameter; 5.7 cells across the minor axis), Re = 0.1: the
    time to turn by pi against Jeffery's orbit, and the rotation rate averaged over 8 orientation
    bins against Jeffery's rate averaged the same way (comparison)."""
    name = "grains.jeffery_ellipse"
    sm = _shear({"shape": "ellipse", "cells_per_diameter": 16, "turns": 0.55})
    rows = [_half_turn_rows(name, "d/h = 16, cfl 0.5", sm)]
    rot = sm["rotation"]
    rows.append(comparison_row(name, "largest binned rotation-rate error against Jeffery, d/h = 16, cfl 0.5",
                               1.0 + rot["jeffery_bin_error"], 1.0, "-", JEFFERY_SRC,
                               "bins of pi/8; rates / (G/2): " + ", ".join(f"{v:.3f}" for v in rot["bin_rates_over_half_rate"])
                               + " against " + ", ".join(f"{v:.3f}" for v in rot["jeffery_bin_rates_over_half_rate"])))
    return rows


@case("grains.jeffery_time_step", quick=False)
def jeffery_time_step():
    """The ellipse of ``grains.jeffery_ellipse`` at smaller steps and at d/h = 32: the report's
    correction makes the orbit depend on the time step, through the viscous length sqrt(nu dt)
    per step relative to d (comparison row at Re = 0.01, where nu is 10 times larger). About 2.5 min."""
    name = "grains.jeffery_time_step"
    rows = []
    for cfl in (0.25, 0.125):
        sm = _shear({"shape": "ellipse", "cells_per_diameter": 16, "turns": 0.55, "cfl": cfl})
        rows.append(_half_turn_rows(name, f"d/h = 16, cfl {cfl}", sm))
    sm = _shear({"shape": "ellipse", "cells_per_diameter": 32, "turns": 0.55})
    rows.append(_half_turn_rows(name, "d/h = 32, cfl 0.5", sm))
    sm = _shear({"shape": "ellipse", "cells_per_diameter": 16, "turns": 0.55, "reynolds": 0.01})
    rot = sm["rotation"]
    t_half = rot["half_turn_time"] if rot["half_turn_time"] is not None else float("nan")
    rows.append(comparison_row(name, "ellipse half-turn time at Re = 0.01 (nu x 10), d/h = 16, cfl 0.5", t_half,
                               rot["jeffery_half_turn_time"], "1/G", JEFFERY_SRC,
                               "sqrt(nu dt) = 0.44 d per step against 0.14 d at Re = 0.1: the report's correction "
                               "relaxes the rigid motion over that length"))
    return rows


@case("grains.jeffery_exact", quick=False)
def jeffery_exact():
    """The ellipse of ``grains.jeffery_ellipse`` with the exact multiplier (ghost points on the
    ellipse, GMRES-solved with the free body's velocity and spin): the half turn at Re = 0.01
    (creeping flow; at Re = 0.1 inertia lengthens it by about 1.6 % at d/h = 8) for d/h = 8 and
    16, the step independence at d/h = 8 (cfl 0.5 against 0.25, Re = 0.1), and the extrapolation
    to d/h -> infinity with first-order convergence (comparison). About 8 min."""
    name = "grains.jeffery_exact"
    base = {"shape": "ellipse", "turns": 0.55, "constraint": "exact"}
    runs = {cpd: _shear(dict(base, cells_per_diameter=cpd, reynolds=0.01)) for cpd in (8, 16)}
    t8, t16 = (runs[c]["rotation"]["half_turn_time"] for c in (8, 16))
    ref = runs[16]["rotation"]["jeffery_half_turn_time"]
    # d/h = 8 (2.8 cells across the semi-minor axis) is the coarse level of the refinement pair,
    # reported, not judged; d/h = 16 is judged
    rows = [comparison_row(name, "ellipse r = 2 half-turn time, d/h = 8 (coarse level), exact multiplier", t8, ref, "1/G",
                           JEFFERY_SRC, f"{runs[8]['steps']} steps, Re = 0.01"),
            _half_turn_rows(name, "d/h = 16, exact multiplier", runs[16])]
    rows.append(comparison_row(name, "ellipse half-turn time extrapolated to d/h -> infinity (first order)", 2 * t16 - t8,
                               ref, "1/G", JEFFERY_SRC, f"from {t8:.4f} (d/h = 8) and {t16:.4f} (d/h = 16)"))
    a = _shear(dict(base, cells_per_diameter=8))
    b = _shear(dict(base, cells_per_diameter=8, cfl=0.25))
    ta, tb = a["rotation"]["half_turn_time"], b["rotation"]["half_turn_time"]
    change = abs(ta / tb - 1.0)
    rows.append(Row(name, "half-turn time change from cfl 0.5 to 0.25, d/h = 8, Re = 0.1 (exact multiplier)", change,
                    0.0, "-", "below 0.005", bool(change < 0.005), "the exact constraint does not depend on the step",
                    f"{ta:.4f} and {tb:.4f}; the report's correction moves by 2.7 % between the same steps at d/h = 16"))
    return rows


@case("grains.symmetric_rotation", quick=False)
def symmetric_rotation():
    """A free square and a free equilateral triangle (neutrally buoyant, 2D) in plane Couette
    flow at Re = 0.1, d/h = 16 (equal-area diameter), the report's correction: a body with
    three-fold or higher rotational symmetry turns at the fluid's rate G/2 at every orientation
    in creeping flow (Bretherton 1962: the strain cannot couple to its rotation). Mean rate over
    half a turn, and the spread of the rate over 8 orientation bins of one symmetry period; the
    disk as the control."""
    name = "grains.symmetric_rotation"
    src = "Bretherton (1962): rotation at the fluid's rate G/2 for n-fold symmetry, n >= 3"
    rows = []
    for shape in ("square", "triangle", "disk"):
        sm = _shear({"shape": shape, "cells_per_diameter": 16, "turns": 0.5})
        rot = sm["rotation"]
        rows.append(relative_row(name, f"{shape}: mean rotation rate / (G/2)", rot["mean_rate_over_half_rate"], 1.0,
                                 "-", 0.02, src, f"{sm['steps']} steps, turned {rot['turned_rad']:.3f} rad"))
        if shape != "disk":
            rows.append(Row(name, f"{shape}: spread of the rate over orientation, (max - min) / mean", rot["rate_spread"],
                            0.0, "-", "below 0.02", bool(rot["rate_spread"] < 0.02), src,
                            "bins / (G/2): " + ", ".join(f"{v:.3f}" for v in rot["bin_rates_over_half_rate"])))
    return rows


@case("grains.cube_rotation", quick=False)
def cube_rotation():
    """A free, neutrally buoyant cube (a convex polyhedron, 3D) at the centre of plane Couette
    flow, Re = G (d/2)^2 / nu = 0.1, d/h = 8 (equal-volume diameter), walls 3 d either side, the
    box periodic over 6 d in x and z, the report's correction: a body with cubic symmetry turns at
    the fluid's rate G/2 at every orientation in creeping flow (Bretherton 1962), as a sphere
    does. Mean rate over half a turn, the spread over 8 orientation bins of a quarter turn, and
    the sphere in the same box as the control; then the cube with the exact multiplier (about
    7.5 min of the case's 8)."""
    name = "grains.cube_rotation"
    src = "Bretherton (1962): rotation at the fluid's rate G/2 for cubic symmetry"
    rows, rates = [], {}
    for shape in ("cube", "sphere"):
        sm = _shear({"shape": shape, "cells_per_diameter": 8, "turns": 0.5})
        rot = sm["rotation"]
        rates[shape] = rot["mean_rate_over_half_rate"]
        rows.append(relative_row(name, f"{shape}: mean rotation rate / (G/2), 3D, d/h = 8", rates[shape], 1.0, "-",
                                 0.02, src, f"{sm['steps']} steps on {sm['grid'].split(' cells')[0]} cells, turned "
                                 f"{rot['turned_rad']:.3f} rad"))
        if shape == "cube":
            rows.append(Row(name, "cube: spread of the rate over orientation, (max - min) / mean", rot["rate_spread"],
                            0.0, "-", "below 0.02", bool(rot["rate_spread"] < 0.02), src,
                            "bins / (G/2): " + ", ".join(f"{v:.4f}" for v in rot["bin_rates_over_half_rate"])))
    rows.append(comparison_row(name, "cube rate / sphere rate in the same box", rates["cube"] / rates["sphere"], 1.0,
                               "-", src, "the walls and the periodic images act on both"))
    sm = _shear({"shape": "cube", "cells_per_diameter": 8, "turns": 0.5, "constraint": "exact"})
    rot = sm["rotation"]
    rows.append(relative_row(name, "cube, exact multiplier: mean rotation rate / (G/2), d/h = 8",
                             rot["mean_rate_over_half_rate"], 1.0, "-", 0.02, src,
                             f"{sm['steps']} steps; spread over orientation {rot['rate_spread']:.2%}; bins / (G/2): "
                             + ", ".join(f"{v:.4f}" for v in rot["bin_rates_over_half_rate"])))
    return rows


@case("grains.jeffery_spheroid", quick=False)
def jeffery_spheroid():
    """Jeffery's (1922) orbit in 3D: a free, neutrally buoyant prolate spheroid of axis ratio 2 (the
    1280-face geodesic polyhedron scaled; equal-volume diameter d) with its axis in the
    flow-gradient plane at the centre of plane Couette flow, Re = 0.1, walls 3 d either side, the
    box periodic over 6 d: the time to turn by pi against Jeffery's pi (r + 1/r) / G. The first
    test of a polyhedron's anisotropic inertia tensor in flow. The report's correction at
    d/h = 8 and 12 (about 3 min, reported) and the exact multiplier at d/h = 8 (about 10 min,
    judged at 3 %)."""
    name = "grains.jeffery_spheroid"
    rows = []
    for cpd, constraint in ((8, "blend"), (12, "blend"), (8, "exact")):
        sm = _shear({"shape": "spheroid", "aspect_ratio": 2.0, "cells_per_diameter": cpd, "turns": 0.55,
                     "constraint": constraint})
        rot = sm["rotation"]
        label = "the report's correction" if constraint == "blend" else "exact multiplier"
        quantity = f"prolate spheroid r = 2 half-turn time, d/h = {cpd}, {label}"
        src = "Jeffery (1922): half turn pi (r + 1/r) / G for a spheroid in creeping shear flow"
        note = (f"{sm['steps']} steps; binned rates / (G/2): "
                + ", ".join(f"{v:.3f}" for v in rot["bin_rates_over_half_rate"])
                + " against " + ", ".join(f"{v:.3f}" for v in rot["jeffery_bin_rates_over_half_rate"]))
        if constraint == "exact":
            # judged with the 2D ellipse's 3 % (grains.jeffery_exact); the report's correction's orbit
            # depends on the time step (grains.jeffery_time_step), so its rows are reported only
            rows.append(relative_row(name, quantity, rot["half_turn_time"], rot["jeffery_half_turn_time"], "1/G", 0.03,
                                     src, f"error {rot['half_turn_time'] / rot['jeffery_half_turn_time'] - 1:+.2%}; "
                                     + note))
        else:
            rows.append(comparison_row(name, quantity, rot["half_turn_time"], rot["jeffery_half_turn_time"], "1/G", src,
                                       note))
    return rows


# Schäfer & Turek (1996), benchmark 2D-1: participants' band for the drag coefficient 5.57-5.59,
# lift 0.0104-0.0110; the reference values of the refined computations (John 2004)
SCHAFER_TUREK_CD = 5.57953523384
SCHAFER_TUREK_CL = 0.010618937712


@case("grains.schafer_turek_cylinder", quick=False)
def schafer_turek_cylinder():
    """Fixed cylinder in a channel with a parabolic inflow (Schäfer & Turek 1996, 2D-1, Re = 20),
    Crank-Nicolson viscosity: the drag coefficient with the report's correction (Eq. 48) and with
    the exact multiplier at D/h = 20 and 40, the exact multiplier's observed order, and the lift
    (comparison only). About 10 min, 8 of them the exact multiplier at D/h = 40."""
    name = "grains.schafer_turek_cylinder"
    src = "Schäfer & Turek (1996) benchmark 2D-1 (band 5.57-5.59); John (2004) reference 5.5795"
    runs = {}
    for key, params in ((("blend", 20), {"cells_per_diameter": 20, "end_time_s": 4.0}),
                        (("blend", 40), {"cells_per_diameter": 40, "end_time_s": 3.0}),
                        (("exact", 20), {"cells_per_diameter": 20, "end_time_s": 3.0, "constraint": "exact"}),
                        (("exact", 40), {"cells_per_diameter": 40, "end_time_s": 3.0, "constraint": "exact"})):
        _, runs[key] = run_case(build_case("cylinder-channel", params))
    label = {"blend": "the report's correction", "exact": "exact multiplier"}
    rows = []
    for (constraint, cpd), sm in runs.items():
        note = (f"mean over the last {sm['averaging_window_s']:.2f} s ({sm['averaged_records']} steps; standard "
                f"deviation of the per-step C_d {sm['drag_coefficient_std']:.3f}); the window before: "
                f"{sm['drag_coefficient_previous_window']:.4f}")
        quantity = f"drag coefficient, D/h = {cpd}, {label[constraint]}"
        if (constraint, cpd) == ("blend", 20):
            rows.append(comparison_row(name, quantity, sm["drag_coefficient"], SCHAFER_TUREK_CD, "-", src, note))
        else:
            rows.append(relative_row(name, quantity, sm["drag_coefficient"], SCHAFER_TUREK_CD, "-", 0.03, src,
                                     f"error {sm['drag_coefficient'] / SCHAFER_TUREK_CD - 1:+.2%}; " + note))
    e20 = abs(runs[("exact", 20)]["drag_coefficient"] - SCHAFER_TUREK_CD)
    e40 = abs(runs[("exact", 40)]["drag_coefficient"] - SCHAFER_TUREK_CD)
    order = math.log(e20 / e40) / math.log(2.0) if e40 > 0 else float("inf")
    rows.append(comparison_row(name, "observed order of the exact multiplier's drag error (D/h = 20 -> 40, against "
                               "the reference)", order, 2.0, "-", "second-order ghost-point interface",
                               f"errors {e20:.4f}, {e40:.4f}; the correction's: "
                               f"{abs(runs[('blend', 20)]['drag_coefficient'] - SCHAFER_TUREK_CD):.4f}, "
                               f"{abs(runs[('blend', 40)]['drag_coefficient'] - SCHAFER_TUREK_CD):.4f}"))
    for key in (("blend", 40), ("exact", 40)):
        rows.append(comparison_row(name, f"lift coefficient, D/h = {key[1]}, {label[key[0]]}",
                                   runs[key]["lift_coefficient"], SCHAFER_TUREK_CL, "-",
                                   "Schäfer & Turek (1996) band 0.0104-0.0110; John (2004) 0.010619"))
    return rows


def _sphere_in_tube(diameter_ratio, cells_per_diameter, length_over_tube, fluid, numerics, density, fixed,
                    velocity=None, gravity=(0.0, 0.0, 0.0)):
    """A sphere of d = 1 mm on the axis of a tube of D = d / diameter_ratio: box periodic along the
    tube over ``length_over_tube`` tube diameters, the tube wall a fixed ghost-point surface, and
    the mean pressure gradient an unknown that makes the net flow through the tube zero. Returns
    (solver, d)."""
    from ..grains.particles import Particles

    d = 1.0e-3
    h = d / cells_per_diameter
    D = d / diameter_ratio
    n = int(math.ceil(D / h)) + 6
    nz = int(math.ceil(length_over_tube * D / h))
    grid = Grid((n, n, nz), h)
    cx = cy = n * h / 2
    kw = {} if velocity is None else {"velocity": [velocity]}
    part = Particles([[cx, cy, nz * h / 2]], d / 2, density, fixed, **kw)
    xc = (np.arange(n) + 0.5) * h
    X, Y = np.meshgrid(xc, xc, indexing="ij")
    inside = ((X - cx) ** 2 + (Y - cy) ** 2 < (D / 2) ** 2)[:, :, None] * np.ones((1, 1, nz))
    s = FlowSolver(grid, fluid, part, gravity=gravity, numerics=numerics, tubes=[(2, cx, cy, D / 2)],
                   flow_rate=(2, 0.0, inside))
    return s, d


def haberman_sayre_run(diameter_ratio: float, cells_per_diameter: int = 8, length_over_tube: float = 1.5):
    """A sphere moving along the axis of a tube filled with fluid at rest, creeping flow, in the
    sphere's instantaneous configuration: the tube wall is a fixed ghost-point surface, the
    sphere a fixed particle with a prescribed velocity U, the box periodic along the tube over
    1.5 tube diameters (Stokes disturbances in a tube decay like exp(-4.5 z / R)), and the mean
    pressure gradient an unknown that makes the net flow through the tube zero (fluid at rest
    far away). Returns (K = F / (3 pi mu d U), solver)."""
    U, mu = 1e-4, 1e-3
    h = 1.0e-3 / cells_per_diameter
    s, d = _sphere_in_tube(diameter_ratio, cells_per_diameter, length_over_tube, FluidProperties(1000.0, mu),
                           Numerics(advection=False, viscous="backward-euler", constraint="exact",
                                    dt_max=1e4 * h * h * 1000.0 / mu, constraint_tolerance=1e-6),
                           1000.0, True, velocity=[0.0, 0.0, U])
    K_prev = None
    for _ in range(12):
        s.step()
        K = -s.particles.force_hydro[0, 2] / (3 * math.pi * mu * d * U)
        if K_prev is not None and abs(K - K_prev) < 1e-6 * abs(K):
            break
        K_prev = K
    return K, s


@case("grains.haberman_sayre_wall", quick=False)
def haberman_sayre():
    """Creeping-flow drag of a sphere on the axis of a tube, d/D = 0.1 and 0.2 (the issue's range),
    8 cells per diameter (d/D = 0.1: 86 x 86 x 120 cells, about a minute)."""
    name = "grains.haberman_sayre_wall"
    rows = []
    for lam in (0.1, 0.2):
        K, s = haberman_sayre_run(lam)
        ref = dg.haberman_sayre_wall_factor(lam)
        rows.append(relative_row(name, f"wall factor K = F / (3 pi mu d U), d/D = {lam}", K, ref, "-", 0.02,
                                 "Haberman & Sayre (1958)",
                                 f"error {K / ref - 1:+.2%}; {s.grid.shape[0]}x{s.grid.shape[1]}x{s.grid.shape[2]} "
                                 f"cells, {s.step_count} steps"))
    return rows


def settling_in_tube_run(diameter_ratio: float = 0.2, cells_per_diameter: int = 8, steps: int = 20,
                         reynolds_unbounded: float = 0.2) -> dict:
    """A free sphere (rho_s/rho_f = 2.5) settling from rest on the axis of a tube, creeping flow:
    the set-up of :func:`haberman_sayre_run` with the sphere free under gravity and buoyancy. The
    viscosity makes the unbounded Stokes terminal velocity (Eq. 59) give Re = ``reynolds_unbounded``;
    in the tube the expected terminal velocity is U_Stokes / K(d/D), K from Haberman & Sayre.
    Returns the ratio U_t K / U_Stokes averaged over the second half of the steps (the sphere
    relaxes in about rho_s d^2/(18 mu), under one step), its spread, and the terminal Re."""
    rho_f, rho_s, g = 1000.0, 2500.0, 9.81
    d = 1.0e-3
    mu = math.sqrt(rho_f * (rho_s - rho_f) * g * d**3 / (18 * reynolds_unbounded))
    u_stokes = (rho_s - rho_f) * g * d * d / (18 * mu)
    K = dg.haberman_sayre_wall_factor(diameter_ratio)
    s, d = _sphere_in_tube(diameter_ratio, cells_per_diameter, 1.5, FluidProperties(rho_f, mu),
                           Numerics(advection=False, viscous="backward-euler", constraint="exact",
                                    constraint_tolerance=1e-6),
                           rho_s, False, gravity=(0.0, 0.0, -g))
    ratios = []
    for _ in range(steps):
        s.step()
        ratios.append(-s.particles.velocity[0, 2] * K / u_stokes)
    tail = np.array(ratios[steps // 2:])
    return {"ratio": float(tail.mean()), "spread": float(tail.max() - tail.min()), "wall_factor": K,
            "reynolds_terminal": float(tail.mean() * u_stokes / K * d * rho_f / mu), "steps": steps,
            "cells": s.grid.shape, "solver": s}


# Reynolds number -> run time in d/U: the wake of the fixed sphere is steady to 0.1 % per 2 d/U by then
SPHERE_STREAM_TIMES = {1.0: 6.0, 10.0: 10.0, 50.0: 14.0, 100.0: 16.0}
SPHERE_STREAM_WIDTHS = (6.0, 9.0, 12.0)
CLIFT_SOURCE = "Clift, Grace & Weber (1978) standard drag curve (Table 5.2)"


def sphere_stream_run(reynolds: float, width: float = 6.0, constraint: str = "exact", cells_per_diameter: int = 8):
    """The ``sphere-stream`` case (a fixed sphere in a box ``width`` d square and 2 ``width`` long,
    the sphere 2/3 ``width`` behind the inflow, side walls moving with the stream): its summary.
    d/U = 0.1 s."""
    t = SPHERE_STREAM_TIMES.get(float(reynolds), 16.0)
    _, sm = run_case(build_case("sphere-stream", {"reynolds": reynolds, "cells_per_diameter": cells_per_diameter,
                                                  "width": width, "length": 2.0 * width, "end_time_s": 0.1 * t,
                                                  "window_s": 0.2, "constraint": constraint}))
    return sm


def clift_fixed_sphere_rows(reynolds: float) -> list[Row]:
    """Drag coefficient of a fixed sphere at ``reynolds`` with the exact multiplier (d/h = 8, box 6 d),
    corrected to an unbounded stream by the confinement factor C(inf)/C(6 d) that the report's
    correction gives over boxes of 6, 9 and 12 d (``diagnostics.domain_extrapolation``: every box
    length scales with the width). The correction is the cheaper constraint's (15 times cheaper
    per step here); the confinement is a far-field effect of the body's blockage, which both
    constraints share, while their near-field errors differ (the report's correction is 9-26 %
    off at Re = 10-100). Re = 1 is reported only: its confinement decays over the Oseen length
    nu/U = d and was not converged in boxes up to 12 d."""
    name = "grains.clift_drag"
    ref = dg.clift_cd(reynolds)
    exact = sphere_stream_run(reynolds)
    raw = exact["drag_coefficient"]
    steady = (f"window mean {raw:.4f}, the window before {exact['drag_coefficient_previous_window']:.4f}; "
              f"{exact['grid'].split(' cells')[0]} cells, {exact['steps']} steps")
    if reynolds < 5.0:
        return [comparison_row(name, f"fixed sphere, Re = {reynolds:g}: C_D, exact multiplier, d/h = 8, box 6 d "
                               "(not corrected for the box)", raw, ref, "-", CLIFT_SOURCE,
                               "mostly the box: at Re = 1 the disturbance decays over the Oseen length nu/U = d, "
                               f"and the box is not corrected (docs/grains.md); {steady}")]
    blend = [sphere_stream_run(reynolds, w, "blend")["drag_coefficient"] for w in SPHERE_STREAM_WIDTHS]
    fit = dg.domain_extrapolation(SPHERE_STREAM_WIDTHS, blend)
    corrected = raw * fit["factor_at_first"]
    return [
        relative_row(name, f"fixed sphere, Re = {reynolds:g}: C_D, exact multiplier, d/h = 8, corrected to an "
                     "unbounded stream", corrected, ref, "-", 0.03, CLIFT_SOURCE,
                     f"error {corrected / ref - 1:+.2%}; in the 6 d box {raw:.4f} ({raw / ref - 1:+.2%}), times the "
                     f"confinement factor {fit['factor_at_first']:.4f}; {steady}"),
        comparison_row(name, f"fixed sphere, Re = {reynolds:g}: confinement C(W) = C_inf + a W^-p, order p from the "
                       "report's correction in boxes of 6, 9, 12 d", fit["order"], 1.0, "-",
                       "creeping flow's leading order 1/W (a wall factor linear in d/D)",
                       "C_D " + ", ".join(f"{v:.4f}" for v in blend) + f"; C_inf {fit['limit']:.4f}"),
    ]


@case("grains.clift_drag", quick=False,
      known_miss="the fixed sphere at Re = 50 and 100 is 4.9 % and 5.9 % under Clift-Grace-Weber at 8 cells per "
                 "diameter (the boundary layer, about d / sqrt(Re), is one cell thick); Re = 10 is within 1.4 %")
def clift_drag():
    """The issue's row: Stokes terminal velocity (Eq. 59) of a settling sphere with the tube's
    wall effect taken out by Haberman & Sayre's factor, and the drag of a fixed sphere at
    Re = 1, 10, 50, 100 against Clift, Grace & Weber (:func:`clift_fixed_sphere_rows`). About
    25 min, most of it the exact multiplier at Re = 50 and 100."""
    name = "grains.clift_drag"
    r = settling_in_tube_run(0.2)
    shape = "x".join(str(v) for v in r["cells"])
    rows = [relative_row(name, f"settling sphere in a tube, d/D = 0.2: U_t K / U_Stokes (Re_t = {r['reynolds_terminal']:.3g})",
                         r["ratio"], 1.0, "-", 0.03, "Stokes (Eq. 59) with Haberman & Sayre's (1958) wall factor "
                         f"K = {r['wall_factor']:.4f}",
                         f"mean of steps {r['steps'] // 2 + 1}-{r['steps']}, spread {r['spread']:.2%} as the sphere "
                         f"crosses the grid; {shape} cells")]
    for re in SPHERE_STREAM_TIMES:
        rows += clift_fixed_sphere_rows(re)
    return rows


SETTLING_3D_WIDTHS_M = (0.02, 0.03, 0.04)  # the report's 2 cm box (8 d), then 12 d and 16 d


def settling_3d_run(width_m: float, constraint: str, end_time_s: float = 0.45, cells_per_diameter: int = 8) -> dict:
    """The report's Fig. 62 sphere at its "Re = 11" (the 3D ``settling`` case: d = 2.5 mm,
    rho_s / rho_f = 1.25, nu = 1e-5 m^2/s, released at rest 4 cm above the floor of a closed box
    ``width_m`` square and 6 cm tall). Returns the run's summary: the terminal particle Reynolds
    number is the speed at ``end_time_s``, when the sphere is still 6-8 d above the floor, and
    ``speed_change_last_tenth`` says how terminal it is."""
    _, sm = run_case(build_case("settling", {"dimension": 3, "width_m": width_m, "cells_per_diameter": cells_per_diameter,
                                              "constraint": constraint, "end_time_s": end_time_s}))
    return sm


@case("grains.settling_schiller_naumann", quick=False)
def settling_schiller_naumann():
    """The issue's settling sphere at Re of about 11 (the report's Fig. 62 case) against
    Schiller-Naumann (Eqs. 21-22). The report's box is 8 d wide, and its walls slow the sphere.
    The wall effect is measured, not taken from a correlation: the report's correction (about
    30 times cheaper a step here) is run in boxes 8, 12 and 16 d wide, U(W) = U_inf + a W^-p is
    fitted through the three (``diagnostics.domain_extrapolation``), and the exact multiplier's
    terminal speed in the 8 d box is scaled by that fit's U_inf / U(8 d), as ``grains.clift_drag``
    does for the fixed sphere. About 30 min, most of it the exact multiplier's 225 steps."""
    from scipy.optimize import brentq

    from ..erosion.thresholds import settling_velocity

    name = "grains.settling_schiller_naumann"
    d, nu, rho_f, ratio = 0.0025, 1e-5, 1000.0, 1.25
    u_sn = settling_velocity(d, ratio * rho_f, rho_f, nu * rho_f, 9.81)
    re_sn = u_sn * d / nu
    # Clift, Grace & Weber's standard curve at the same weight: C_D(Re) Re^2 = 4/3 Archimedes
    archimedes = (ratio - 1.0) * 9.81 * d**3 / nu**2
    re_clift = brentq(lambda re: dg.clift_cd(re) * re * re - 4.0 / 3.0 * archimedes, 1.0, 100.0, xtol=1e-14, rtol=1e-12)
    exact = settling_3d_run(SETTLING_3D_WIDTHS_M[0], "exact")
    blend = [settling_3d_run(w, "blend") for w in SETTLING_3D_WIDTHS_M]
    widths_d = [w / d for w in SETTLING_3D_WIDTHS_M]
    fit = dg.domain_extrapolation(widths_d, [b["final_particle_reynolds"] for b in blend])
    factor = fit["factor_at_first"]
    re_exact = exact["final_particle_reynolds"]
    corrected = re_exact * factor
    src = "Schiller & Naumann (1933), Eqs. 21-22: C_D = 24/Re (1 + 0.15 Re^0.687), unbounded fluid"
    runs = (f"exact multiplier {exact['grid'].split(' cells')[0]} cells, {exact['steps']} steps, speed change over "
            f"the last tenth of the run {exact['speed_change_last_tenth']:+.2%}")
    rows = [
        relative_row(name, "terminal Re of the free sphere (Fig. 62, Re of about 11), exact multiplier, d/h = 8, "
                     "corrected to an unbounded fluid", corrected, re_sn, "-", 0.03, src,
                     f"error {corrected / re_sn - 1:+.2%}; in the report's 8 d box Re = {re_exact:.4f}, times the "
                     f"confinement factor {factor:.4f}; {runs}"),
        comparison_row(name, "the same, against the standard drag curve", corrected, re_clift, "-", CLIFT_SOURCE,
                       f"Schiller-Naumann gives Re = {re_sn:.4f}"),
        comparison_row(name, "terminal Re in the report's 8 d box, exact multiplier (not corrected)", re_exact, re_sn,
                       "-", src, "the box's walls slow the sphere"),
        comparison_row(name, "confinement U(W) = U_inf + a W^-p, order p from the report's correction in boxes of "
                       "8, 12, 16 d", fit["order"], 1.0, "-", "creeping flow's leading order 1/W (a wall factor "
                       "linear in d/D)",
                       "Re = " + ", ".join(f"{b['final_particle_reynolds']:.4f}" for b in blend)
                       + f"; Re_inf {fit['limit']:.4f}; speed changes over the last tenth of the run "
                       + ", ".join(f"{b['speed_change_last_tenth']:+.2%}" for b in blend)),
        comparison_row(name, "terminal Re in the report's 8 d box, the report's correction against the exact multiplier",
                       blend[0]["final_particle_reynolds"], re_exact, "-", "the exact multiplier, same grid and box",
                       "the correction's slip at the surface lowers the drag"),
    ]
    return rows


def _hagen_poiseuille(radius_cells: int):
    h = 1.0 / radius_cells
    R, mu, U = 1.0, 1.0, 1.0
    n, nz = 2 * radius_cells + 6, 4
    grid = Grid((n, n, nz), h)
    c = n * h / 2
    xc = (np.arange(n) + 0.5) * h
    X, Y = np.meshgrid(xc, xc, indexing="ij")
    inside = ((X - c) ** 2 + (Y - c) ** 2 < R * R)[:, :, None] * np.ones((1, 1, nz))
    s = FlowSolver(grid, FluidProperties(1.0, mu),
                   numerics=Numerics(advection=False, viscous="backward-euler", constraint="exact", dt_max=1e4 * h * h),
                   tubes=[(2, c, c, R)], flow_rate=(2, U, inside))
    for _ in range(6):
        s.step()
    i0 = n // 2
    k = G + 1
    uc = 0.25 * (s.u[2][G + i0 - 1, G + i0 - 1, k] + s.u[2][G + i0, G + i0 - 1, k]
                 + s.u[2][G + i0 - 1, G + i0, k] + s.u[2][G + i0, G + i0, k])
    r2 = 2 * (xc[i0] - c) ** 2  # the four faces around the axis sit at this radius
    return uc / (s.driving_gradient * (R * R - r2) / (4 * mu)) - 1.0


@case("grains.hagen_poiseuille")
def hagen_poiseuille():
    """Flow through a tube wall immersed in a periodic box, driven by a prescribed mean velocity
    (the pressure gradient is an unknown of the constraint solve): the centreline velocity
    against G R^2 / (4 mu) tests the curved ghost-point wall and the flow-rate unknown."""
    name = "grains.hagen_poiseuille"
    e6, e12 = abs(_hagen_poiseuille(6)), abs(_hagen_poiseuille(12))
    order = math.log(e6 / e12) / math.log(2)
    return [Row(name, "centreline velocity / (G R^2 / 4 mu) - 1, R = 12 h", e12, 0.0, "-", "below 5e-3", bool(e12 < 5e-3),
                "Hagen-Poiseuille", f"R = 6 h: {e6:.2e}"),
            _order_row(name, "observed order (R = 6 h -> 12 h)", order, 2.0, 0.3, "second-order ghost points")]


def dkt_run(offset_m: float, end_time: float = 6.0, cells_per_diameter: int = 12, mirror_exact: int = 1) -> dict:
    _, sm = run_case(build_case("dkt", {"offset_m": offset_m, "end_time_s": end_time,
                                        "cells_per_diameter": cells_per_diameter, "mirror_exact": mirror_exact}))
    return sm


@case("grains.dkt", quick=False)
def dkt():
    """Drafting, kissing and tumbling of two disks (Glowinski et al. 2001) with DEM contacts
    sub-stepped inside the fluid step: the trailing disk catches up and touches the leading one,
    and their order swaps before t = 6 s; released exactly in line, the pair stays on the axis.
    The case runs with ``Numerics.mirror_exact`` (bitwise mirror symmetry); the in-line release
    with the plain arithmetic is a comparison row: round-off (a sideways velocity of 1e-21 m/s
    after one step) seeds the tumbling instability there."""
    name = "grains.dkt"
    src = "Glowinski, Pan, Hesla, Joseph & Periaux (2001) J. Comput. Phys. 169; Fortes, Joseph & Lundgren (1987)"
    off = dkt_run(1e-5)
    rows = [Row(name, "smallest gap between the disks / d (kissing)", off["dkt_min_gap_over_d"], 0.0, "-",
                "below 0.02", bool(off["dkt_min_gap_over_d"] < 0.02), src,
                f"at t = {off['dkt_kiss_time_s']:.2f} s; DEM {off['dem']['substeps_total']} sub-steps, "
                f"worst overlap {off['dem']['worst_overlap_over_radius']:.1e} r"),
            Row(name, "time the trailing disk passes the leading one (tumbling)",
                off["dkt_swap_time_s"] if off["dkt_swap_time_s"] is not None else float("nan"), 6.0, "s",
                "before 6 s and after kissing",
                bool(off["dkt_swap_time_s"] is not None and off["dkt_kiss_time_s"] < off["dkt_swap_time_s"] < 6.0), src)]
    inline = dkt_run(0.0)
    rows.append(Row(name, "largest sideways displacement, disks released in line", inline["dkt_max_lateral_displacement_m"],
                    0.0, "m", "below 1e-10", bool(inline["dkt_max_lateral_displacement_m"] < 1e-10),
                    "symmetry of the discretisation", f"mirror-exact arithmetic; smallest gap "
                    f"{inline['dkt_min_gap_over_d']:.2e} d"))
    plain = dkt_run(0.0, mirror_exact=0)
    # reported, not judged (a difference relative to the reference 0 would mean nothing)
    rows.append(Row(name, "largest sideways displacement, in line, plain arithmetic",
                    plain["dkt_max_lateral_displacement_m"], 0.0, "m", "comparison only", True,
                    "symmetry of the discretisation; round-off seeds the tumbling instability",
                    f"mirror_exact = 0: the fast transforms and plain sums; smallest gap "
                    f"{plain['dkt_min_gap_over_d']:.2e} d", kind="comparison"))
    return rows


@case("grains.ergun_pack", quick=False)
def ergun_pack():
    """Stokes permeability of random packs of 24 fixed equal spheres at porosity 0.40 (the
    issue-7 force-biased packing, periodic, three seeds) at 12 and 16 cells per diameter,
    Richardson-extrapolated with order 2, against the Carman-Kozeny constant 180."""
    name = "grains.ergun_pack"
    rows = []
    K = {}
    for cpd in (12, 16):
        K[cpd] = []
        for seed in (1, 2, 3):
            _, sm = run_case(build_case("packed-bed", {"porosity": 0.40, "count": 24, "cells_per_diameter": cpd,
                                                       "seed": seed}))
            K[cpd].append(sm["ergun_friction_coefficient_K"])
            rows.append(Row(name, f"drag balance, seed {seed}, {cpd} cells per diameter",
                            sm["drag_balance_relative_error"], 0.0, "-", "below 1e-6",
                            bool(sm["drag_balance_relative_error"] < 1e-6 and sm["stopped_by"] == "steady"),
                            "particle drag = G x box volume at steady state",
                            f"{sm['steps']} steps, stopped by {sm['stopped_by']}, K = {K[cpd][-1]:.2f}"))
    k12, k16 = float(np.mean(K[12])), float(np.mean(K[16]))
    extrap = k16 + (k16 - k12) / ((16 / 12) ** 2 - 1)
    spread = float(np.std(K[16], ddof=1))
    src = ("Carman (1937): K = 180 for random packs of spheres; lattice-Boltzmann random arrays of van der Hoef, "
           "Beetstra & Kuipers (2005) agree with it at porosity 0.4")
    rows.append(relative_row(name, "K = G d^2 eps^3 / (mu U (1 - eps)^2), extrapolated (order 2)", extrap, 180.0, "-",
                             0.10, src, f"mean K {k12:.1f} (12 cpd), {k16:.1f} (16 cpd); seed spread {spread:.1f} "
                             f"at 16 cpd; error {extrap / 180 - 1:+.1%}"))
    rows.append(comparison_row(name, "K at 16 cells per diameter, mean of 3 packs", k16, 150.0, "-",
                               "Ergun (1952) viscous constant 150", "Ergun's fit includes beds of non-spherical grains"))
    return rows
