"""Seepage validation cases (issue 2): closed forms for confined and free-surface flow."""

from __future__ import annotations

import math

import numpy as np

from ..scenario import Material, SeepageSettings
from ..section.geometry import BoundaryLine, Section, ZonePolygon
from ..section.mesh import mesh_section
from ..seepage import postprocess as pp
from ..seepage.problem import build_problem
from ..seepage.solver import solve_steady
from .registry import Row, case, comparison_row, relative_row


def _solve(section, materials, max_area, settings=None):
    mesh = mesh_section(section, max_area)
    prob = build_problem(mesh, materials, settings or SeepageSettings())
    return solve_steady(prob, settings or SeepageSettings())


def dupuit_charny(length, h1, h2, k=1e-5, cells=6000):
    """Rectangular dam on an impervious base with vertical faces (reservoir left, tailwater right)."""
    height = 1.3 * h1
    sec = Section(
        [ZonePolygon("dam", "soil", np.array([[0, 0], [length, 0], [length, height], [0, height]], float))],
        [BoundaryLine("upstream", "reservoir", np.array([[0, 0], [0, height]], float)),
         BoundaryLine("downstream", "tailwater", np.array([[length, 0], [length, height]], float))],
        reservoir_level=h1, tailwater_level=h2)
    mats = {"soil": Material(hydraulic_conductivity_m_per_s=k)}
    return _solve(sec, mats, length * height / cells)


@case("seepage.dupuit_charny")
def case_dupuit_charny() -> list[Row]:
    """Rectangular dam on an impervious base with a free surface and a seepage face, three
    geometries: discharge at the inflow and at mid-length against Charny's exact
    q = K (h1^2 - h2^2) / (2L), and the exit height on the seepage face."""
    rows = []
    src = "Charny (1951): q = K (h1^2 - h2^2) / (2L) is exact for the free-surface problem"
    for ratio, h2 in ((0.5, 0.0), (1.0, 2.0), (2.0, 3.0)):
        h1 = 10.0
        length, k = ratio * h1, 1e-5
        sol = dupuit_charny(length, h1, h2, k)
        ref = k * (h1**2 - h2**2) / (2 * length)
        name = "seepage.dupuit_charny"
        tag = f"L/h1={ratio:g}, h2={h2:g} m"
        rows.append(relative_row(name, f"inflow discharge ({tag})", pp.water_balance(sol)["inflow_m2_per_s"], ref,
                                 "m2/s", 5e-3, src))
        rows.append(relative_row(name, f"discharge through x = L/2 ({tag})", pp.section_discharge(sol, length / 2),
                                 ref, "m2/s", 5e-3, src))
        ex = pp.exit_point(sol)
        zex = float(ex[1]) if ex is not None else float("nan")
        rows.append(Row(name, f"seepage-face exit height ({tag})", zex, 0.5 * (h1 + h2), "m",
                        f"h2 < z_exit < h1 ({h2:g}, {h1:g})", bool(h2 < zex < h1),
                        "free-surface theory: a seepage face exists above the tailwater",
                        "reference column: midpoint of the admissible interval"))
    return rows


