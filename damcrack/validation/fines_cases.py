"""Validation cases of the fines model (ids ``fines.*``)."""

from __future__ import annotations

import functools
import math

import numpy as np

from ..fines import analytic as A
from ..fines.flowfield import strip
from ..fines.kinetics import CONSTANT, LINEAR
from ..fines.solver import FinesSolver, NodeParameters
from .registry import Row, case, comparison_row, relative_row

L, U, ETA = 1.0, 1e-4, 0.4
V = U / ETA


def _params(flow, lam=0.0, cap=np.inf, code=CONSTANT, d_m=0.0):
    n, ne = flow.n, len(flow.triangles)
    return NodeParameters(np.full(n, ETA), np.zeros(n), np.ones(n), np.ones(n), np.full((1, n), lam * flow.node_speed),
                          np.full((1, n), cap), np.array([code]), np.array([1.0]), np.zeros(1),
                          np.zeros(ne), np.zeros(ne), np.full(ne, d_m))


def _l2(flow, a, b):
    return float(np.sqrt(np.sum(flow.volumes * (a - b) ** 2) / np.sum(flow.volumes * b**2)))


def _column(nx, params_fn, duration, c_in=1.0, **kw):
    f = strip(L, 0.01, nx, 1, U)
    s = FinesSolver(f, params_fn(f), inflow_concentration=np.where(f.boundary_group == 0, c_in, 0.0), **kw)
    return f, s


@case("fines.ogata_banks")
def ogata_banks():
    """Advection-dispersion with a flux inlet against van Genuchten & Alves' closed form: error and
    observed order."""
    name = "fines.ogata_banks"
    src = "van Genuchten & Alves (1982), USDA Tech. Bull. 1661: flux (third-type) inlet; Pe = vL/D = 250"
    rows = []
    d_m = 1e-6 / ETA  # η D = 1e-6 m²/s
    d = 1e-6 / ETA
    t_end = 0.5 * L / V
    for label, lam, ref in (("no deposition", 0.0, lambda x: A.flux_inlet(x, t_end, V, d)),
                            ("first-order deposition λ = 2/m", 2.0,
                             lambda x: A.flux_inlet_decay(x, t_end, V, d, 2.0 * U / ETA))):
        errs = []
        for nx in (200, 400):
            f, s = _column(nx, lambda fl: _params(fl, lam, d_m=d_m), t_end, dispersion="explicit")
            s.run(t_end, record=False)
            errs.append(_l2(f, s.conc, ref(f.points[:, 0])))
        rows.append(Row(name, f"relative L2 error at t = L/(2v), 400 cells, {label}", errs[1], 0.0, "1", "absolute 0.01",
                        errs[1] <= 0.01, src, f"200 cells: {errs[0]:.2e}"))
        rows.append(comparison_row(name, f"observed order (200 → 400 cells), {label}", math.log2(errs[0] / errs[1]), 2.0,
                                   "1", src, "MUSCL (van Leer, bounded face values) + SSP-RK2"))
    f, s = _column(400, lambda fl: _params(fl, 0.0, d_m=d_m), t_end, dispersion="explicit")
    s.run(t_end, record=False)
    x = f.points[:, 0]
    near = np.argmin(np.abs(x - 0.1))
    rows.append(comparison_row(name, "C at x = 0.1 m against Ogata–Banks (Dirichlet inlet), 400 cells",
                               float(s.conc[near]), float(A.ogata_banks(x[near], t_end, V, d)), "1",
                               "Ogata & Banks (1961)", "a flux inlet is not a fixed-concentration inlet: the "
                               "difference is the boundary condition, not the scheme"))
    return rows


@case("fines.iwasaki")
def iwasaki():
    """Deep-bed filtration without dispersion against Iwasaki's solution: concentration and deposit."""
    name = "fines.iwasaki"
    lam = 5.0
    t_end = 0.8 * L / V
    src = "Iwasaki (1937): C = C0 exp(−λx), σ = λ U C0 exp(−λx)(t − ηx/U); no dispersion"
    rows = []
    for nx in (400, 800):
        f, s = _column(nx, lambda fl: _params(fl, lam), t_end)
        s.run(t_end, record=False)
        x = f.points[:, 0]
        c, sg = A.iwasaki(x, t_end, U, ETA, lam)
        behind = x < 0.7 * V * t_end
        ec = float(np.max(np.abs(s.conc[behind] / c[behind] - 1)))
        es = _l2(f, s.sigma[0], sg)
        rows.append(Row(name, f"max relative error of C behind the front, {nx} cells", ec, 0.0, "1", "absolute 0.01",
                        ec <= 0.01, src))
        rows.append(Row(name, f"relative L2 error of the deposit σ(x, t), {nx} cells", es, 0.0, "1", "absolute 0.01",
                        es <= 0.01, src))
    return rows


