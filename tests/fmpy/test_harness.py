"""The harness's results as an fmpy user reads them, and its speed next to an fmpy-driven run."""

import json
import os
import subprocess
import time

import numpy as np
from fmpy.util import read_csv

import master
from conftest import ROOT, _require


def test_harness_csv_reads_with_fmpy_and_matches_the_fmpy_master(ssp, tmp_path):
    exe = _require(os.path.join(ROOT, "target", "release", "aerial-arm"), "aerial-arm")
    scenario = os.path.join(ROOT, "scenarios", "case-study.toml")
    wall = time.perf_counter()
    done = subprocess.run([exe, "--quiet", "run", scenario, "--out", str(tmp_path)], capture_output=True, text=True)
    wall = time.perf_counter() - wall
    assert done.returncode == 0, done.stdout + done.stderr
    r = read_csv(str(tmp_path / "signals.csv"))
    assert r.dtype.names[0] == "time"
    assert len(r) == 15001
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["passed"] is True
    harness_loop = report["runs"][0]["wall_time"]
    # The same loop driven from fmpy (FMU2Slave over the SSP): same numbers, bit for bit.
    names, rows, fmpy_wall = master.run(ssp, stop_time=60.0)
    for k in (1, 2, 3):
        d = np.abs(rows[:, names.index(f"plant.p_e[{k}]")] - r[f"plant.p_e[{k}]"]).max()
        assert d <= 1e-9, f"p_e[{k}] differs by {d} m"
    print(
        f"60 s case study: harness loop {harness_loop:.3f} s (process {wall:.2f} s with both runs, "
        f"checks, plots), fmpy master loop {fmpy_wall:.2f} s: ratio {fmpy_wall / harness_loop:.1f}"
    )