@case("seepage.confined_analytic")
def case_confined() -> list[Row]:
    """Confined flow: a layered column against series conductances and a half annulus against
    Thiem's radial discharge."""
    rows = []
    # layered column, series conductivities (exact for P1 with interfaces on element edges)
    ks = [1e-3, 1e-6, 1e-4]
    thick = [2.0, 1.0, 3.0]
    zs = np.concatenate([[0.0], np.cumsum(thick)])
    zones = [ZonePolygon(f"layer{i}", f"m{i}", np.array([[0, zs[i]], [1, zs[i]], [1, zs[i + 1]], [0, zs[i + 1]]]))
             for i in range(3)]
    top, bottom = 100.0, 90.0
    sec = Section(zones, [BoundaryLine("top", "head", np.array([[0, zs[-1]], [1, zs[-1]]]), head=top),
                          BoundaryLine("bottom", "head", np.array([[0, 0], [1, 0]]), head=bottom)])
    mats = {f"m{i}": Material(hydraulic_conductivity_m_per_s=k) for i, k in enumerate(ks)}
    sol = _solve(sec, mats, 0.02)
    ref = (top - bottom) / sum(t / k for t, k in zip(thick, ks))
    rows.append(relative_row("seepage.confined_analytic", "layered column discharge (K contrast 1e3)",
                             pp.water_balance(sol)["inflow_m2_per_s"], ref, "m2/s", 5e-3,
                             "series conductances: q = dH / sum(L_i / K_i)"))
    # half annulus (radial flow, Thiem): Q_half = pi K dH / ln(r2 / r1)
    r1, r2, k = 1.0, 10.0, 1e-4
    n = 256
    th_out = np.linspace(0, np.pi, n + 1)
    th_in = th_out[::-1]
    outer = np.column_stack([r2 * np.cos(th_out), r2 * np.sin(th_out) - 20.0])
    inner = np.column_stack([r1 * np.cos(th_in), r1 * np.sin(th_in) - 20.0])
    poly = np.vstack([outer, inner])
    sec = Section([ZonePolygon("aquifer", "a", poly)],
                  [BoundaryLine("outer", "head", outer, head=10.0), BoundaryLine("inner", "head", inner, head=5.0)])
    sol = _solve(sec, {"a": Material(hydraulic_conductivity_m_per_s=k)}, 0.01)
    # the discrete boundary is the inscribed polygon: use its effective radii (area-equivalent)
    ref = math.pi * k * 5.0 / math.log(r2 / r1)
    rows.append(relative_row("seepage.confined_analytic", "half-annulus radial discharge (Thiem)",
                             pp.water_balance(sol)["inflow_m2_per_s"], ref, "m2/s", 5e-3,
                             "Thiem (1906): Q = 2 pi K dH / ln(r2/r1), half domain by symmetry"))
    return rows


@case("seepage.zoned_contrast", quick=False)
def case_zoned_contrast() -> list[Row]:
    """The zoned dam with a core-to-shell conductivity contrast of 1e-6: water balance and no
    negative relative conductivity."""
    from ..scenario import load_seepage_scenario
    from ..seepage.run import run_seepage

    scn = load_seepage_scenario(None)
    run = run_seepage(scn)
    sm = run.summary()
    name = "seepage.zoned_contrast"
    lv = run.levels
    dq = abs(lv[-1].discharge - lv[-2].discharge) / lv[-1].discharge if len(lv) > 1 else float("nan")
    return [
        Row(name, "water balance relative error (K_core/K_shell = 1e-6)", sm["water_balance_relative_error"], 0.0,
            "-", "<= 1e-8", sm["water_balance_relative_error"] <= 1e-8, "issue 2 acceptance"),
        Row(name, "minimum element relative conductivity (no negative saturation)", sm["min_saturation"], 0.0, "-",
            ">= 0", sm["min_saturation"] >= 0, "issue 2 acceptance"),
        Row(name, "discharge change between the last two adaptive levels", dq, 0.0, "-", "<= 0.01",
            bool(dq <= 0.01), "mesh convergence", f"levels: {[x.nodes for x in lv]}; {run.stop_reason}"),
    ]


def _phreatic_deviation(sol, z_of_x, x_lo, x_hi) -> float:
    """Max |z_FE - z_ref| of the phreatic line over [x_lo, x_hi]."""
    line = pp.phreatic_line(sol)
    order = np.argsort(line[:, 0], kind="stable")
    xs = np.linspace(x_lo, x_hi, 200)
    return float(np.abs(np.interp(xs, line[order, 0], line[order, 1]) - z_of_x(xs)).max())


