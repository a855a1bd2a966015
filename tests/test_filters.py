"""Gradations, filter criteria, design band, lab-test reduction, and their CLI."""
import json
from pathlib import Path

import numpy as np
import pytest

from damcrack.cli import main
from damcrack.errors import InputError
from damcrack.filters.criteria import CRITERIA, FilterContext, check, d15f_max_no_erosion
from damcrack.filters.labtest import clogged_layer_permeability, hydraulic_conductivity, normalised_time
from damcrack.filters.stability import wan_fell_probability
from damcrack.soils.gradation import Gradation, sieve_size_mm

EX = Path(__file__).parent.parent / "examples" / "gradations"
GRADATIONS = sorted(EX.glob("*.csv"))


@pytest.mark.parametrize("path", GRADATIONS, ids=lambda p: p.stem)
def test_example_gradation_reads_and_checks(path, tmp_path):
    g = Gradation.from_csv(path)
    assert np.all(np.diff(g.sizes_m) > 0) and g.percent_passing[-1] <= 100
    sm = g.summary()
    assert sm["D85_mm"] is not None
    # every example runs through `filters check` against the sand filter band, and `filters design`
    rc = main(["filters", "check", "--base", str(path), "--filter", str(EX / "sand_filter_fine.csv"),
               "--filter", str(EX / "sand_filter_coarse.csv"), "--json", str(tmp_path / "c.json")])
    assert rc in (0, 1)
    out = json.loads((tmp_path / "c.json").read_text())
    assert {r["id"] for r in out["criteria"]} >= {"no_erosion", "permeability", "usbr_1955", "sherard_1984"}


def test_clay_core_against_sand_filter(tmp_path):
    """Category 1 clay (88 % fines, d85 0.065 mm): D15F max = 9 d85B = 0.586 mm; the sand filter passes."""
    assert main(["filters", "check", "--base", str(EX / "clay_core.csv"), "--filter", str(EX / "sand_filter_fine.csv"),
                 "--filter", str(EX / "sand_filter_coarse.csv"), "--json", str(tmp_path / "c.json"),
                 "--plot", str(tmp_path / "c.png")]) == 0
    rows = {r["id"]: r for r in json.loads((tmp_path / "c.json").read_text())["criteria"]}
    assert rows["no_erosion"]["limit"] == pytest.approx(9 * 0.06509, rel=2e-3)
    assert rows["no_erosion"]["passed"] and rows["permeability"]["passed"]
    assert rows["permeability"]["limit"] == pytest.approx(0.1)  # floor: D15B < 0.001 mm
    assert (tmp_path / "c.png").stat().st_size > 0


def test_gravel_shell_fails_as_filter_for_clay(tmp_path):
    assert main(["filters", "check", "--base", str(EX / "clay_core.csv"), "--filter", str(EX / "gravel_shell.csv"),
                 "--json", str(tmp_path / "c.json")]) == 1
    rows = {r["id"]: r for r in json.loads((tmp_path / "c.json").read_text())["criteria"]}
    assert rows["no_erosion"]["passed"] is False
    ff = [r for k, r in rows.items() if k.startswith("foster_fell")]
    assert ff and "erosion" in ff[0]["description"]


@pytest.mark.parametrize("name", list(CRITERIA))
def test_every_registered_criterion_runs(name):
    base = [Gradation.from_csv(EX / "silty_sand_hydrometer.csv")]
    filt = [Gradation.from_csv(EX / "sand_filter_fine.csv"), Gradation.from_csv(EX / "sand_filter_coarse.csv")]
    rows = CRITERIA[name].fn(FilterContext(base, filt))
    assert rows
    for r in rows:
        assert r.source and r.group
        if r.passed is not None:
            assert r.value is not None and np.isfinite(r.value)


def test_design_band(tmp_path):
    assert main(["filters", "design", "--base", str(EX / "clay_core.csv"), "--json", str(tmp_path / "d.json"),
                 "--plot", str(tmp_path / "d.png")]) == 0
    band = json.loads((tmp_path / "d.json").read_text())["band"]
    assert band["D15F_max_mm"] == pytest.approx(9 * 0.06509, rel=2e-3)
    assert band["D15F_max_mm"] / band["D15F_min_mm"] <= 5 + 1e-9
    assert band["coarse_limit_Cu"] <= 6 + 1e-6
    # a filter drawn on the band's coarse limit meets retention exactly; the band is feasible
    assert band["feasible"]


def test_lab_test_cli_and_identities(tmp_path):
    assert main(["filters", "labtest", "examples/filter_run.csv", "--json", str(tmp_path / "l.json"),
                 "--plot", str(tmp_path / "l.png")]) == 0
    sm = json.loads((tmp_path / "l.json").read_text())["summary"]
    assert sm["initial_conductivity_m_per_s"] == pytest.approx(1.25e-5 / (0.0025 * 0.10 / 0.20))
    assert 0 < sm["retained_fraction"] < 1
    assert float(hydraulic_conductivity(1e-6, 1e-2, 0.5, 0.5)) == pytest.approx(1e-4)
    assert normalised_time(4e-4, 2.25e-4, 1e-3, 2500.0) == pytest.approx(2500 * 4e-4 * 2.25e-4 / 1e-3)
    with pytest.raises(InputError):
        clogged_layer_permeability(0.005, 0.001, 0.5, 0.1, 0.3, 0.2)


