"""Validation cases of the filter criteria and laboratory-test reduction (ids ``filters.*``)."""

from __future__ import annotations

import math

import numpy as np

from ..filters.constriction import constriction_size_distribution
from ..filters.criteria import (d15f_max_no_erosion, d15f_min_permeability, base_category, revetment_filter_limits,
                               riprap_bedding_limits)
from ..filters.labtest import clogged_layer_permeability, particle_velocities, trapping_efficiency
from ..filters.stability import kenney_lau, kezdi
from ..soils.gradation import NO4, Gradation
from .registry import Row, case, comparison_row, relative_row

MM = 1e-3
REPORT = "seed report (LLNL/ERDC)"

# Table 1: name -> (size range µm, D15 µm, D85 µm) (None: not given)
TABLE1 = {"SLG 40": ((40, 70), 40, 70), "SLG 300": ((300, 400), 325, 375), "SLG 1500": ((1300, 1700), 1300, 1700),
          "Quartz 100": ((100, 250), None, None), "Quartz 250": ((250, 500), None, None),
          "Quartz 500": ((500, 1000), None, None), "Quartz 1000": ((1000, 2000), None, None),
          "Silt 30": ((5, 57), 10, 42)}
# Table 2: (media, fines, printed D15/d85)
TABLE2 = [("SLG 1500", "SLG 40", "19"), ("SLG 1500", "SLG 300", "3.7"), ("SLG 300", "SLG 40", "4.6"),
          ("SLG 300", "Silt 30", "7.7"), ("Quartz 1000", "Quartz 250", "2.3"), ("Quartz 1000", "Quartz 100", "4.9"),
          ("Quartz 1000", "Silt 30", "26"), ("Quartz 500", "Quartz 100", "2.4"), ("Quartz 500", "Silt 30", "13"),
          ("Quartz 250", "Silt 30", "6.3"), ("Quartz 100", "Silt 30", "2.7")]


def table1_curve(name: str) -> Gradation:
    """A curve for a Table 1 material: through its D15 and D85 when given (0 % and 100 % at the
    range ends); log-uniform over the sieve range otherwise (an assumption: the table gives none)."""
    (lo, hi), d15, d85 = TABLE1[name]
    if d15 is None:
        return Gradation(np.geomspace(lo, hi, 5) * 1e-6, np.linspace(0, 100, 5), name, "log-uniform over the range")
    pts = [(d15, 15.0), (d85, 85.0)]
    pts.insert(0, (lo if lo < d15 else d15 / 1.0001, 0.0))
    pts.append((hi if hi > d85 else d85 * 1.0001, 100.0))
    return Gradation(np.array([p[0] for p in pts]) * 1e-6, [p[1] for p in pts], name, "Table 1 D15 and D85")


@case("filters.seed_table2_ratios")
def seed_table2():
    """The report's Table 2: D15/d85 ratios from the materials of its Table 1."""
    name = "filters.seed_table2_ratios"
    rows = []
    for media, fines, printed in TABLE2:
        m, f = table1_curve(media), table1_curve(fines)
        ratio = m.d(15) / f.d(85)
        tol = 1.0 if "." not in printed else 0.1  # one unit of the last printed digit
        q = f"D15 {media} / d85 {fines}"
        given = TABLE1[media][1] is not None and TABLE1[fines][2] is not None
        if not given:
            rows.append(comparison_row(name, q, ratio, float(printed), "1", f"{REPORT}, Tables 1–2",
                                       "Table 1 gives no D15 for quartz: log-uniform grading over the sieve range assumed"))
        elif abs(ratio - float(printed)) <= tol + 1e-9:
            rows.append(Row(name, q, ratio, float(printed), "1", f"absolute {tol:g} (one printed digit)", True,
                            f"{REPORT}, Tables 1–2 (D15, D85 from Table 1)"))
        else:
            rows.append(comparison_row(name, q, ratio, float(printed), "1", f"{REPORT}, Tables 1–2",
                                       f"report inconsistent: Table 1 gives D15 = {TABLE1[media][1]} µm and d85 = "
                                       f"{TABLE1[fines][2]} µm, ratio {ratio:.2f}, Table 2 prints {printed}"))
    return rows