def kozeny_exact(h=10.0, d=20.0, k=1e-5, crest=12.0, cells=8000):
    """Kozeny's exact solution: focus of the parabolas at the upstream end of a horizontal drain
    (origin), x positive upstream. Upstream face = the equipotential x = (b^2 - z^2)/(2b),
    b = h^2/y0, carried above the water level to the crest (dry there); free surface
    z = sqrt(2 y0 x + y0^2); q = K y0 with y0 = sqrt(d^2 + h^2) - d (Kozeny 1931; Harr 1962)."""
    y0 = math.hypot(d, h) - d
    b = h * h / y0
    zf = np.linspace(0.0, crest, 60)
    face = np.column_stack([(b * b - zf**2) / (2 * b), zf])  # from the base up to the crest
    toe = -8.0
    crest_x = 0.0
    poly = np.vstack([[[toe, 0.0], [0.0, 0.0]], face, [[crest_x, crest]]])
    sec = Section([ZonePolygon("dam", "soil", poly)],
                  [BoundaryLine("upstream", "reservoir", face),
                   BoundaryLine("drain", "drain", np.array([[toe, 0.0], [0.0, 0.0]])),
                   BoundaryLine("downstream_slope", "seepage_face", np.array([[toe, 0.0], [crest_x, crest]]))],
                  reservoir_level=h, tailwater_level=None)
    area = 0.5 * (face[0, 0] - toe + face[-1, 0] - crest_x) * crest
    sol = _solve(sec, {"soil": Material(hydraulic_conductivity_m_per_s=k)}, area / cells)
    return sol, y0


def _trapezoid(h, crest_height, crest_width, up_slope, down_slope, drain_length, k, cells, kind):
    x_ut = 0.0
    x_cl = up_slope * crest_height
    x_cr = x_cl + crest_width
    x_dt = x_cr + down_slope * crest_height
    poly = np.array([[x_ut, 0], [x_dt, 0], [x_cr, crest_height], [x_cl, crest_height]], float)
    bnds = [BoundaryLine("upstream", "reservoir", np.array([[x_ut, 0], [x_cl, crest_height]], float))]
    if drain_length > 0:
        xd = x_dt - drain_length
        bnds += [BoundaryLine("drain", "drain", np.array([[xd, 0], [x_dt, 0]], float)),
                 BoundaryLine("downstream", "seepage_face", np.array([[x_dt, 0], [x_cr, crest_height]], float))]
    else:
        bnds += [BoundaryLine("downstream", kind, np.array([[x_dt, 0], [x_cr, crest_height]], float))]
    sec = Section([ZonePolygon("dam", "soil", poly)], bnds, reservoir_level=h, tailwater_level=0.0)
    area = 0.5 * (x_dt + x_cr - x_cl) * crest_height
    return _solve(sec, {"soil": Material(hydraulic_conductivity_m_per_s=k)}, area / cells), x_dt


