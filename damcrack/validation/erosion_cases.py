"""Validation cases of the crack-scale erosion library (ids ``erosion.*``)."""

from __future__ import annotations

import math

import numpy as np

from ..erosion import thresholds as th
from ..erosion.crack import Conduit, Soil, bonelli_pipe_radius, conduit_flow, grow_crack
from ..erosion.het import HETSetup, fit_het, synthetic_het
from ..erosion.jet import JETSetup, fit_jet, scour_distance
from .registry import Row, case, comparison_row, relative_row

REPORT = "seed report (Kanarska et al., LLNL/ERDC)"

# Tables 4 and 5 as printed: size µm -> (τ direct, τ parabolic, u1* cm/s, u2* cm/s, U parabolic m/s, Re_p max)
TABLE4 = {800: ("0.52", "0.361", "2.3", "1.9", "0.72", "18.4"), 400: ("0.37", "0.28", "1.92", "1.67", "0.56", "7.68"),
          200: ("0.27", "0.2", "1.64", "1.41", "0.4", "3.28"), 100: ("0.22", "0.14", "1.48", "1.19", "0.28", "1.48"),
          50: ("0.21", "0.15", "1.44", "1.22", "0.3", "0.72"), 10: ("0.11", "0.08", "1.05", "0.9", "0.24", "0.1")}
TABLE5 = {400: ("0.28", "0.2", "1.67", "1.4", "0.53", "6.68"), 200: ("0.2", "0.18", "1.41", "1.34", "0.48", "2.82"),
          100: ("0.16", "0.12", "1.27", "1.09", "0.32", "1.27"), 50: ("0.15", "0.11", "1.23", "1.04", "0.29", "0.36")}
# entries of the report that its own columns contradict (checked below and reported, not judged)
REPORT_INCONSISTENT = {
    ("5", 50, "u2*"): "√(0.11 Pa/1000) = 1.049 cm/s rounds to 1.05, the table prints 1.04 (truncated)",
    ("5", 50, "Re_p"): "u1* d/ν = 1.23 cm/s × 50 µm / 1e-6 = 0.62, the table prints 0.36",
    ("4", 10, "U_parabolic"): "every other sphere row implies a 12 mm crack in τ = 6Uμ/H; 0.24 m/s at 0.08 Pa implies 18 mm",
}
NU = 1e-6
RHO = 1000.0


def _unit(text: str) -> float:
    """One unit in the last printed digit. The tables round some entries and truncate others
    (e.g. √(0.21/1000) = 1.449 cm/s printed 1.44, √(0.16/1000) = 1.265 printed 1.27), so a printed
    value is reproduced when it is within one unit of the computed one; rows where it is not the
    rounded value say so in their note."""
    dec = len(text.split(".")[1]) if "." in text else 0
    return 10.0**-dec


def _rounding_note(computed: float, text: str) -> str:
    dec = len(text.split(".")[1]) if "." in text else 0
    r = f"{computed:.{dec}f}"
    return "" if float(r) == float(text) else f"printed {text} is not the rounded value {r} (truncated or rounded up)"


