"""`damcrack risk`: sampling, statistics, and a small end-to-end run on one local Dask worker."""
import json

import numpy as np
import pytest

from damcrack.errors import InputError
from damcrack.risk.run import summarise, wilson
from damcrack.risk.sampling import samples, set_parameter
from damcrack.scenario import load_assess_scenario


def test_sampling_is_deterministic_and_follows_the_distributions():
    scn = load_assess_scenario(None)
    a = samples(scn.uncertain, 400, "lhs", seed=7)
    b = samples(scn.uncertain, 400, "lhs", seed=7)
    assert np.array_equal(a, b)
    assert abs(a[:, 0].mean() - 4.0) < 0.05 and abs(a[:, 0].std() - 0.5) < 0.05  # normal(4, 0.5)
    assert a[:, 1].min() >= 0.001 and a[:, 1].max() <= 0.008  # uniform
    assert abs(a[:, 2].mean() - 2.0) < 0.1  # lognormal with mean 2
    s = samples(scn.uncertain, 64, "sobol", seed=1)
    assert s.shape == (64, 3)
    with pytest.raises(InputError):
        samples(scn.uncertain, 10, "grid")


def test_set_parameter_validates():
    scn = load_assess_scenario(None)
    set_parameter(scn, "crack.soil.erosion_rate_index", 3.3)
    assert scn.crack.soil.erosion_rate_index == 3.3
    set_parameter(scn, "fines.zones.filter.filter_coefficient_per_m", 7.0)
    assert scn.fines.zones["filter"].filter_coefficient_per_m == 7.0
    with pytest.raises(InputError, match="not allowed"):
        set_parameter(scn, "crack.conduit.initial_size_m", -1.0)
    with pytest.raises(InputError, match="no field"):
        set_parameter(scn, "crack.soil.nonsense", 1.0)


def test_statistics():
    lo, hi = wilson(0, 10)
    assert lo == 0.0 and 0.25 < hi < 0.35
    res = [{"index": i, "inputs": {"a": float(i)}, "verdict": "progressive erosion" if i > 5 else "self-sealing",
            "capture": 1.0 - i / 10, "error": None} for i in range(10)]
    res.append({"index": 10, "inputs": {"a": 3.0}, "verdict": None, "error": "boom"})
    sm = summarise(res, ["a"], bins=2)
    assert sm["failed"] == 1 and sm["failures"][0]["error"] == "boom"
    assert sm["verdict_probability"]["progressive erosion"]["probability"] == pytest.approx(0.4)
    assert sm["sensitivity"]["a"]["rank_correlation_with_capture"] == pytest.approx(-1.0)
    assert sm["fragility"]["bins"][0]["probability_of_progressive_erosion"] == 0.0
    json.dumps(sm, allow_nan=False)  # strict JSON


def test_risk_end_to_end(tmp_path):
    from damcrack.risk.run import run_risk

    scn = load_assess_scenario(None)
    scn.fines.duration_s = 3600.0
    scn.fines.output_interval_s = 3600.0
    sm = run_risk(scn, tmp_path / "r", 3, "lhs", 0, workers=1)
    assert sm["samples"] == 3 and sm["failed"] == 0, sm["failures"]
    assert sum(v["count"] for v in sm["verdict_probability"].values()) == 3
    assert (tmp_path / "r" / "risk_samples.nc").exists() and (tmp_path / "r" / "fragility.png").exists()
    # the live Zarr store holds every finished sample, with the journal's inputs and verdicts
    import xarray as xr

    from damcrack.risk.store import VERDICT_NAMES

    live = xr.open_zarr(tmp_path / "r" / "samples.zarr", consolidated=False).load()
    journal = [json.loads((tmp_path / "r" / "samples" / f"{i:05d}.json").read_text()) for i in range(3)]
    assert [VERDICT_NAMES[int(v)] for v in live["verdict"].values] == [r["verdict"] for r in journal]
    paths = live.attrs["inputs"]
    assert np.array_equal(live["inputs"].values, [[r["inputs"][p] for p in paths] for r in journal])
    assert np.allclose(live["retained_fraction"].values, [r["retained_fraction"] for r in journal])
    # resume: a finished sample is not recomputed
    f = tmp_path / "r" / "samples" / "00001.json"
    mtime = f.stat().st_mtime_ns
    (tmp_path / "r" / "samples" / "00002.json").unlink()
    sm2 = run_risk(scn, tmp_path / "r", 3, "lhs", 0, workers=1, resume=True)
    assert sm2["resumed_samples"] == 2 and f.stat().st_mtime_ns == mtime
    live = xr.open_zarr(tmp_path / "r" / "samples.zarr", consolidated=False).load()
    assert (live["verdict"].values >= 0).all()  # rebuilt from the journal, the rerun sample added
    with pytest.raises(InputError, match="drawn with"):
        run_risk(scn, tmp_path / "r", 4, "lhs", 0, workers=1, resume=True)