@case("seepage.kozeny_drain")
def case_kozeny() -> list[Row]:
    """Kozeny's exact solution (parabolic upstream face over a horizontal drain): discharge and
    phreatic line."""
    name = "seepage.kozeny_drain"
    rows = []
    h, d, k = 10.0, 20.0, 1e-5
    sol, y0 = kozeny_exact(h, d, k)
    src = "Kozeny (1931) exact solution, parabolic upstream face (Harr 1962, ch. 3)"
    rows.append(relative_row(name, "discharge, exact Kozeny geometry", pp.water_balance(sol)["inflow_m2_per_s"],
                             k * y0, "m2/s", 1e-2, src))
    dev = _phreatic_deviation(sol, lambda x: np.sqrt(2 * y0 * x + y0 * y0), 0.1 * d, 0.9 * d)
    rows.append(Row(name, "phreatic line max deviation, 0.1 d <= x <= 0.9 d (exact geometry)", dev, 0.0, "m",
                    f"<= 0.01 h = {0.01 * h:g} m", dev <= 0.01 * h, src))
    # trapezoidal dam with a toe drain against the Kozeny-Casagrande basic parabola (0.3 m rule)
    crest_height, up, down, width, drain = 12.0, 2.5, 2.0, 4.0, 10.0
    sols = [_trapezoid(h, crest_height, crest_width=width, up_slope=up, down_slope=down, drain_length=drain,
                       k=k, cells=c, kind="seepage_face") for c in (4000, 16000)]
    (coarse, _), (sol, x_dt) = sols
    q_c, q_f = (pp.water_balance(x)["inflow_m2_per_s"] for x in (coarse, sol))
    rows.append(relative_row(name, "trapezoidal dam with toe drain: discharge, 4,000 vs 16,000 cells", q_c, q_f,
                             "m2/s", 1e-2, "mesh convergence (the FE reference for the comparison below)"))
    x_focus = x_dt - drain
    x_a = up * h - 0.3 * up * h  # point A: 0.3 of the wetted slope's horizontal projection back from it
    dd = x_focus - x_a
    y0t = math.hypot(dd, h) - dd
    src_t = "Casagrande (1937) basic parabola with the 0.3 m entrance rule (an approximation)"
    rows.append(comparison_row(name, "trapezoidal dam with toe drain: discharge vs basic parabola q = K y0", q_f,
                               k * y0t, "m2/s", src_t, "the 0.3 m rule neglects the entrance region"))
    dev = _phreatic_deviation(sol, lambda x: np.sqrt(np.maximum(2 * y0t * (x_focus - x) + y0t**2, 0)),
                              up * h + 0.2 * dd, x_focus - 0.2 * dd)
    rows.append(comparison_row(name, "trapezoidal dam: phreatic line max deviation from the basic parabola "
                                     "(away from entrance and drain)", dev, 0.0, "m", src_t) )
    rows[-1].note = f"max |dz| = {dev:.3f} m = {dev / h:.1%} of h"
    return rows


@case("seepage.casagrande_slope_exit")
def case_casagrande() -> list[Row]:
    """Seepage exit on a sloping downstream face: discharge and seepage-face length under mesh
    refinement, against Casagrande's and Schaffernak's approximations."""
    name = "seepage.casagrande_slope_exit"
    h, k, crest_height, up, down, width = 10.0, 1e-5, 12.0, 2.5, 2.0, 4.0
    runs = [_trapezoid(h, crest_height, crest_width=width, up_slope=up, down_slope=down, drain_length=0.0,
                       k=k, cells=c, kind="seepage_face") for c in (4000, 16000)]
    (coarse, _), (sol, x_dt) = runs
    alpha = math.atan(1.0 / down)
    x_a = up * h - 0.3 * up * h
    d = x_dt - x_a

    def exit_length(s):
        ex = pp.exit_point(s)
        return math.hypot(x_dt - ex[0], ex[1]) if ex is not None else float("nan")

    q_c, q_f = (pp.water_balance(x)["inflow_m2_per_s"] for x in (coarse, sol))
    a_fe = exit_length(sol)
    a_s = d / math.cos(alpha) - math.sqrt(d**2 / math.cos(alpha) ** 2 - h**2 / math.sin(alpha) ** 2)
    a_c = math.hypot(d, h) - math.sqrt(d**2 - h**2 / math.tan(alpha) ** 2)
    note = "closed forms assume Dupuit-type flow along the slope and the 0.3 m entrance rule"
    return [
        relative_row(name, "discharge, 4,000 vs 16,000 cells", q_c, q_f, "m2/s", 1e-2, "mesh convergence"),
        relative_row(name, "seepage-face length, 4,000 vs 16,000 cells", exit_length(coarse), a_fe, "m", 5e-2,
                     "mesh convergence"),
        Row(name, "a seepage face forms on the downstream slope", a_fe, 0.0, "m", "> 0", bool(a_fe > 0),
            "free-surface theory: no drain, so the phreatic line exits on the slope"),
        comparison_row(name, "discharge vs Casagrande q = K a sin^2(alpha)", q_f, k * a_c * math.sin(alpha) ** 2,
                       "m2/s", "Casagrande (1937), alpha < 60 deg", note),
        comparison_row(name, "discharge vs Schaffernak q = K a sin(alpha) tan(alpha)", q_f,
                       k * a_s * math.sin(alpha) * math.tan(alpha), "m2/s", "Schaffernak (1917), alpha < 30 deg", note),
        comparison_row(name, "seepage-face length along the slope vs Casagrande a", a_fe, a_c, "m",
                       "Casagrande (1937)", note),
        comparison_row(name, "seepage-face length along the slope vs Schaffernak a", a_fe, a_s, "m",
                       "Schaffernak (1917)", note),
    ]