@case("filters.category_continuity")
def category_continuity():
    """No-erosion criterion: D15F max continuous at the base-soil category boundaries, its floors,
    and a regrading that moves a soil's category."""
    name = "filters.category_continuity"
    src = "NRCS NEH 633 ch. 26 (2017) / FEMA (2011) no-erosion criterion"
    rows = []
    eps = 1e-9
    worst40 = worst15 = 0.0
    for d85 in np.geomspace(0.01, 2.0, 25) * MM:
        a = d15f_max_no_erosion(d85, 40.0 - eps)[0]
        b = d15f_max_no_erosion(d85, 40.0)[0]
        worst40 = max(worst40, abs(a - b) / b)
        c = d15f_max_no_erosion(d85, 15.0 - eps)[0]
        d = d15f_max_no_erosion(d85, 15.0)[0]
        worst15 = max(worst15, abs(c - d) / d)
    rows.append(Row(name, "max relative jump of D15F max at 40 % fines (cat. 2|3), d85B 0.01–2 mm", worst40, 0.0, "1",
                    "absolute 1e-8", worst40 <= 1e-8, src))
    rows.append(Row(name, "max relative jump of D15F max at 15 % fines (cat. 3|4), d85B 0.01–2 mm", worst15, 0.0, "1",
                    "absolute 1e-8", worst15 <= 1e-8, src))
    rows.append(relative_row(name, "floor: 9·d85B < 0.2 mm → 0.2 mm (d85B = 0.01 mm, 90 % fines)",
                             d15f_max_no_erosion(0.01 * MM, 90.0)[0] / MM, 0.2, "mm", 1e-12, src))
    rows.append(relative_row(name, "floor: 5·D15B < 0.1 mm → 0.1 mm (D15B = 0.01 mm)",
                             d15f_min_permeability(0.01 * MM) / MM, 0.1, "mm", 1e-12, src))
    rows.append(relative_row(name, "category 1: 9·d85B at d85B = 0.05 mm", d15f_max_no_erosion(0.05 * MM, 90.0)[0] / MM,
                             0.45, "mm", 1e-12, src))
    rows.append(comparison_row(name, "step at 85 % fines: 9·d85B with d85B = 0.075 mm vs 0.7 mm",
                               d15f_max_no_erosion(0.075 * MM, 85.0 + eps)[0] / MM, 0.7, "mm", src,
                               "the published rules step here (d85B ≈ 0.075 mm at 85 % fines)"))
    rows.append(comparison_row(name, "dispersive soils: step at 40 % fines (cat. 2 0.5 mm vs cat. 3)",
                               d15f_max_no_erosion(0.3 * MM, 40.0, dispersive=True)[0] / MM,
                               d15f_max_no_erosion(0.3 * MM, 40.0 - eps, dispersive=True)[0] / MM, "mm", src,
                               "category 3 has no dispersive variant in the rules"))
    # regrading moves a gravelly clayey sand from category 3 to category 2
    g = Gradation(np.array([0.002, 0.075, 0.425, 2.0, 4.75, 19.0, 37.5]) * MM, [12, 30, 42, 52, 60, 85, 100], "gravelly SC")
    r, why = g.regraded()
    rows.append(Row(name, "category before regrading (30 % fines)", base_category(g.fines_content), 3, "1", "exact",
                    base_category(g.fines_content) == 3, src))
    rows.append(Row(name, "category after regrading on No. 4 (fines 100·30/60 = 50 %)", base_category(r.fines_content), 2,
                    "1", "exact", base_category(r.fines_content) == 2 and abs(r.fines_content - 50.0) < 1e-9,
                    "Sherard & Dunnigan (1989) regrading P' = 100 P/P(4.75 mm)", why))
    rows.append(relative_row(name, "regraded percent at 0.425 mm: 100·42/60", float(r.percent_finer(0.425 * MM)), 70.0, "%",
                             1e-12, "regrading P' = 100 P/P(4.75 mm)"))
    rows.append(Row(name, "regraded curve ends at 100 % on 4.75 mm", float(r.percent_finer(NO4)), 100.0, "%", "exact",
                    float(r.percent_finer(NO4)) == 100.0, "regrading"))
    return rows