def _table_rows(name: str, table: str, data: dict) -> list[Row]:
    rows = []
    src = f"{REPORT}, Table {table}; Eq. 27 u* = √(τ/ρ), ρ = 1000 kg/m³, ν = 1e-6 m²/s (Table 3)"
    for d_um, (t1, t2, u1, u2, up, rep) in data.items():
        for label, tau_text, u_text in (("u1*", t1, u1), ("u2*", t2, u2)):
            computed = 100.0 * float(th.shear_velocity(float(tau_text), RHO))
            tol = _unit(u_text)
            key = (table, d_um, label)
            q = f"{label} at d = {d_um} µm (τ = {tau_text} Pa)"
            if key in REPORT_INCONSISTENT:
                rows.append(comparison_row(name, q, computed, float(u_text), "cm/s", src, "report inconsistent: " +
                                           REPORT_INCONSISTENT[key]))
            else:
                rows.append(Row(name, q, computed, float(u_text), "cm/s", f"absolute {tol:g} (one printed digit)",
                                abs(computed - float(u_text)) <= tol + 1e-12, src, _rounding_note(computed, u_text)))
        # maximum particle Reynolds number: u1* d / ν with the printed u1*
        re = float(u1) / 100.0 * d_um * 1e-6 / NU
        key = (table, d_um, "Re_p")
        q = f"Re_p max = u1* d/ν at d = {d_um} µm"
        tol = _unit(rep)
        if key in REPORT_INCONSISTENT:
            rows.append(comparison_row(name, q, re, float(rep), "1", src, "report inconsistent: " + REPORT_INCONSISTENT[key]))
        else:
            rows.append(Row(name, q, re, float(rep), "1", f"absolute {tol:.2g} (one printed digit)",
                            abs(re - float(rep)) <= tol + 1e-12, src, _rounding_note(re, rep)))
    return rows


def _crack_width_rows(name, table, data, width_m):
    rows = []
    for d_um, (t1, t2, u1, u2, up, rep) in data.items():
        u = float(th.laminar_crack_shear(1.0, width_m) ** -1 * float(t2))  # U = τ H/(6 μ)
        key = (table, d_um, "U_parabolic")
        note = REPORT_INCONSISTENT.get(key, f"crack width H = {width_m * 1e3:g} mm inferred from the table "
                                            "(the report does not state it)")
        rows.append(comparison_row(name, f"U = τ2 H/(6μ) at d = {d_um} µm", u, float(up), "m/s",
                                   f"{REPORT}, Table {table}; Eq. 28", note))
    return rows


@case("erosion.seed_table4_shear_velocity")
def seed_table4():
    """The report's Table 4 (spherical grains): shear velocities u* = sqrt(tau / rho) (Eq. 27) from
    its shear stresses."""
    return _table_rows("erosion.seed_table4_shear_velocity", "4", TABLE4) + \
        _crack_width_rows("erosion.seed_table4_shear_velocity", "4", TABLE4, 0.012)


@case("erosion.seed_table5_shear_velocity")
def seed_table5():
    """The report's Table 5 (irregular grains): shear velocities u* = sqrt(tau / rho) (Eq. 27) from
    its shear stresses."""
    return _table_rows("erosion.seed_table5_shear_velocity", "5", TABLE5) + \
        _crack_width_rows("erosion.seed_table5_shear_velocity", "5", TABLE5, 0.016)


# Independent transcriptions of each curve as public implementations write it (reference values)
def _soulsby_ref(ds):  # Soulsby (1997) Eq. 77, as in sedExnerFoam Soulsby.C and other public codes
    return 0.3 / (1 + 1.2 * ds) + 0.055 * (1 - np.exp(-0.020 * ds))


def _brownlie_parker(ds):  # Parker's exp form, as in a public MATLAB critical_shield(): 0.06 exp(-17.77 Rp^-0.6)
    rp = ds**1.5
    return 0.22 * rp**-0.6 + 0.06 * np.exp(-17.77 * rp**-0.6)


def _brownlie_rp(ds):  # Brownlie (1981) in his own variable R_p = √(Rgd)d/ν, evaluated from d
    return 0.22 * (ds**1.5) ** -0.6 + 0.06 * 10 ** (-7.7 * (ds**1.5) ** -0.6)


def _miedema_ref(ds):  # sedExnerFoam criticalShieldsModels/Miedema
    return 0.2285 / ds**1.02 + 0.0575 * (1 - np.exp(-0.0225 * ds))


def _cao_braat(d, rho_s, rho_f, nu, g):
    """Cao et al. (2006) as written in a second public code, Braat et al.'s (2024) planetary
    sediment-transport model (FlowOnMars2_InitiationMotion.m): in dimensional inputs, with
    Rep = d^1.5 √(R g)/ν, R = (ρs − ρf)/ρf, and the branches tested in that code's order."""
    rep = d**1.5 * np.sqrt((rho_s - rho_f) / rho_f * g) / nu
    mid = (1 + (0.0223 * rep) ** 2.8358) ** 0.3542 / (3.0946 * rep**0.6769)
    return np.where((rep >= 6.61) & (rep <= 282.84), mid, np.where(rep < 6.61, 0.1414 * rep**-0.2306, 0.045))


