"""Particle-size distributions (gradation curves): reading, checking, D_x, indices, regrading.

Conventions (stated because results depend on them):

* Sizes are stored in metres (SI); files and reports use millimetres, as laboratories do.
* D_x is interpolated **linearly in percent passing and logarithmically in size** between
  measured points — the convention of the USACE RMC filter toolboxes and of NRCS NEH 633 ch. 26.
  No extrapolation: a D_x outside the measured range raises an error naming the curve.
* Fines content = percent passing 0.075 mm (No. 200); gravel > 4.75 mm (No. 4); sand between
  (ASTM D2487). Cu = D60/D10, Cc = D30²/(D10 D60).
* Broadly graded (ASTM D2487 "well graded", as the RMC toolbox uses it): 1 ≤ Cc ≤ 3 and Cu ≥ 6
  (sands) or Cu ≥ 4 (gravels).
* Regrading (Sherard & Dunnigan 1989; FEMA 2011; RMC toolbox, Base Gradation):
  1. a gap-graded soil is regraded on the missing size;
  2. a soil with nothing coarser than 4.75 mm is not regraded;
  3. otherwise regrade to 100 % passing 4.75 mm, P′ = 100 P/P(4.75 mm), **unless** the fines
     content is below 15 % and the soil is not broadly graded.
  Gap grading is detected as a stretch of at least a factor ``gap_ratio`` (default 3) in size over
  which the percent passing rises by less than ``gap_rise`` (default 2 points) — a judgment the
  RMC toolbox leaves to the user; ours can be overridden with ``gap_graded=`` / ``regrade_size_m=``.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError

NO4 = 4.75e-3
NO200 = 0.075e-3
SIZE_1_18MM = 1.18e-3

# ASTM E11 sieve designations -> opening in mm
SIEVES_MM = {
    "12 in": 300.0, "6 in": 150.0, "4 in": 100.0, "3 in": 75.0, "2 in": 50.0, "1.5 in": 37.5, "1 1/2 in": 37.5,
    "1 in": 25.0, "3/4 in": 19.0, "1/2 in": 12.5, "3/8 in": 9.5, "1/4 in": 6.3,
    "no. 3.5": 5.6, "no. 4": 4.75, "no. 5": 4.0, "no. 6": 3.35, "no. 7": 2.8, "no. 8": 2.36, "no. 10": 2.0,
    "no. 12": 1.7, "no. 14": 1.4, "no. 16": 1.18, "no. 18": 1.0, "no. 20": 0.85, "no. 25": 0.71, "no. 30": 0.6,
    "no. 35": 0.5, "no. 40": 0.425, "no. 45": 0.355, "no. 50": 0.3, "no. 60": 0.25, "no. 70": 0.212,
    "no. 80": 0.18, "no. 100": 0.15, "no. 120": 0.125, "no. 140": 0.106, "no. 170": 0.09, "no. 200": 0.075,
    "no. 230": 0.063, "no. 270": 0.053, "no. 325": 0.045, "no. 400": 0.038,
}


def sieve_size_mm(name: str) -> float:
    """Opening of an ASTM E11 sieve ("No. 200", "#4", "3/4 in", '3/4"')."""
    key = name.strip().lower().replace('"', " in").replace("inch", "in").replace("#", "no. ")
    key = re.sub(r"\s+", " ", key).replace("no ", "no. ").replace("no.", "no. ").replace("no.  ", "no. ").strip()
    key = re.sub(r"no\. ?", "no. ", key)
    if key in SIEVES_MM:
        return SIEVES_MM[key]
    raise InputError("sieve", f"unknown sieve designation {name!r}", "ASTM E11 names such as 'No. 200', '3/4 in'")


def packaged_dir():
    """The folder of the packaged gradation curves (``damcrack/data/gradations``)."""
    from importlib import resources

    return resources.files("damcrack").joinpath("data/gradations")


def packaged_curve_names() -> list[str]:
    """The packaged gradation curves, as ``builtin:NAME`` (readable by :meth:`Gradation.from_csv`)."""
    return sorted("builtin:" + g.name for g in packaged_dir().iterdir() if g.name.endswith(".csv"))


@dataclass
class Gradation:
    """A cumulative particle-size distribution: ``percent_passing`` at ``sizes_m`` (ascending)."""

    sizes_m: np.ndarray
    percent_passing: np.ndarray
    name: str = "soil"
    source: str = ""
    notes: list = field(default_factory=list)

    def __post_init__(self):
        s = np.asarray(self.sizes_m, dtype=float)
        p = np.asarray(self.percent_passing, dtype=float)
        where = self.source or self.name
        if s.ndim != 1 or s.shape != p.shape:
            raise InputError(where, "sizes and percent passing must be 1-D of equal length")
        if s.size < 3:
            raise InputError(where, f"needs at least 3 points, got {s.size}", "≥ 3 points")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(p))):
            raise InputError(where, "contains NaN or infinite values")
        if np.any(s <= 0):
            raise InputError(where, f"sizes must be > 0, got {s[s <= 0][0]!r}", "> 0")
        if np.any((p < 0) | (p > 100)):
            bad = p[(p < 0) | (p > 100)][0]
            raise InputError(where, f"percent passing must lie in 0–100, got {bad!r}", "0 ≤ P ≤ 100")
        order = np.argsort(s)
        s, p = s[order], p[order]
        if np.any(np.diff(s) == 0):
            raise InputError(where, f"size {s[np.argmax(np.diff(s) == 0)] * 1e3:g} mm appears twice")
        if np.any(np.diff(p) < -1e-9):
            k = int(np.argmax(np.diff(p) < -1e-9))
            raise InputError(where, f"percent passing must not decrease with size: {p[k]:g} % at {s[k] * 1e3:g} mm "
                             f"but {p[k + 1]:g} % at {s[k + 1] * 1e3:g} mm", "non-decreasing with size")
        self.sizes_m, self.percent_passing = s, p

    # --- reading ------------------------------------------------------------------------------
    @classmethod
    def from_csv(cls, path: str | Path, name: str | None = None) -> "Gradation":
        """Read a sieve analysis or a laser-diffraction table.

        Columns (header row; ``#`` lines are comments): a size column — ``size_mm``, ``size_um``
        or ``sieve`` (ASTM names) — and either ``percent_passing`` (cumulative) or
        ``percent_retained`` / ``volume_percent`` (differential, per class, e.g. a Malvern table;
        cumulated from the fine end, each class's upper size taken as its size). ``builtin:NAME``
        reads one of the packaged curves (``damcrack/data/gradations``).
        """
        if str(path).startswith("builtin:"):
            path = str(packaged_dir().joinpath(str(path).split(":", 1)[1]))
        p = Path(path)
        if not p.is_file():
            raise InputError("gradation", f"file not found: {p}",
                             f"a gradation CSV file, or one of {', '.join(packaged_curve_names())}")
        header, rows = None, []
        with open(p, newline="", encoding="utf-8") as fh:
            for lineno, line in enumerate(fh, start=1):
                s = line.strip()
                if not s or s.startswith("#"):
                    continue
                cells = [c.strip() for c in next(csv.reader([s]))]
                if header is None:
                    header = [c.lower() for c in cells]
                    continue
                rows.append((lineno, cells))
        if header is None:
            raise InputError(str(p), "empty file: no header row")
        size_col = next((c for c in ("size_mm", "size_um", "sieve") if c in header), None)
        val_col = next((c for c in ("percent_passing", "percent_retained", "volume_percent") if c in header), None)
        if size_col is None or val_col is None:
            raise InputError(str(p), f"missing columns: need one of size_mm/size_um/sieve and one of "
                             f"percent_passing/percent_retained/volume_percent; found {', '.join(header)}")
        if not rows:
            raise InputError(str(p), "no data rows")
        sizes, vals = [], []
        for lineno, cells in rows:
            if len(cells) != len(header):
                raise InputError(f"{p}:{lineno}", f"has {len(cells)} values, the header has {len(header)}")
            raw_s, raw_v = cells[header.index(size_col)], cells[header.index(val_col)]
            try:
                if size_col == "sieve":
                    sz = sieve_size_mm(raw_s) * 1e-3
                else:
                    sz = float(raw_s) * (1e-3 if size_col == "size_mm" else 1e-6)
            except InputError:
                raise InputError(f"{p}:{lineno}", f"unknown sieve {raw_s!r}",
                                 "ASTM E11 names such as 'No. 200', '3/4 in'") from None
            except ValueError:
                raise InputError(f"{p}:{lineno}", f"size {raw_s!r} is not a number") from None
            try:
                v = float(raw_v)
            except ValueError:
                raise InputError(f"{p}:{lineno}", f"{val_col} {raw_v!r} is not a number") from None
            if not (math.isfinite(sz) and sz > 0):
                raise InputError(f"{p}:{lineno}", f"size {raw_s!r} must be > 0", "> 0")
            if not (0.0 <= v <= 100.0):
                raise InputError(f"{p}:{lineno}", f"{val_col} {raw_v!r} outside 0–100", "0–100")
            sizes.append(sz)
            vals.append(v)
        sizes, vals = np.array(sizes), np.array(vals)
        if val_col != "percent_passing":
            order = np.argsort(sizes)
            sizes, vals = sizes[order], vals[order]
            total = vals.sum()
            if total <= 0:
                raise InputError(str(p), f"{val_col} sums to zero")
            vals = np.cumsum(vals) * 100.0 / total
        return cls(sizes, vals, name or p.stem, str(p))

    @classmethod
    def lognormal(cls, d50_m: float, geometric_std: float, name: str = "lognormal", points: int = 41):
        """P(d) = 100 Φ(ln(d/D50)/ln σg) sampled over ±3.5 σ (a parametric curve)."""
        from scipy.stats import norm

        if not (d50_m > 0 and geometric_std > 1):
            raise InputError("lognormal", "needs d50 > 0 and geometric standard deviation > 1")
        z = np.linspace(-3.5, 3.5, points)
        return cls(d50_m * geometric_std**z, 100 * norm.cdf(z), name, f"lognormal D50 = {d50_m * 1e3:g} mm, σg = {geometric_std:g}")

    @classmethod
    def talbot(cls, d_max_m: float, exponent: float, d_min_m: float, name: str = "talbot", points: int = 41):
        """Fuller–Talbot curve P = 100 (d/D_max)^n down to d_min."""
        if not (0 < d_min_m < d_max_m and 0 < exponent < 2):
            raise InputError("talbot", "needs 0 < d_min < d_max and 0 < n < 2")
        d = np.geomspace(d_min_m, d_max_m, points)
        return cls(d, 100 * (d / d_max_m) ** exponent, name, f"Talbot D_max = {d_max_m * 1e3:g} mm, n = {exponent:g}")

    # --- interpolation ------------------------------------------------------------------------
    def percent_finer(self, size_m):
        """Percent passing at ``size_m`` (log-size interpolation; 0 below, 100 above the data
        only where the curve itself reaches 0 or 100 there — otherwise the end value)."""
        x = np.log(np.asarray(size_m, float))
        return np.interp(x, np.log(self.sizes_m), self.percent_passing)

    def d(self, percent: float) -> float:
        """D_x [m]: size at ``percent`` passing, linear in percent, logarithmic in size."""
        p = self.percent_passing
        if not (0 <= percent <= 100):
            raise InputError("percent", f"{percent!r} outside 0–100")
        if percent < p[0] - 1e-12 or percent > p[-1] + 1e-12:
            raise InputError(self.name, f"D{percent:g} is outside the measured curve ({p[0]:g}–{p[-1]:g} % passing "
                             f"between {self.sizes_m[0] * 1e3:g} and {self.sizes_m[-1] * 1e3:g} mm): extend the test "
                             "(e.g. a hydrometer for the fines)")
        # first segment whose upper end reaches the percent: the finest size with that passing
        k = int(np.searchsorted(p, percent, side="left"))
        if k == 0:
            return float(self.sizes_m[0])
        p0, p1 = p[k - 1], p[k]
        if p1 == p0:
            return float(self.sizes_m[k - 1])
        f = (percent - p0) / (p1 - p0)
        return float(math.exp(math.log(self.sizes_m[k - 1]) + f * (math.log(self.sizes_m[k]) - math.log(self.sizes_m[k - 1]))))

    def d_or_none(self, percent: float):
        try:
            return self.d(percent)
        except InputError:
            return None

    # --- indices ------------------------------------------------------------------------------
    @property
    def fines_content(self) -> float:
        """Percent passing 0.075 mm; an error if the curve stops above 0.075 mm with soil still passing."""
        if self.sizes_m[0] <= NO200 or self.percent_passing[0] == 0.0:
            return float(self.percent_finer(NO200)) if self.sizes_m[0] <= NO200 else 0.0
        raise InputError(self.name, f"the finest size {self.sizes_m[0] * 1e3:g} mm is above 0.075 mm with "
                         f"{self.percent_passing[0]:g} % still passing: the fines content is unknown")

    @property
    def gravel_percent(self) -> float:
        """Percent coarser than 4.75 mm (if the curve stops short of 100 % below 4.75 mm, the
        unmeasured remainder is counted as gravel: the conservative choice for regrading)."""
        if self.sizes_m[-1] >= NO4:
            return 100.0 - float(self.percent_finer(NO4))
        return 100.0 - float(self.percent_passing[-1])

    @property
    def has_gravel(self) -> bool:
        return self.gravel_percent > 1e-9

    @property
    def sand_percent(self) -> float:
        return 100.0 - self.gravel_percent - self.fines_content

    def uniformity(self):
        d10, d60 = self.d_or_none(10), self.d_or_none(60)
        return None if d10 is None or d60 is None else d60 / d10

    def curvature(self):
        d10, d30, d60 = self.d_or_none(10), self.d_or_none(30), self.d_or_none(60)
        return None if None in (d10, d30, d60) else d30**2 / (d10 * d60)

    def broadly_graded(self) -> bool | None:
        """ASTM D2487 well graded: 1 ≤ Cc ≤ 3 and Cu ≥ 4 (gravel) / ≥ 6 (sand); None if Cu or Cc unknown."""
        cu, cc = self.uniformity(), self.curvature()
        if cu is None or cc is None:
            return None
        gravelly = self.gravel_percent > self.sand_percent
        return bool(1.0 <= cc <= 3.0 and cu >= (4.0 if gravelly else 6.0))

    def gap(self, gap_ratio: float = 3.0, gap_rise: float = 2.0):
        """(lower, upper) size of the widest stretch with < ``gap_rise`` points of rise over at least a
        factor ``gap_ratio`` in size, inside 5–95 % passing; None if there is none."""
        s, p = self.sizes_m, self.percent_passing
        best = None
        for i in range(len(s) - 1):
            if not (5.0 <= p[i] <= 95.0):
                continue
            for j in range(i + 1, len(s)):
                if p[j] - p[i] >= gap_rise:
                    break
                if s[j] / s[i] >= gap_ratio and (best is None or s[j] / s[i] > best[1] / best[0]):
                    best = (float(s[i]), float(s[j]))
        return best

    def regrade(self, size_m: float, name: str | None = None) -> "Gradation":
        """P′ = 100 P/P(size) for sizes ≤ size (the curve truncated at ``size`` and rescaled)."""
        ps = float(self.percent_finer(size_m))
        if ps <= 0:
            raise InputError(self.name, f"nothing passes {size_m * 1e3:g} mm: cannot regrade on it")
        keep = self.sizes_m < size_m * (1 - 1e-12)
        sizes = np.append(self.sizes_m[keep], size_m)
        perc = np.append(self.percent_passing[keep], ps) * 100.0 / ps
        return Gradation(sizes, np.minimum(perc, 100.0), name or f"{self.name} (regraded on {size_m * 1e3:g} mm)",
                         self.source, [f"regraded on {size_m * 1e3:g} mm: P' = 100 P / {ps:.4g}"])

    def regrading_decision(self, gap_graded: bool | None = None, regrade_size_m: float | None = None,
                           gap_ratio: float = 3.0, gap_rise: float = 2.0) -> tuple[float | None, str]:
        """The regrading rule of the module docstring: (size to regrade on or None, reason)."""
        if regrade_size_m is not None:
            return regrade_size_m, f"regraded on {regrade_size_m * 1e3:g} mm as instructed"
        gap = self.gap(gap_ratio, gap_rise) if gap_graded is None else None
        if gap_graded or gap is not None:
            if gap is None:
                gap = self.gap(gap_ratio, gap_rise)
            if gap is None:
                raise InputError("gap_graded", f"{self.name}: declared gap graded but no gap found; give regrade_size_m")
            return gap[1], (f"gap graded between {gap[0] * 1e3:g} and {gap[1] * 1e3:g} mm: regraded on the missing "
                            f"size {gap[1] * 1e3:g} mm")
        if not self.has_gravel:
            return None, "no particles coarser than 4.75 mm: not regraded"
        fc = self.fines_content
        broad = self.broadly_graded()
        if fc < 15.0 and broad is False:
            return None, f"gravel present but fines {fc:.1f} % < 15 % and not broadly graded: not regraded"
        why = "broadly graded" if broad else ("fines ≥ 15 %" if fc >= 15 else "broad grading unknown (Cu/Cc undefined)")
        return NO4, f"particles coarser than 4.75 mm and {why}: regraded on the No. 4 sieve (4.75 mm)"

    def regraded(self, **kw) -> tuple["Gradation", str]:
        size, why = self.regrading_decision(**kw)
        return (self if size is None else self.regrade(size)), why

    def summary(self) -> dict:
        def mm(v):
            return None if v is None else v * 1e3

        out = {"name": self.name, "source": self.source,
               "D10_mm": mm(self.d_or_none(10)), "D15_mm": mm(self.d_or_none(15)), "D30_mm": mm(self.d_or_none(30)),
               "D50_mm": mm(self.d_or_none(50)), "D60_mm": mm(self.d_or_none(60)), "D85_mm": mm(self.d_or_none(85)),
               "D90_mm": mm(self.d_or_none(90)), "D95_mm": mm(self.d_or_none(95)),
               "Cu": self.uniformity(), "Cc": self.curvature(), "broadly_graded": self.broadly_graded()}
        try:
            out.update({"fines_percent": self.fines_content, "sand_percent": self.sand_percent,
                        "gravel_percent": self.gravel_percent})
        except InputError as exc:
            out["fines_percent"] = None
            out["note"] = str(exc)
        return out


def read_band(paths: list[str | Path]) -> list[Gradation]:
    """Several curves for one material (finest, average, coarsest of a band)."""
    if not paths:
        raise InputError("gradation", "no curve given")
    return [Gradation.from_csv(p) for p in paths]


def finest(curves: list[Gradation], percent: float) -> Gradation:
    """The curve with the smallest D_percent (the finest of a band at that percent)."""
    return min(curves, key=lambda g: g.d(percent))


def coarsest(curves: list[Gradation], percent: float) -> Gradation:
    return max(curves, key=lambda g: g.d(percent))