@case("filters.seed_table8")
def seed_table8():
    """The report's Table 8: clogged- and clean-layer permeabilities from its inputs (Eqs. 65-73)."""
    name = "filters.seed_table8"
    src = f"{REPORT}, Table 8 and Eqs. 65–73; μ = 1e-3 Pa s, ρ = 1000 kg/m³ (Table 7)"
    e = clogged_layer_permeability(0.005, 0.001, 0.5, 0.1, 0.012, 0.20)
    s = clogged_layer_permeability(0.008, 0.004, 0.5, 0.2, 0.012, 0.015)
    cm2 = 1e4
    rows = [Row(name, "experiment: clean-layer permeability k0", e.clean_permeability_m2 * cm2, 1.0e-5, "cm²",
                "absolute 1e-6 (one printed digit)", abs(e.clean_permeability_m2 * cm2 - 1.0e-5) <= 1e-6, src),
            Row(name, "simulation: clean-layer permeability k0", s.clean_permeability_m2 * cm2, 1.6e-5, "cm²",
                "absolute 1e-6 (one printed digit)", abs(s.clean_permeability_m2 * cm2 - 1.6e-5) <= 1e-6, src),
            comparison_row(name, "experiment: clogged-layer permeability kε (Eq. 72)", e.clogged_permeability_m2 * cm2,
                           8.07e-6, "cm²", src,
                           "report inconsistent: with the flow falling 5× under constant head, the 1.2 cm clogged layer "
                           "must carry 81 % of the head; kε = 8.07e-6 cm² would lower the flow by only 1.5 %"),
            comparison_row(name, "simulation: clogged-layer permeability kε (Eq. 73)", s.clogged_permeability_m2 * cm2,
                           8.01e-6, "cm²", src, "report's value not reproduced from its own inputs"),
            relative_row(name, "experiment: kε from the gradients (Eq. 72) vs from the flow drop alone",
                         e.consistency_ratio, 1.0, "1", 1e-9, "two layers in series (Darcy)",
                         "the experiment's final gradient and flow drop are mutually consistent"),
            comparison_row(name, "simulation: kε from the gradients vs from the flow drop alone", s.consistency_ratio, 1.0,
                           "1", "two layers in series (Darcy)", "the simulation's final gradient 0.2 is 2 % off the flow drop")]
    return rows


@case("filters.worked_example_anderson_1968")
def worked_example():
    """Filter under riprap: base D15 = 0.17, D50 = 0.5, D85 = 1.5 mm → 0.85 < D15F < 6.8 mm, D50F < 20 mm."""
    name = "filters.worked_example_anderson_1968"
    base = Gradation(np.array([0.05, 0.17, 0.5, 1.5, 4.0]) * MM, [0, 15, 50, 85, 100], "sand base")
    lim = revetment_filter_limits(base)
    src = ("Anderson, Paintal & Davenport (1968) worked example, reproduced in a US coastal-hydraulics manual "
           "(base D15 0.17, D50 0.5, D85 1.5 mm)")
    return [relative_row(name, "D15F min = 5·D15B", lim["D15F_min_m"] / MM, 0.85, "mm", 1e-9, src),
            relative_row(name, "D15F max from 40·D15B", lim["D15F_max_from_D15B_m"] / MM, 6.8, "mm", 1e-9, src),
            relative_row(name, "D15F max from 5·D85B", lim["D15F_max_from_D85B_m"] / MM, 7.5, "mm", 1e-9, src),
            relative_row(name, "D15F max (governing)", lim["D15F_max_m"] / MM, 6.8, "mm", 1e-9, src),
            relative_row(name, "D50F max = 40·D50B", lim["D50F_max_m"] / MM, 20.0, "mm", 1e-9, src),
            *_anderson_riprap_rows(name, base)]