def _brownlie_openearth(d, rho_s, rho_f, nu, g):
    """Brownlie (1981) as written in OpenEarthTools' criticalbedshearstress.m (Deltares):
    ReGrain = √(g (s − 1) d³)/ν, Y = ReGrain^-0.6, θc = 0.22 Y + 0.06·10^(−7.7 Y)."""
    y = (np.sqrt(g * (rho_s / rho_f - 1) * d**3) / nu) ** -0.6
    return 0.22 * y + 0.06 * 10 ** (-7.7 * y)


@case("erosion.shields_curves")
def shields_curves():
    """Critical-Shields curves against their papers' values and public implementations (Soulsby &
    Whitehouse, Brownlie, Cao, Miedema)."""
    name = "erosion.shields_curves"
    ds = np.array([0.5, 1.0, 2.0, 5.0, 10.0, 30.0, 100.0, 300.0, 1000.0])
    rows = []

    def maxrel(a, b):
        return float(np.max(np.abs(a - b) / np.abs(b)))

    c = th.SHIELDS_CURVES
    # Soulsby: two public implementations write the same formula (a Python CriticalShields class and a
    # plotting script, both with 0.3/(1+1.2D*) + 0.055(1-exp(-0.02D*))); one transcription suffices
    rows.append(relative_row(name, "soulsby_whitehouse_1997: max rel. diff. over D* = 0.5–1000", 1 + maxrel(
        c["soulsby_whitehouse_1997"](ds), _soulsby_ref(ds)), 1.0, "1", 1e-12,
        "Soulsby (1997) Eq. 77; public implementations: sedExnerFoam Soulsby.C, a Python CriticalShields class"))
    rows.append(relative_row(name, "soulsby_whitehouse_1997: θc at D* = 1", float(c["soulsby_whitehouse_1997"](1.0)),
                             0.3 / 2.2 + 0.055 * (1 - math.exp(-0.02)), "1", 1e-12, "Soulsby (1997) Eq. 77 by hand"))
    rows.append(relative_row(name, "brownlie_1981 vs R_p form", 1 + maxrel(c["brownlie_1981"](ds), _brownlie_rp(ds)),
                             1.0, "1", 1e-12, "Brownlie (1981): θc = 0.22 R_p^-0.6 + 0.06·10^(-7.7 R_p^-0.6)"))
    rows.append(relative_row(name, "brownlie_1981 vs Parker's exp(-17.77 x) form",
                             1 + maxrel(c["brownlie_1981"](ds), _brownlie_parker(ds)), 1.0, "1", 3e-3,
                             "public MATLAB critical_shield() (Brownlie 1981 case); 17.77 vs 7.7 ln 10 = 17.73"))
    bad = 0.22 / ds**0.9 + 0.0610 ** (-7.7 * ds**-0.9)
    rows.append(comparison_row(name, "brownlie_1981 vs sedExnerFoam Brownlie.C at D* = 10", float(c["brownlie_1981"](10.0)),
                               float(bad[4]), "1", "sedExnerFoam src/criticalShieldsModels/Brownlie/Brownlie.C",
                               "that implementation writes pow(0.0610, -7.7 D*^-0.9) for 0.06·10^(-7.7 D*^-0.9): "
                               "a defect there, not a different curve"))
    # dimensional checks against two more public codes: the D* <-> grain Reynolds number conversion
    # and the branch logic are exercised from grain diameters, not from D*
    dmm = np.array([0.01, 0.03, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 20.0]) * 1e-3
    rs, rf, mu, g = 2650.0, 1000.0, 1.0e-3, th.GRAVITY
    ours = th.critical_shields(dmm, "brownlie_1981", rs, rf, mu, g)
    rows.append(relative_row(name, "brownlie_1981 vs OpenEarthTools criticalbedshearstress.m, d = 0.01–20 mm",
                             1 + maxrel(ours, _brownlie_openearth(dmm, rs, rf, mu / rf, g)), 1.0, "1", 1e-12,
                             "OpenEarthTools (Deltares) general/phys_fun/criticalbedshearstress.m"))
    ours = th.critical_shields(dmm, "cao_2006", rs, rf, mu, g)
    rows.append(relative_row(name, "cao_2006 vs Braat et al. (2024) FlowOnMars2, d = 0.01–20 mm (all three branches)",
                             1 + maxrel(ours, _cao_braat(dmm, rs, rf, mu / rf, g)), 1.0, "1", 1e-12,
                             "LBraat/Planetary-fluvial-sediment-transport-model FlowOnMars2_InitiationMotion.m"))
    rows.append(relative_row(name, "miedema_2010 vs sedExnerFoam Miedema.C", 1 + maxrel(c["miedema_2010"](ds),
                             _miedema_ref(ds)), 1.0, "1", 1e-12,
                             "sedExnerFoam criticalShieldsModels/Miedema (the only public implementation found)"))
    # Cao et al. (2006): the paper's coefficients; its pieces meet at R = 282.84 where θc = 0.045
    r_hi = 282.84
    mid_hi = (1 + (0.0223 * r_hi) ** 2.8358) ** 0.3542 / (3.0946 * r_hi**0.6769)
    rows.append(relative_row(name, "cao_2006: middle branch at R = 282.84", mid_hi, 0.045, "1", 5e-3,
                             "Cao, Pender & Meng (2006): the branch ends at θc = 0.045"))
    r_lo = 6.61
    rows.append(comparison_row(name, "cao_2006: branches at R = 6.61 (low vs middle)", 0.1414 * r_lo**-0.2306,
                               (1 + (0.0223 * r_lo) ** 2.8358) ** 0.3542 / (3.0946 * r_lo**0.6769), "1",
                               "Cao, Pender & Meng (2006)", "the published fit has this small step"))
    # rough-bed limits
    big = 1e6
    rows.append(relative_row(name, "soulsby_whitehouse_1997: θc as D* → ∞", float(c["soulsby_whitehouse_1997"](big)),
                             0.055, "1", 1e-4, "Soulsby (1997): 0.055 rough-turbulent limit"))
    rows.append(relative_row(name, "brownlie_1981: θc as D* → ∞", float(c["brownlie_1981"](big)), 0.06, "1", 1e-3,
                             "Brownlie (1981): 0.06 limit"))
    rows.append(relative_row(name, "cao_2006: θc for R > 282.84", float(c["cao_2006"](100.0)), 0.045, "1", 1e-12,
                             "Cao et al. (2006)"))
    # the spread between curves that the report mentions (factor up to two)
    for d in (10.0, 100.0):
        vals = {k: float(v(d)) for k, v in c.items()}
        rows.append(comparison_row(name, f"max/min θc over the four curves at D* = {d:g}", max(vals.values()),
                                   min(vals.values()), "1", "the registry", "spread between published curves"))
    return rows