def _observed_order(errors, ratio=2.0) -> float:
    """Observed order from the two finest levels (the asymptotic estimate)."""
    e = np.asarray(errors, float)
    return float(math.log(e[-2] / e[-1]) / math.log(ratio))


ORDER_BAND = 0.25  # project-wide acceptance: observed order within +-0.25 of theory (+-0.2 in time)


def half_annulus_discharge(max_area, n_segments=512, r1=1.0, r2=10.0, k=1e-4, dh=5.0):
    th_out = np.linspace(0, np.pi, n_segments + 1)
    outer = np.column_stack([r2 * np.cos(th_out), r2 * np.sin(th_out) - 20.0])
    inner = np.column_stack([r1 * np.cos(th_out[::-1]), r1 * np.sin(th_out[::-1]) - 20.0])
    sec = Section([ZonePolygon("aquifer", "a", np.vstack([outer, inner]))],
                  [BoundaryLine("outer", "head", outer, head=10.0), BoundaryLine("inner", "head", inner, head=10.0 - dh)])
    sol = _solve(sec, {"a": Material(hydraulic_conductivity_m_per_s=k)}, max_area)
    return pp.water_balance(sol)["inflow_m2_per_s"], math.pi * k * dh / math.log(r2 / r1)


@case("seepage.mesh_convergence")
def case_mesh_convergence() -> list[Row]:
    """Discharge error of the half annulus (Thiem) on three meshes, halving the element size."""
    name = "seepage.mesh_convergence"
    errs = []
    for area in (0.08, 0.02, 0.005):
        q, ref = half_annulus_discharge(area)
        errs.append(abs(q - ref) / ref)
    order = _observed_order(errs)
    return [Row(name, "observed order of the discharge error (finest pair; P1, reaction fluxes)", order, 2.0, "-",
                f"2 +- {ORDER_BAND}", abs(order - 2.0) <= ORDER_BAND, "P1 theory: flux functionals converge at O(h^2)",
                "errors " + ", ".join(f"{e:.2e}" for e in errs))]


def erfc_strip(element_size, dt=None, tolerance=None, duration=100.0):
    """Confined strip, step rise dh of head at x = 0 at t = 0 (far end closed, never reached):
    h - h0 = dh erfc(x / sqrt(4 D t)), D = K / S_s (Carslaw & Jaeger 1959)."""
    from scipy.special import erfc

    from ..seepage.transient import solve_transient

    length, height, k, ss, dh = 200.0, 2.0, 1e-4, 1e-4, 1.0
    top = -12.0 + height
    sec = Section([ZonePolygon("strip", "m", np.array([[0, -12], [length, -12], [length, top], [0, top]], float))],
                  [BoundaryLine("left", "head", np.array([[0, -12], [0, top]], float), head=dh)])
    mesh = mesh_section(sec, element_size**2 / 2)
    prob = build_problem(mesh, {"m": Material(hydraulic_conductivity_m_per_s=k, specific_storage_per_m=ss)},
                         SeepageSettings())
    h0 = np.zeros(prob.n)
    h0[prob.fixed_nodes] = dh
    res = solve_transient(prob, duration, h0, initial_step=dt or 1.0, tolerance_m=tolerance, fixed_step=dt)
    ref = dh * erfc(mesh.points[:, 0] / math.sqrt(4 * k / ss * duration))
    m = prob.pattern.lumped_mass()
    l2 = math.sqrt(np.sum(m * (res.heads[-1] - ref) ** 2) / np.sum(m)) / dh
    return l2, res