def _anderson_riprap_rows(name, base):
    """Second part of the example: the bedding filter must also hold against riprap of D15 = 100,
    D50 = 200, D85 = 400 mm (the manual's Table 6.5): D50F ≥ 5 mm, 2.5 ≤ D15F ≤ 20 mm."""
    riprap = Gradation(np.array([50.0, 100.0, 200.0, 400.0, 600.0]) * MM, [0, 15, 50, 85, 100], "riprap")
    lim = riprap_bedding_limits(base, riprap)
    src = ("Anderson, Paintal & Davenport (1968) worked example, filter against the riprap (riprap D15 100, D50 200, "
           "D85 400 mm), reproduced in a US coastal-hydraulics manual")
    rows = [relative_row(name, "riprap side: D50F min = D50R/40", lim["from_riprap"]["D50F_min_m"] / MM, 5.0, "mm",
                         1e-9, src),
            relative_row(name, "riprap side: D15F min = D15R/40", lim["from_riprap"]["D15F_min_m"] / MM, 2.5, "mm",
                         1e-9, src),
            relative_row(name, "riprap side: D15F max = D15R/5", lim["from_riprap"]["D15F_max_m"] / MM, 20.0, "mm",
                         1e-9, src)]
    # the band the two sides leave: D15F from max(0.85, 2.5) to min(6.8, 7.5, 20) mm
    rows.append(relative_row(name, "bedding band: D15F min (both sides)", lim["D15F_min_m"] / MM, 2.5, "mm", 1e-9,
                             "the example's limits combined by hand: max(0.85, 2.5) mm"))
    rows.append(relative_row(name, "bedding band: D15F max (both sides)", lim["D15F_max_m"] / MM, 6.8, "mm", 1e-9,
                             "the example's limits combined by hand: min(6.8, 7.5, 20) mm"))
    return rows


@case("filters.constriction_equal_spheres")
def constriction_equal():
    """Constriction sizes of equal spheres, dense and loose, against their closed forms (Indraratna
    et al. 2007 method)."""
    name = "filters.constriction_equal_spheres"
    g = Gradation(np.array([0.995, 1.0, 1.005]) * MM, [0, 50, 100], "uniform 1 mm")
    dense = constriction_size_distribution(g, 1.0).d(50) / MM
    loose = constriction_size_distribution(g, 0.0).d(50) / MM
    return [relative_row(name, "dense packing constriction of equal spheres / d", dense, 2 / math.sqrt(3) - 1, "1", 5e-3,
                         "inner Soddy circle of three touching equal discs: (2/√3 − 1) d (Locke et al. 2001 dense case)"),
            relative_row(name, "loose packing constriction of equal spheres / d", loose, math.sqrt(2) - 1, "1", 5e-3,
                         "gap of four touching equal discs in a square: (√2 − 1) d")]


@case("filters.internal_stability_talbot")
def stability_talbot():
    """Fuller–Talbot curves P = 100 (d/Dmax)^n: H/F = 4^n − 1 exactly (Kenney & Lau stable iff n ≥ 0.5)."""
    name = "filters.internal_stability_talbot"
    rows = []
    for n in (0.4, 0.5, 0.7):
        g = Gradation.talbot(20 * MM, n, 1e-7, points=801)
        r = kenney_lau(g)[0]
        rows.append(relative_row(name, f"Kenney & Lau min H/F, n = {n:g}", r, 4**n - 1, "1", 2e-3,
                                 "analytic: H/F = 4^n − 1 for a power-law curve"))
        kz, _ = kezdi(g)
        ps = 5.0
        s = 20 * MM * (ps / 100) ** (1 / n)
        analytic = 20 * MM * (0.85 * ps / 100 + 0.15) ** (1 / n) / (s * 0.85 ** (1 / n))
        rows.append(relative_row(name, f"Kézdi max D′15c/d′85f over 5–95 % splits, n = {n:g}", kz, analytic, "1", 1e-3,
                                 "analytic for a power law (worst split at 5 % finer)"))
    return rows


@case("filters.labtest_identities")
def labtest_identities():
    """Laboratory filter-test reduction: trapping efficiency (Eq. 1) and particle velocities from
    tracked positions (Eq. 3) against hand calculations."""
    name = "filters.labtest_identities"
    eta = trapping_efficiency([0.01, 0.01], [0.006, 0.0])
    tid, tm, u, v, sp = particle_velocities([1, 1, 1, 2, 2], [0, 0.1, 0.2, 0, 0.5], [0, 1e-3, 2e-3, 0, 0],
                                            [0, -2e-3, -4e-3, 0, -5e-3])
    return [relative_row(name, "η = (C_in − C_out)/C_in (Eq. 1), 0.01 → 0.006", float(eta[0]), 0.4, "1", 1e-12, "Eq. 1"),
            relative_row(name, "u = Δx/Δt (Eq. 3), track 1", float(u[0]), 0.01, "m/s", 1e-12, "Eq. 3"),
            relative_row(name, "speed of track 1", float(sp[0]), math.hypot(0.01, 0.02), "m/s", 1e-12, "Eq. 3"),
            relative_row(name, "v of track 2", float(v[-1]), -0.01, "m/s", 1e-12, "Eq. 3")]