@case("erosion.bonelli_roundtrip")
def bonelli_roundtrip():
    """Synthetic HET data (Eqs. 16–17, 3 % noise) → fits; interval coverage over 200 replicates."""
    name = "erosion.bonelli_roundtrip"
    setup = HETSetup(length_m=0.117, initial_radius_m=0.003, head_drop_m=1.2, dry_density_kg_per_m3=1800.0)
    ce, tc = 1e-4, 60.0
    te = setup.erosion_time(ce)
    src = "synthetic data from Eqs. 16–17 (Bonelli & Brivois 2008), FTHET-like geometry; 200 seeded replicates"
    rows = []
    widths = {}
    for n in (20, 80):
        cov_t = cov_c = 0
        w = []
        for seed in range(200):
            t, q = synthetic_het(setup, ce, tc, 2.5 * te, n, 0.03, seed)
            f = fit_het(setup, t, q)
            lo, hi = f.ci95["erosion_time_s"]
            clo, chi = f.ci95["critical_shear_stress_Pa"]
            cov_t += lo <= te <= hi
            cov_c += clo <= tc <= chi
            w.append(chi - clo)
        widths[n] = float(np.median(w))
        # binomial sd of a 95 % coverage over 200 replicates is 0.015; allow 2.7 sd
        for lab, cov in (("t_er", cov_t), ("τc", cov_c)):
            rows.append(Row(name, f"coverage of the 95 % interval of {lab}, {n} points", cov / 200, 0.95, "1",
                            "absolute 0.04 (2.7 binomial sd)", abs(cov / 200 - 0.95) <= 0.04, src))
    rows.append(relative_row(name, "median τc interval width ratio, 80 vs 20 points", widths[80] / widths[20],
                             math.sqrt(20 / 80), "1", 0.2, src + "; ∝ n^-1/2 expected",
                             f"widths {widths[20]:.3g} and {widths[80]:.3g} Pa"))
    t, q = synthetic_het(setup, ce, tc, 2.5 * te, 80, 0.0, 0)
    f = fit_het(setup, t, q)
    rows.append(relative_row(name, "noise-free fit: C_e", f.erosion_coefficient_s_per_m, ce, "s/m", 1e-6, src))
    rows.append(relative_row(name, "noise-free fit: τc", f.critical_shear_stress_Pa, tc, "Pa", 1e-6, src))
    return rows