def _bohart(nx, lam0=5.0, c0=0.01, cap=0.005, params=None):
    f = strip(L, 0.01, nx, 1, U)
    p = params(f) if params else _params(f, lam0, cap, LINEAR)
    s = FinesSolver(f, p, inflow_concentration=np.where(f.boundary_group == 0, c0, 0.0))
    ts = np.linspace(4500.0, 16000.0, 24)
    h = s.run(16000.0, output_times=ts)
    out = f.boundary_group == 1
    cout = np.array([c[out].mean() for c in h.conc[1:-1]])
    tt = np.array(h.times[1:-1])
    return f, s, tt, cout


@case("fines.langmuir_blocking_exact")
def langmuir_blocking():
    """Linear (Langmuir) blocking against the Bohart-Adams/Thomas exact solution: breakthrough curve
    and deposit profile."""
    name = "fines.langmuir_blocking_exact"
    lam0, c0, cap = 5.0, 0.01, 0.005
    src = "Bohart & Adams (1920); Thomas (1944): linear blocking, no dispersion, exact in (x, t − ηx/U)"
    f, s, tt, cout = _bohart(400, lam0, c0, cap)
    ref = A.bohart_adams(L, tt, U, ETA, lam0, cap, c0)[0]
    eb = float(np.sqrt(np.mean((cout - ref) ** 2) / np.mean(ref**2)))
    sg = A.bohart_adams(f.points[:, 0], 16000.0, U, ETA, lam0, cap, c0)[1]
    es = _l2(f, s.sigma[0], sg)
    return [Row(name, "breakthrough curve C(L, t), relative L2, 400 cells", eb, 0.0, "1", "absolute 0.01", eb <= 0.01, src),
            Row(name, "deposit profile σ(x) at t = 16000 s, relative L2, 400 cells", es, 0.0, "1", "absolute 0.01",
                es <= 0.01, src),
            Row(name, "mass balance, relative", s.budget().relative_error, 0.0, "1", "absolute 1e-10",
                s.budget().relative_error <= 1e-10, "budget")]


def _type2_settings(kinetics):
    from ..scenario import FinesSettings, FinesZone

    return FinesSettings(model="type2", defaults=FinesZone(kinetics=kinetics, collector_diameter_m=1e-3,
                                                           attachment_efficiency=0.5, favourable_fraction=1.0,
                                                           excluded_area_beta=1.0 / 0.4, retardation=1.0,
                                                           filling_factor=0.0, longitudinal_dispersivity_m=0.0,
                                                           transverse_dispersivity_m=0.0,
                                                           molecular_diffusion_m2_per_s=0.0),
                         particles={"diameter_m": 2e-6, "velocity_enhancement": False})


