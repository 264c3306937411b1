"""A parameter sweep with fmpy.simulate_fmu does not grow the process: each run loads and unloads
the FMU's shared library, and what the library builds on first use is freed when it unloads
(before: 116-191 kB lost per run). The full 1000-run sweep is tests/fmpy/sweep.py."""

import pytest

import sweep
from conftest import NAMES


@pytest.mark.parametrize("name", NAMES)
def test_a_sweep_of_simulate_fmu_runs_does_not_grow_the_process(fmus, name):
    growth = sweep.growth_per_run(fmus[name], runs=300, warmup=100)
    print(f"{name}: {growth:.0f} bytes per run")
    assert growth <= 2048, f"{name}: the process grows {growth:.0f} bytes per simulate_fmu run"