@case("erosion.pipe_shear")
def pipe_shear():
    """Wall shear in a pipe or crack: the force balance tau = rho g i A/P against the solved laminar
    and turbulent flow."""
    name = "erosion.pipe_shear"
    rows = []
    tau = float(th.wall_shear_from_gradient(1.0, 0.025))
    rows.append(relative_row(name, "τ = ρ g i D/4, D = 25 mm, i = 1", tau, 1000 * 9.81 * 0.025 / 4, "Pa", 1e-12,
                             "force balance on uniform pipe flow"))
    # the conduit hydraulics (Churchill friction, velocity root find) must give the same wall shear
    pipe = Conduit("pipe", 10.0, 0.025)
    fl = conduit_flow(pipe, 0.025, 10.0)
    rows.append(relative_row(name, f"solved pipe flow wall shear (Re = {fl.reynolds:.3g}, {fl.regime})",
                             fl.wall_shear_Pa, tau, "Pa", 1e-8, "force balance; damcrack conduit_flow"))
    small = Conduit("pipe", 1.0, 1e-3)
    fl = conduit_flow(small, 1e-3, 1.0)
    q_hp = math.pi * 1000 * 9.81 * 1.0 * (1e-3) ** 4 / (128 * 1e-3)
    rows.append(relative_row(name, f"laminar 1 mm pipe, i = 1: Q (Re = {fl.reynolds:.3g})", fl.flow_m3_per_s, q_hp,
                             "m3/s", 1e-6, "Hagen–Poiseuille Q = π ρ g i D⁴/(128 μ)"))
    h = 1e-3
    u = float(th.slot_mean_velocity_laminar(1.0, h))
    rows.append(relative_row(name, "laminar slot: Eq. 28 τ = 6Uμ/H vs ρ g i H/2", float(th.laminar_crack_shear(u, h)),
                             1000 * 9.81 * h / 2, "Pa", 1e-12, "Eq. 28 (Potter & Wiggert 2008)"))
    tc, i = 8.0, 1.0
    hc = float(th.critical_aperture(tc, i))
    slot = Conduit("crack", 10.0, hc, width_m=1e4)
    fl = conduit_flow(slot, hc, 10.0 * i)
    rows.append(Row(name, "critical crack width for τc = 8 Pa at i = 1", hc, 2 * tc / (1000 * 9.81 * i), "m",
                    "relative 1e-12", abs(hc / (2 * tc / 9810) - 1) < 1e-12, "H_c = 2 τc/(ρ g i)"))
    rows.append(relative_row(name, "solved slot flow wall shear at H_c (wide slot)", fl.wall_shear_Pa, tc, "Pa", 1e-3,
                             "H_c definition; D_h = 2HW/(H+W) → 2H", f"Re = {fl.reynolds:.3g}"))
    for re, eps in ((1e4, 0.0), (1e5, 1e-3), (1e6, 1e-4)):
        f = 0.02
        for _ in range(200):
            f = (-2 * math.log10(eps / 3.7 + 2.51 / (re * math.sqrt(f)))) ** -2
        rows.append(relative_row(name, f"Churchill friction factor, Re = {re:g}, ε/D = {eps:g}",
                                 float(th.darcy_friction_factor(re, eps)), f, "1", 1e-2,
                                 "Colebrook–White solved by fixed point; explicit fits agree within ≈1 % for Re ≥ 1e4"))
    return rows


