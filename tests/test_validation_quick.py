"""Each registered quick validation case is a test: its rows must pass (references in the table).

A case registered with ``known_miss`` is an honest miss that the validation table reports as
failed; its test is a strict xfail, so it turns red the day the miss is fixed (or explained)
and the registration must be updated."""
import pytest

from damcrack.validation import CASES, run_cases


def _params(quick: bool):
    out = []
    for n, c in CASES.items():
        if c.quick != quick:
            continue
        marks = [pytest.mark.xfail(reason=c.known_miss, strict=True)] if c.known_miss else []
        if not quick:
            marks.append(pytest.mark.slow)
        out.append(pytest.param(n, marks=marks))
    return out


@pytest.mark.parametrize("name", _params(True))
def test_quick_case(name):
    rows = run_cases(only=name, exact=True)
    assert rows, name
    failed = [r for r in rows if not r["passed"]]
    assert not failed, failed


@pytest.mark.parametrize("name", _params(False))
def test_slow_case(name):
    rows = run_cases(only=name, exact=True)
    assert all(r["passed"] for r in rows), rows


def test_markdown_escapes_pipes_in_cells():
    from damcrack.validation.registry import to_markdown

    row = {"case": "x.y", "quantity": "largest |E - E0| / E0", "computed": 1e-7, "reference": 0.0, "unit": "-",
           "tolerance": "below 1e-6", "passed": True, "source": "2|ln e|", "note": ""}
    line = [ln for ln in to_markdown([row]).splitlines() if ln.startswith("| x.y")][0]
    assert line.replace("\\|", "").count("|") == 10  # nine cells, whatever the text holds
    assert "largest \\|E - E0\\| / E0" in line and "2\\|ln e\\|" in line


def test_every_case_says_what_it_checks_and_validate_lists_them(capsys):
    """`damcrack validate --list` is the verification manual's contents: every case has a
    docstring, and the list names each case with its subset without running any."""
    from damcrack.cli import main

    assert [n for n, c in CASES.items() if not (c.fn.__doc__ or "").strip()] == []
    assert main(["validate", "--list", "--only", "dem.beverloo"]) == 0
    out = capsys.readouterr().out
    assert "dem.beverloo_3d_fill" in out and "known miss" in out and "3 cases (0 quick)" in out
    assert main(["validate", "--list", "--only", "erosion.seed_table4"]) == 0
    assert "(Eq. 27) from its" in capsys.readouterr().out  # a sentence does not end at "Eq."
    assert main(["validate", "--list", "--quick"]) == 0
    assert f"{sum(c.quick for c in CASES.values())} cases" in capsys.readouterr().out
