"""Registry of validation cases (Dedalus-style: cases register themselves)."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Callable


@dataclass
class Row:
    case: str
    quantity: str
    computed: float
    reference: float
    unit: str
    tolerance: str
    passed: bool
    source: str
    note: str = ""
    kind: str = "check"  # "check": pass/fail; "comparison": against an approximate reference, reported only


@dataclass
class Case:
    name: str
    fn: Callable[[], list[Row]]
    quick: bool
    known_miss: str | None = None  # why a check of this case is known to fail (tests expect the failure)


CASES: dict[str, Case] = {}


def case(name: str, quick: bool = True, known_miss: str | None = None):
    def deco(fn):
        CASES[name] = Case(name, fn, quick, known_miss)
        return fn

    return deco


def relative_row(case_name, quantity, computed, reference, unit, rtol, source, note="") -> Row:
    err = abs(computed - reference) / max(abs(reference), 1e-300)
    return Row(case_name, quantity, float(computed), float(reference), unit, f"relative {rtol:g}",
               bool(math.isfinite(err) and err <= rtol), source, note or f"relative error {err:.2e}")


def comparison_row(case_name, quantity, computed, reference, unit, source, note="") -> Row:
    """A row against an approximate closed form or a partly specified reference: the difference is
    reported, not judged (``passed`` is True, ``kind`` is "comparison")."""
    diff = (computed - reference) / max(abs(reference), 1e-300)
    return Row(case_name, quantity, float(computed), float(reference), unit, "comparison only", True, source,
               f"difference {diff:+.1%}" + (f"; {note}" if note else ""), kind="comparison")


def select_cases(quick: bool = False, only: str | None = None, exact: bool = False) -> list[str]:
    """The ids of the registered cases ``run_cases`` would run (``only``: those whose id starts
    with it, or equals it when ``exact``); none matching ``only`` is an InputError naming the
    nearest ids."""
    names = [n for n, c in CASES.items() if (not quick or c.quick)
             and (only is None or (n == only if exact else n.startswith(only)))]
    if only is not None and not names:
        from ..errors import InputError

        pool = [n for n, c in CASES.items() if not quick or c.quick]
        groups = sorted({n.split(".")[0] for n in pool})
        near = [n for n in pool if n.startswith(only.split(".")[0] + ".")]
        allowed = ", ".join(near) if near else "a prefix of a case id: " + ", ".join(groups)
        raise InputError("--only", f"no {'quick ' if quick else ''}validation case id "
                                   f"{'is' if exact else 'starts with'} {only!r}", allowed)
    return names


def run_cases(quick: bool = False, only: str | None = None, progress: bool = False, exact: bool = False) -> list[dict]:
    """Run the registered cases (``only``: those whose id starts with it, or equals it when
    ``exact``) and return their rows as dicts."""
    rows = []
    for n in select_cases(quick, only, exact):
        t0 = time.perf_counter()
        try:
            out = CASES[n].fn()
        except Exception as exc:  # a crashing case is a failed row, not a crashed table
            out = [Row(n, "case ran", float("nan"), float("nan"), "", "runs", False, "", f"error: {exc}")]
        for r in out:
            d = asdict(r)
            d["seconds"] = time.perf_counter() - t0
            rows.append(d)
        if progress:
            ok = all(r.passed for r in out)
            print(f"{'PASS' if ok else 'FAIL'} {n} ({time.perf_counter() - t0:.1f} s)")
    return rows


def to_markdown(rows: list[dict]) -> str:
    head = "| case | quantity | computed | reference | unit | tolerance | passed | source | note |\n"
    head += "|---|---|---|---|---|---|---|---|---|\n"

    def f(v):
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    def cell(v):  # a pipe in a quantity (|E - E0|) would end the cell
        return f(v).replace("|", "\\|")

    body = "".join(
        "| " + " | ".join(cell(r[k]) for k in ("case", "quantity", "computed", "reference", "unit", "tolerance"))
        + f" | {_verdict(r)} | {cell(r['source'])} | {cell(r['note'])} |\n" for r in rows)
    checks = [r for r in rows if r.get("kind", "check") == "check"]
    n_pass = sum(r["passed"] for r in checks)
    return (f"# damcrack validation\n\n{n_pass} of {len(checks)} checks pass; "
            f"{len(rows) - len(checks)} comparison rows (approximate references, not judged).\n\n" + head + body)


def _verdict(r: dict) -> str:
    if r.get("kind", "check") == "comparison":
        return "comparison"
    return "yes" if r["passed"] else "**no**"