@case("erosion.crack_growth_analytic")
def crack_growth_analytic():
    """Pipe growth under a constant head against Bonelli's closed form (Eq. 16 with t_er of
    seed-errata 7)."""
    name = "erosion.crack_growth_analytic"
    soil = Soil(1700.0, 20.0, 1e-4)
    pipe = Conduit("pipe", 10.0, 0.025)
    g = grow_crack(pipe, soil, 5.0, breach_size_m=0.5)
    r = bonelli_pipe_radius(g.times_s, 0.0125, 10.0, 5.0, soil)
    err = float(np.max(np.abs(g.size_m / 2 - r) / r))
    src = "Bonelli et al. (2006) Eq. 16 with t_er = 2Lρd/(C_e Δp) (seed-errata 7)"
    rows = [Row(name, "max relative error of R(t), pipe, K_m = 0", err, 0.0, "1", "absolute 1e-6", err <= 1e-6, src)]
    dp = 1000 * 9.81 * 5.0
    tau0 = dp * 0.0125 / 20.0
    ter = 20.0 * 1700 / (1e-4 * dp)
    t_breach = ter * math.log(1 + (0.25 / 0.0125 - 1) / (1 - 20.0 / tau0))
    rows.append(relative_row(name, "time for the pipe to reach 0.5 m", g.breach_time_s, t_breach, "s", 1e-5, src))
    grown = 1700 * math.pi / 4 * (0.5**2 - 0.025**2) * 10.0
    rows.append(relative_row(name, "eroded mass = ρd × pipe volume growth", float(g.eroded_mass_kg[-1]), grown, "kg", 1e-6,
                             "mass balance"))
    # a crack in the wrap-around: one eroding wall grows at half the rate of two
    weak = Soil(1700.0, 5.0, 1e-4)
    one = grow_crack(Conduit("crack", 10.0, 0.004, width_m=1e3, eroding_walls=1), weak, 5.0, breach_size_m=0.02)
    two = grow_crack(Conduit("crack", 10.0, 0.004, width_m=1e3, eroding_walls=2), weak, 5.0, breach_size_m=0.02)
    rows.append(relative_row(name, "breach time ratio, 1 vs 2 eroding crack walls", one.breach_time_s / two.breach_time_s,
                             2.0, "1", 2e-3, "dH/dt = n_w ε̇/ρd; wide slot"))
    rows.append(comparison_row(name, "default interface crack: time to breach", _default_breach_hours(), 4.0, "h",
                               "seed report: Teton and Baldwin Hills failed by piping in about 4 h",
                               "different dams and soils; plausibility only"))
    return rows


def _default_breach_hours() -> float:
    from ..erosion.run import run_crack_scenario
    from ..scenario import load_crack_scenario

    g, _ = run_crack_scenario(load_crack_scenario(None))
    return g.breach_time_s / 3600.0 if g.breach else float("nan")


