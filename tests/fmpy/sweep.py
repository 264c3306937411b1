"""A parameter sweep as fmpy users write it: fmpy.simulate_fmu in a loop (fmpy loads and unloads
the FMU's shared library on every run). Prints how much the process grows per run (resident set
size after warm-up runs, divided by the number of runs, the smaller of two halves of the runs):
what each load of the library loses.

Usage: python tests/fmpy/sweep.py [--runs 1000] [--warmup 50] [FMU ...]   (default: the four FMUs)
Exit status 1 when an FMU grows the process by more than --limit bytes per run (default 2048)."""

import argparse
import gc
import os
import shutil
import sys

import fmpy
from fmpy import extract

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
NAMES = ["AerialArmTrajectory", "AerialArmController", "AerialArmPlant", "AerialArmClosedLoop"]


def rss():
    """Resident set size of this process (bytes)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def growth_per_run(path, runs, warmup):
    # Extracted once, as a sweep over one FMU does (fmpy extracts to a temporary folder otherwise,
    # which costs Python memory unrelated to the FMU).
    unzipdir = extract(path)
    try:
        return _growth(unzipdir, runs, warmup)
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)


def _growth(unzipdir, runs, warmup):
    run = lambda: fmpy.simulate_fmu(unzipdir, stop_time=0.04, output_interval=0.004)
    for _ in range(warmup):
        run()
    # Two blocks of runs: a loss per load grows both alike, the interpreter's own warm-up
    # (allocator arenas, caches) fades; the smaller growth is the figure.
    growth = []
    for _ in range(2):
        gc.collect()
        before = rss()
        for _ in range(runs // 2):
            run()
        gc.collect()
        growth.append((rss() - before) / (runs // 2))
    return min(growth)


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("fmus", nargs="*")
    p.add_argument("--runs", type=int, default=1000)
    p.add_argument("--warmup", type=int, default=50)
    p.add_argument("--limit", type=float, default=2048.0)
    a = p.parse_args(argv)
    paths = a.fmus or [os.path.join(ROOT, "target", "fmu", n + ".fmu") for n in NAMES]
    worst = 0.0
    for path in paths:
        g = growth_per_run(path, a.runs, a.warmup)
        worst = max(worst, g)
        print(f"{os.path.basename(path)}: {a.runs} runs of fmpy.simulate_fmu, process grows {g:.0f} bytes per run")
    return 0 if worst <= a.limit else 1


if __name__ == "__main__":
    sys.exit(main())
