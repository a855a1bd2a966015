"""The live per-sample store of ``damcrack risk``: ``samples.zarr``, one row per sample.

Each finished sample is written as it arrives (chunks of one sample, so a write touches only that
sample's chunk files), and the store opens with ``xarray.open_zarr(path, consolidated=False)``
while the run is still going: ``verdict`` is -2 for a sample not finished yet, -1 for a failed one,
else the index into ``attrs["verdict_names"]``. The crash-safe record is the journal next to it
(``samples/NNNNN.json``, one atomic file per finished sample): ``--resume`` reads the journal and
rebuilds this store from it, so a kill during a chunk write loses nothing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

VERDICT_NAMES = ("self-sealing", "marginal", "progressive erosion")
FIELDS = ("capture", "retained_fraction", "washed_out_fraction", "time_to_breach_s", "leak_flow_end_m2_per_s",
          "seconds")


class SampleStore:
    def __init__(self, path: str | Path, n: int, paths: list[str], plan: dict):
        import zarr

        self.paths = list(paths)
        self.group = zarr.open_group(str(path), mode="w")
        self.group.attrs.update({"source": "damcrack risk", "plan": plan, "inputs": self.paths,
                                 "verdict_names": list(VERDICT_NAMES),
                                 "verdict_codes": "-2 not finished, -1 failed, else index into verdict_names"})

        def array(name, shape, chunks, dims, dtype="f8", fill=np.nan):
            return self.group.create_array(name, shape=shape, chunks=chunks, dtype=dtype, fill_value=fill,
                                           dimension_names=dims)

        self.inputs = array("inputs", (n, max(len(paths), 1)), (1, max(len(paths), 1)), ["sample", "input"])
        self.fields = {f: array(f, (n,), (1,), ["sample"]) for f in FIELDS}
        self.verdict = array("verdict", (n,), (1,), ["sample"], "i1", -2)

    def write(self, r: dict) -> None:
        i = int(r["index"])
        if self.paths:
            self.inputs[i] = np.array([r["inputs"][p] for p in self.paths], float)
        for f, arr in self.fields.items():
            v = r.get(f)
            arr[i] = np.nan if v is None else float(v)
        # the verdict last: a reader that sees it finished sees the sample's values
        self.verdict[i] = -1 if r.get("error") else VERDICT_NAMES.index(r["verdict"])