@case("erosion.jet_roundtrip")
def jet_roundtrip():
    """Jet erosion test: tau_c and k_d fitted back from synthetic scour of the Hanson & Cook model."""
    name = "erosion.jet_roundtrip"
    setup = JETSetup(0.0064, 6.6, 0.10)  # the report's JET: 6.4 mm nozzle, 6.6 m/s
    je, kd = 0.20, 1e-5
    tau_c = setup.nozzle_stress * (setup.potential_core_length / je) ** 2
    t = np.array([0, 60, 120, 300, 600, 1200, 2400, 3600, 5400, 7200.0])
    j = scour_distance(setup, t, je, kd)
    src = "synthetic scour from dJ/dt = k_d (τ0 (J_p/J)² − τc) (Hanson & Cook 2004; Stein & Nett 1997)"
    it = fit_jet(setup, t, j, "iterative")
    rows = [relative_row(name, "iterative fit: τc", it.critical_shear_stress_Pa, tau_c, "Pa", 1e-5, src),
            relative_row(name, "iterative fit: k_d", it.erodibility_m3_per_N_s, kd, "m3/(N s)", 1e-5, src)]
    # Blaisdell: data on an exact hyperbola recover its f0 and A, and the k_d step given J_e is exact
    f0, a = math.log10(0.25 / 0.0064), 0.8
    x = np.log10(6.6 * t[1:] / 0.0064)
    jh = 0.0064 * 10 ** (f0 - np.sqrt(x**2 + a**2) + x)
    bl = fit_jet(setup, t[1:], jh, "blaisdell")
    rows.append(relative_row(name, "Blaisdell fit on hyperbola data: J_e", bl.equilibrium_distance_m, 0.25, "m", 1e-6,
                             "Blaisdell et al. (1981) (f − f0)² − x² = A²"))
    rows.append(relative_row(name, "Blaisdell fit on hyperbola data: A", bl.hyperbola_A, a, "1", 1e-5,
                             "Blaisdell et al. (1981)"))
    bs = fit_jet(setup, t, j, "blaisdell")
    rows.append(comparison_row(name, "Blaisdell J_e on scour-kinetics data (readings to 7200 s)",
                               bs.equilibrium_distance_m, je, "m", src,
                               "the hyperbola approaches J_e only like 1/log t, so it extrapolates far beyond the "
                               "kinetic equilibrium; τc is then underestimated (use --method iterative)"))
    return rows


@case("erosion.settling_velocity")
def settling_velocity():
    """Settling velocities: Schiller-Naumann (Eqs. 21-22) against Stokes (Eq. 59) and Ferguson &
    Church."""
    name = "erosion.settling_velocity"
    rows = []
    d = 10e-6
    w = th.settling_velocity(d, 2650.0)
    ws = float(th.stokes_velocity(d, 2650.0))
    rows.append(relative_row(name, "10 µm quartz: Schiller–Naumann vs Stokes (Re ≈ 1e-4)", w, ws, "m/s", 2e-3,
                             "Eq. 59 as corrected (seed-errata 9): (ρs − ρf) g d²/(18 μ)"))
    for dd in (0.2e-3, 1e-3):
        w = th.settling_velocity(dd, 2650.0)
        r = 1.65
        wf = r * 9.81 * dd**2 / (18 * NU + math.sqrt(0.75 * 0.4 * r * 9.81 * dd**3))
        rows.append(comparison_row(name, f"{dd * 1e3:g} mm sphere: Schiller–Naumann vs Ferguson & Church", w, wf, "m/s",
                                   "Ferguson & Church (2004), J. Sed. Res. 74(6): C1 = 18, C2 = 0.4 (smooth spheres)",
                                   "two drag laws"))
    return rows


def _zhang_public(d, h, rel):
    """Zhang Ruijin (1961) as a public JavaScript teaching code writes it for its 'recalculated'
    Hjulström diagram (h = 1 m, quartz in water): (h/d)^0.14 √(17.6·rel·d + 6.05e-7 (10 + h)/d^0.72)."""
    return (h / d) ** 0.14 * np.sqrt(17.6 * rel * d + 6.05e-7 * (10 + h) / d**0.72)