@case("fines.type2_maps_to_type1")
def type2_maps():
    """Type II without blocking = Type I with λ0 = 3(1−η)αη0/(2d_c); with Langmuir blocking = Type I
    linear blocking with σm = (4/3) R_p η f θmax — and both against the closed forms."""
    from ..fines.parameters import build_parameters, merged_zone_parameters, single_collector_efficiency

    name = "fines.type2_maps_to_type1"
    rows = []
    por_e_of = {}
    eta0 = float(single_collector_efficiency(U, ETA, 1e-3, 2e-6, 2650.0))
    lam0 = 3 * (1 - ETA) * 0.5 * eta0 / (2 * 1e-3)
    for kin, code, nx in (("constant", CONSTANT, 800), ("linear", LINEAR, 400)):
        f = strip(L, 0.01, nx, 1, U)
        por_e = por_e_of.setdefault(nx, np.full(len(f.triangles), ETA))
        st = _type2_settings(kin)
        p2, _ = build_parameters(f, merged_zone_parameters(st, f.zone_names), por_e, st)
        cap = float(p2.capacity[0, 0])
        t_end = 0.6 * L / V if kin == "constant" else 6000.0  # linear: the breakthrough is under way
        c0 = 1.0 if kin == "constant" else 0.01
        cin = np.where(f.boundary_group == 0, c0, 0.0)
        s2 = FinesSolver(f, p2, inflow_concentration=cin)
        s2.run(t_end, record=False)
        s1 = FinesSolver(f, _params(f, lam0, cap if kin == "linear" else np.inf, code), inflow_concentration=cin)
        s1.run(t_end, record=False)
        diff = float(np.max(np.abs(s2.conc - s1.conc)) / c0)
        rows.append(Row(name, f"max |C_II − C_I| / C0, {kin} kinetics", diff, 0.0, "1", "absolute 1e-9", diff <= 1e-9,
                        "k = α η0 U/4 and f = 3(1−η)/(η a_c) give λ0 = 3(1−η)αη0/(2 d_c) (Yao et al. 1971)",
                        f"λ0 = {lam0:.4g} /m, η0 = {eta0:.3g} (Tufenkji & Elimelech 2004)"))
        x = f.points[:, 0]
        if kin == "constant":
            c_ref, _ = A.iwasaki(x, t_end, U, ETA, lam0)
            behind = x < 0.7 * V * t_end
            e = float(np.max(np.abs(s2.conc[behind] / c_ref[behind] - 1)))
            rows.append(Row(name, "Type II (no blocking) vs Iwasaki, max relative error behind the front", e, 0.0, "1",
                            "absolute 0.01", e <= 0.01, "Iwasaki (1937)"))
        else:
            sg = A.bohart_adams(x, t_end, U, ETA, lam0, cap, c0)[1]
            e = _l2(f, s2.sigma.sum(axis=0), sg)
            rows.append(Row(name, "Type II (Langmuir) deposit vs Bohart–Adams, relative L2", e, 0.0, "1", "absolute 0.01",
                            e <= 0.01, "Bohart & Adams (1920)", f"σm = {cap:.3g}"))
    return rows


@case("fines.positivity")
def positivity():
    """A sharp front (no dispersion, Pe = ∞) across an unstructured quality mesh with a bend in the
    flow: no negative C, no overshoot above the inflow value."""
    import triangle as tr

    from ..fines.flowfield import flow_field

    name = "fines.positivity"
    box = {"vertices": np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float), "segments": np.array([[0, 1], [1, 2], [2, 3], [3, 0]])}
    m = tr.triangulate(box, "pq30a0.002")
    pts, tri = m["vertices"], m["triangles"]
    # a bending flow from a P1 stream function ψ = 1e-4 [y + sin(πx/2) sin(πy)]: q_e = (∂ψ/∂y, −∂ψ/∂x)
    # per element is exactly divergence-free on the dual cells
    from ..seepage.assembly import build_pattern

    psi = 1e-4 * (pts[:, 1] + np.sin(np.pi * pts[:, 0] / 2) * np.sin(np.pi * pts[:, 1]))
    g = np.einsum("eik,ei->ek", build_pattern(pts, tri).grads, psi[tri])
    q = np.stack([g[:, 1], -g[:, 0]], axis=1)
    bg = np.where(np.isclose(pts[:, 0], 0.0), 0, np.where(np.isclose(pts[:, 0], 2.0), 1, -1))
    f = flow_field(pts, tri, q, boundary_group=bg, boundary_names=["inlet", "outlet"])
    n, ne = f.n, len(f.triangles)
    p = NodeParameters(np.full(n, 0.3), np.zeros(n), np.ones(n), np.ones(n), np.zeros((1, n)), np.full((1, n), np.inf),
                       np.array([CONSTANT]), np.ones(1), np.zeros(1), np.zeros(ne), np.zeros(ne), np.zeros(ne))
    cin = np.where((f.boundary_flux > 0) & (f.points[:, 1] > 0.3) & (f.points[:, 1] < 0.7), 1.0, 0.0)
    s = FinesSolver(f, p, inflow_concentration=cin)
    lo, hi = 0.0, 0.0
    for _ in range(20):
        s.run(s.t + 500.0, record=False)
        lo, hi = min(lo, float(s.conc.min())), max(hi, float(s.conc.max()))
    src = "bounds of the capped MUSCL scheme: 0 ≤ C ≤ C_max under CFL ≤ 1/2"
    return [Row(name, "minimum C over the run", lo, 0.0, "1", "≥ −1e-14", lo >= -1e-14, src),
            Row(name, "maximum C over the run (inflow value 1)", hi, 1.0, "1", "≤ 1 + 1e-12", hi <= 1.0 + 1e-12, src),
            Row(name, "mass balance, relative", s.budget().relative_error, 0.0, "1", "absolute 1e-10",
                s.budget().relative_error <= 1e-10, "budget", f"{s.steps} steps, {s.rejected} rejected")]