def test_gradation_bad_input(tmp_path):
    def write(text):
        p = tmp_path / "g.csv"
        p.write_text(text)
        return p

    with pytest.raises(InputError, match="must not decrease"):
        Gradation.from_csv(write("size_mm,percent_passing\n0.1,20\n1,10\n5,100\n"))
    with pytest.raises(InputError, match=r"g\.csv:3"):
        Gradation.from_csv(write("size_mm,percent_passing\n0.1,20\n1,120\n5,100\n"))
    with pytest.raises(InputError, match=r"g\.csv:2.*No\. 999"):
        Gradation.from_csv(write("sieve,percent_passing\nNo. 999,20\nNo. 4,100\nNo. 200,5\n"))
    with pytest.raises(InputError, match="missing columns"):
        Gradation.from_csv(write("d,p\n1,2\n"))
    with pytest.raises(InputError, match="empty"):
        Gradation.from_csv(write(""))
    with pytest.raises(InputError, match="at least 3"):
        Gradation.from_csv(write("size_mm,percent_passing\n0.1,20\n1,100\n"))
    with pytest.raises(InputError, match="not a number"):
        Gradation.from_csv(write("size_mm,percent_passing\n0.1,x\n1,50\n2,100\n"))
    g = Gradation(np.array([0.1, 1.0, 10.0]) * 1e-3, [20, 60, 100], "g")
    with pytest.raises(InputError, match="D10 is outside"):
        g.d(10)
    assert sieve_size_mm("#200") == 0.075 and sieve_size_mm('3/4"') == 19.0
    assert main(["filters", "check", "--base", str(tmp_path / "missing.csv"), "--filter", str(EX / "gravel_shell.csv")]) == 2
    # the packaged curves by name, in every command that reads a gradation; a miss lists them
    assert Gradation.from_csv("builtin:clay_core.csv").fines_content > 50
    with pytest.raises(InputError, match="builtin:sand_filter_fine.csv"):
        Gradation.from_csv("builtin:nosuch.csv")
    assert main(["filters", "check", "--base", "builtin:clay_core.csv", "--filter", "builtin:sand_filter_fine.csv"]) == 0


def test_interpolation_convention():
    """D_x linear in percent and logarithmic in size between measured points."""
    g = Gradation(np.array([0.1, 1.0, 10.0]) * 1e-3, [0, 50, 100], "g")
    assert g.d(25) == pytest.approx(np.sqrt(0.1 * 1.0) * 1e-3)
    assert float(g.percent_finer(np.sqrt(10.0) * 1e-3)) == pytest.approx(75.0)


def test_laser_table_is_cumulated():
    g = Gradation.from_csv(EX / "loess_laser.csv")
    assert g.percent_passing[-1] == pytest.approx(100.0)
    assert g.percent_passing[0] == pytest.approx(3.0)


def test_wan_fell_probability_and_no_erosion_monotone():
    g = Gradation.lognormal(1e-3, 3.0)
    p, which, h1, h2 = wan_fell_probability(g)
    assert 0 <= p <= 1 and h1 > 1 and h2 > h1
    lims = [d15f_max_no_erosion(0.3e-3, a)[0] for a in np.linspace(0, 84, 50)]
    assert np.all(np.diff(lims) <= 1e-15)  # more fines, finer filter (cat. 4 → 2)
    ctx = FilterContext([g], [g])
    assert any(r.id == "no_erosion" for r in check(ctx))


def test_design_with_riprap_gives_the_anderson_bedding_band(tmp_path):
    """`filters design --riprap`: the bedding filter between the worked example's sand and riprap
    (Anderson, Paintal & Davenport 1968): 2.5 ≤ D15F ≤ 6.8 mm, 5 ≤ D50F ≤ 20 mm, D85F ≥ 20 mm."""
    out = tmp_path / "r.json"
    main(["filters", "design", "--base", str(EX / "sand_base_anderson.csv"), "--riprap", str(EX / "riprap.csv"),
          "--json", str(out)])
    bed = json.loads(out.read_text())["riprap_bedding"]
    assert bed["D15F_min_m"] == pytest.approx(2.5e-3, rel=1e-9)
    assert bed["D15F_max_m"] == pytest.approx(6.8e-3, rel=1e-9)
    assert bed["D50F_min_m"] == pytest.approx(5e-3, rel=1e-9)
    assert bed["D50F_max_m"] == pytest.approx(20e-3, rel=1e-9)
    assert bed["D85F_min_m"] == pytest.approx(20e-3, rel=1e-9)
    assert bed["feasible"]
    assert bed["from_base"]["D15F_min_m"] == pytest.approx(0.85e-3, rel=1e-9)