@case("seepage.transient_erfc")
def case_transient_erfc() -> list[Row]:
    """Transient confined strip after a head step against Carslaw & Jaeger's erfc solution: error,
    water balance and observed order in time."""
    name = "seepage.transient_erfc"
    src = "Carslaw & Jaeger (1959): h - h0 = dh erfc(x / sqrt(4 D t)), D = K / S_s"
    l2, res = erfc_strip(1.0, tolerance=1e-3)
    rows = [Row(name, f"L2 error / dh at t = 100 s, adaptive steps (tol 1e-3 m; {res.steps} steps, "
                      f"{res.rejected_steps} rejected)", l2, 0.0, "-", "<= 1e-2", l2 <= 1e-2, src),
            Row(name, "water balance of the transient run (inflow vs storage change)", res.water_balance_relative_error,
                0.0, "-", "<= 1e-10", res.water_balance_relative_error <= 1e-10, "mass conservation")]
    errs = [erfc_strip(1.0, dt=dt)[0] for dt in (8.0, 4.0, 2.0)]
    order = _observed_order(errs)
    rows.append(Row(name, "observed order in time (finest pair; backward Euler; dt = 8, 4, 2 s)", order, 1.0, "-",
                    "1 +- 0.2", abs(order - 1.0) <= 0.2, "backward Euler is first order",
                    "errors " + ", ".join(f"{e:.2e}" for e in errs)))
    return rows


@case("seepage.transient_erfc_space", quick=False)
def case_transient_space() -> list[Row]:
    """The erfc strip on three meshes: the observed order in space (rows under
    seepage.transient_erfc)."""
    errs = [erfc_strip(h, dt=0.05)[0] for h in (4.0, 2.0, 1.0)]
    order = _observed_order(errs)
    return [Row("seepage.transient_erfc", "observed order in space (finest pair; h = 4, 2, 1 m; dt = 0.05 s)", order,
                2.0, "-", f"2 +- {ORDER_BAND}", abs(order - 2.0) <= ORDER_BAND, "P1 elements: O(h^2) in L2",
                "errors " + ", ".join(f"{e:.2e}" for e in errs))]


@case("seepage.variably_saturated_fringe")
def case_variably_saturated() -> list[Row]:
    """Variably saturated (Richards, van Genuchten-Mualem) run of the Charny dam: the capillary
    fringe carries flow above the phreatic line, so q exceeds the sharp-surface (Charny) value."""
    from ..scenario import Retention

    name = "seepage.variably_saturated_fringe"
    length, h1, h2, k = 10.0, 10.0, 2.0, 1e-5
    height = 13.0
    sec = Section([ZonePolygon("dam", "soil", np.array([[0, 0], [length, 0], [length, height], [0, height]], float))],
                  [BoundaryLine("upstream", "reservoir", np.array([[0, 0], [0, height]], float)),
                   BoundaryLine("downstream", "tailwater", np.array([[length, 0], [length, height]], float))],
                  reservoir_level=h1, tailwater_level=h2)
    settings = SeepageSettings(model="variably_saturated")
    mat = Material(hydraulic_conductivity_m_per_s=k, porosity=0.3,
                   retention=Retention(model="van_genuchten", alpha_per_m=2.0, n=3.0,
                                       residual_relative_conductivity=1e-6))
    mesh = mesh_section(sec, length * height / 3000)
    sol = solve_steady(build_problem(mesh, {"soil": mat}, settings), settings)
    q = pp.water_balance(sol)["inflow_m2_per_s"]
    ref = k * (h1**2 - h2**2) / (2 * length)
    src = "Charny (1951) holds for the sharp surface; Richards adds the capillary fringe flow"
    return [
        Row(name, "variably saturated discharge exceeds the sharp-surface (Charny) value", q, ref, "m2/s",
            "q > q_Charny", bool(q > ref), src),
        comparison_row(name, "variably saturated discharge vs Charny (van Genuchten alpha = 2 /m, n = 3)", q, ref,
                       "m2/s", src),
        Row(name, "water balance (Richards, 1e6 relative conductivity range)", pp.water_balance(sol)["relative_error"],
            0.0, "-", "<= 1e-8", pp.water_balance(sol)["relative_error"] <= 1e-8, "mass conservation"),
    ]