@functools.lru_cache(maxsize=1)
def default_seepage_run():
    from ..scenario import load_seepage_scenario
    from ..seepage.run import run_seepage

    return run_seepage(load_seepage_scenario(None))


@case("fines.mass_balance")
def mass_balance():
    """The default section's fines run: budget of source, suspended, retained and washed-out mass."""
    from ..fines.run import run_fines
    from ..scenario import load_fines_scenario

    name = "fines.mass_balance"
    scn = load_fines_scenario(None)
    scn.fines.duration_s = 3 * 86400.0
    r = run_fines(scn, seepage_run=default_seepage_run())
    sm = r.summary()
    err = sm["mass_balance_relative_error"]
    parts = sm["retained_fraction"] + sm["washed_out_fraction"] + sm["suspended_fraction"]
    return [Row(name, "worst budget error over the outputs, default section (3 days, clogging on)", err, 0.0, "1",
                "absolute 1e-10", err <= 1e-10, "budget: source = suspended + retained (per zone) + washed out",
                f"{sm['steps']} steps, {sm['flow_resolves']} flow re-solves"),
            relative_row(name, "retained + washed out + suspended fractions", parts, 1.0, "1", 1e-10, "budget"),
            relative_row(name, "retained by zone sums to retained", sum(sm["retained_by_zone"].values()),
                         sm["retained_fraction"], "1", 1e-10, "budget")]


@case("fines.report_scenarios", quick=False)
def report_scenarios():
    """The report's dam-scale fines cases side by side (documented parameters; the report's are incomplete)."""
    from ..fines.run import run_fines
    from ..scenario import load_fines_scenario
    from pathlib import Path

    name = "fines.report_scenarios"
    ex = Path(__file__).resolve().parents[2] / "examples"
    runs = {}
    for key, fname in (("type1_linear", "fines_type1_linear.toml"), ("type1_quadratic", "fines_type1_quadratic.toml"),
                       ("type2_langmuir", "fines_type2_langmuir.toml")):
        runs[key] = run_fines(load_fines_scenario(ex / fname), seepage_run=default_seepage_run()).summary()
    src = "seed report, dam-scale simulations (30 % Type I linear, 50 % Type I nonlinear, 80 % Type II)"
    rows = [comparison_row(name, "retained fraction, Type I linear kinetics", runs["type1_linear"]["retained_fraction"],
                           0.30, "1", src, "our parameters (examples/fines_type1_linear.toml); the report gives none"),
            comparison_row(name, "retained fraction, Type I nonlinear (1 − s²)", runs["type1_quadratic"]["retained_fraction"],
                           0.50, "1", src, "same parameters, quadratic kinetics"),
            comparison_row(name, "retained fraction, Type II Langmuir", runs["type2_langmuir"]["retained_fraction"], 0.80,
                           "1", src, "colloid filtration theory rates")]
    a, b, c = (runs[k]["retained_fraction"] for k in ("type1_linear", "type1_quadratic", "type2_langmuir"))
    rows.append(Row(name, "ordering: nonlinear retains more than linear (Type I)", b - a, 0.0, "1", "> 0", b > a,
                    "report: 50 % vs 30 %"))
    fa, fc = runs["type1_linear"]["front_position_m"], runs["type2_langmuir"]["front_position_m"]
    rows.append(comparison_row(name, "front position at the end, Type II vs Type I linear", fc, fa, "m",
                               "report Fig. 31: the Type II front halts sooner", f"Type II retains {c:.0%}"))
    for k, sm in runs.items():
        rows.append(Row(name, f"mass balance, {k}", sm["mass_balance_relative_error"], 0.0, "1", "absolute 1e-10",
                        sm["mass_balance_relative_error"] <= 1e-10, "budget"))
    return rows
