"""`damcrack assess`: the default scenario end to end, the report's content, caching, and the
verdict flipping the right way on the examples (steps shared through one cache folder)."""
import json
import re
import shutil
from pathlib import Path

import pytest

from damcrack.cli import main

EX = Path(__file__).parent.parent / "examples"
# one worker runs the module (pytest-xdist's loadgroup), so the examples find the default's cache
pytestmark = pytest.mark.xdist_group("assess")


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    return tmp_path_factory.mktemp("assess")


def test_default_assessment_and_report(shared):
    out = shared / "default"
    assert main(["assess", "--out", str(out), "--json", str(shared / "a.json"), "--quiet"]) == 0
    sm = json.loads((shared / "a.json").read_text())
    html = (out / "report.html").read_text()
    assert sm["verdict"] in ("self-sealing", "marginal", "progressive erosion")
    assert re.search(r'id="verdict">([^<]+)<', html).group(1) == sm["verdict"]
    assert html.count("data:image/png;base64,") >= 7  # heads before/after, leak, crack, fines, budget, front, filters
    shown = float(re.search(r'id="retained">([0-9.]+)<', html).group(1))
    assert shown == pytest.approx(sm["retained_fraction"], abs=1e-4)
    assert sm["fines_mass_balance_relative_error"] <= 1e-10
    for sub in ("seepage_before/seepage.nc", "seepage_after/seepage.vtu", "fines/fines.nc", "crack/crack_growth.nc",
                "filters/criteria.json", "assessment.json"):
        assert (out / sub).exists(), sub
    assert sm["verdict"] == "self-sealing"  # the default: a 1 mm crack below τc, a sand filter that meets the criteria
    # a re-run reuses every step
    assert main(["assess", "--out", str(out), "--json", str(shared / "b.json"), "--quiet"]) == 0
    again = json.loads((shared / "b.json").read_text())
    assert set(again["cache_hits"]) == {"seepage_before", "seepage_after", "crack", "fines"}
    assert again["verdict"] == sm["verdict"]


@pytest.mark.parametrize("name,expected,days", [
    ("assess_inadequate_filter", "progressive erosion", 5), ("assess_well_filtered", "self-sealing", 5),
    # the examples as shipped (20 days of fines): the full suite
    pytest.param("assess_inadequate_filter", "progressive erosion", None, marks=pytest.mark.slow),
    pytest.param("assess_well_filtered", "self-sealing", None, marks=pytest.mark.slow)])
def test_verdict_flips_on_examples(shared, name, expected, days):
    """The verdict flips the right way on the examples; the quick suite runs them with 5 days of
    fines instead of 20 (the same verdicts, 2026-12-17), next to a copy of their gradations."""
    out = shared / f"{name}_{days}"
    cache = shared / "default" / ".cache"
    if cache.exists():  # the section is the default one: reuse its seepage steps
        shutil.copytree(cache, out / ".cache", dirs_exist_ok=True)
    scenario = EX / f"{name}.toml"
    if days is not None:
        text = scenario.read_text()
        assert text.count("duration_s = 1728000.0") == 1
        scenario = shared / f"{name}_{days}d.toml"
        scenario.write_text(text.replace("duration_s = 1728000.0", f"duration_s = {days * 86400.0}"))
        shutil.copytree(EX / "gradations", shared / "gradations", dirs_exist_ok=True)
    assert main(["assess", str(scenario), "--out", str(out), "--json", str(shared / f"{name}.json"),
                 "--quiet"]) == 0
    sm = json.loads((shared / f"{name}.json").read_text())
    assert sm["verdict"] == expected, sm["criteria"]


def test_write_default_and_bad_input(tmp_path, capsys):
    f = tmp_path / "scn.toml"
    assert main(["assess", "--write-default", str(f)]) == 0
    from damcrack.scenario import load_assess_scenario

    assert load_assess_scenario(f).title.startswith("Default")
    f.write_text(f.read_text().replace("[verdict]", "[verdict]\nretained_sealng = 0.9"))
    assert main(["assess", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "retained_sealng" in capsys.readouterr().err