def _zanke_nanofase(d, rel, nu, g, c=1.0):
    """Zanke's fit as the NanoFASE methods page prints it: u_cr = 2.8 (√(ρ′ g d) + 5.25 ν/d) c."""
    return 2.8 * (np.sqrt(rel * g * d) + 5.25 * nu / d) * c


@case("erosion.hjulstrom")
def hjulstrom():
    """Hjulstrom-type erosion-velocity curves (Zhang 1961, Zanke 1982) against public transcriptions
    and their closed-form troughs."""
    name = "erosion.hjulstrom"
    rows = []
    d = np.geomspace(1e-6, 0.1, 21)
    rel, g = 1.65, th.GRAVITY

    def maxrel(a, b):
        return float(np.max(np.abs(a - b) / np.abs(b)))

    ours = th.erosion_velocity(d, 1.0, "zhang_1961", 2650.0, RHO, NU * RHO)
    rows.append(relative_row(name, "zhang_1961 vs a public JavaScript transcription, h = 1 m, d = 1 µm–100 mm",
                             1 + maxrel(ours, _zhang_public(d, 1.0, rel)), 1.0, "1", 1e-12,
                             "Zhang Ruijin (1961) as coded in a public geology-diagram script (its Hjulström diagram)"))
    ours = th.erosion_velocity(d, 1.0, "zanke_1982", 2650.0, RHO, NU * RHO)
    rows.append(relative_row(name, "zanke_1982 vs the NanoFASE form at c = 1, d = 1 µm–100 mm",
                             1 + maxrel(ours, _zanke_nanofase(d, rel, NU, g)), 1.0, "1", 1e-12,
                             "nanofase.eu 'Hjulström curve' method page: u_cr = 2.8(√(ρ′gd) + 5.25 ν/d)c"))
    # Zanke's trough in closed form: d(2.8√(ρ′gd) + 14.7ν/d)/dd = 0 at d^1.5 = 14.7ν/(1.4√(ρ′g))
    d_min = (14.7 * NU / (1.4 * math.sqrt(rel * g))) ** (2.0 / 3.0)
    u_min = 2.8 * math.sqrt(rel * g * d_min) + 14.7 * NU / d_min
    dm, um = th.minimum_erosion_velocity(1.0, "zanke_1982", 2650.0, RHO, NU * RHO)
    rows.append(relative_row(name, "zanke_1982: grain size of the trough", dm, d_min, "m", 1e-5,
                             "closed form from the formula: d = (14.7 ν / (1.4 √(ρ′g)))^(2/3)"))
    rows.append(relative_row(name, "zanke_1982: lowest erosion velocity", um, u_min, "m/s", 1e-9,
                             "the formula at that d"))
    for curve in th.EROSION_VELOCITY_CURVES:
        dm, um = th.minimum_erosion_velocity(1.0, curve, 2650.0, RHO, NU * RHO)
        rows.append(comparison_row(name, f"{curve}: grain size of the trough (h = 1 m)", dm, 1e-4, "m",
                                   REPORT + ", text of Fig. 38: sand of 'around 0.1 mm' erodes at the lowest velocity",
                                   f"lowest velocity {um:.3g} m/s"))
    # where friction holds the grain, the report says the curves follow each other closely (Fig. 38)
    for dd in (1e-3, 1e-2):
        zh = float(th.erosion_velocity(dd, 1.0, "zhang_1961", 2650.0, RHO, NU * RHO))
        sw = float(th.erosion_velocity(dd, 1.0, "soulsby_whitehouse_1997", 2650.0, RHO, NU * RHO))
        rows.append(comparison_row(name, f"d = {dd * 1e3:g} mm, h = 1 m: zhang_1961 vs Soulsby–Whitehouse as mean "
                                   "velocity (Eq. 31)", zh, sw, "m/s", REPORT + ", Fig. 38",
                                   "independent constructions of the same threshold"))
    return rows
