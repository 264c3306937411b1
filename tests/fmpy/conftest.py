"""Shared fixtures: the packaged FMUs (built by scripts/test) and the in-process reference run."""

import os
import subprocess
import tempfile

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
FMU_DIR = os.path.join(ROOT, "target", "fmu")
NAMES = ["AerialArmTrajectory", "AerialArmController", "AerialArmPlant", "AerialArmClosedLoop"]


def _require(path, what):
    if not os.path.exists(path):
        pytest.fail(
            f"{what} not found at {path}: run scripts/build-fmus (scripts/test does) before the fmpy tests",
            pytrace=False,
        )
    return path


def _scratch_entries():
    """The temporary folder's entries that the fmpy tests could leave behind: fmpy's extract()
    folders (tempfile.mkdtemp: tmp...) and the harness's (aerial-arm-...)."""
    return {n for n in os.listdir(tempfile.gettempdir()) if n.startswith(("tmp", "aerial-arm-"))}


@pytest.fixture(scope="session", autouse=True)
def no_leftovers():
    """Fails the session when its tests leave folders in the temporary folder: an extracted FMU
    is 11 MB, and two days of runs had left 564 of them (6 GB) before the tests cleaned up."""
    before = _scratch_entries()
    yield
    left = sorted(_scratch_entries() - before)
    assert not left, f"the tests left {len(left)} entries in {tempfile.gettempdir()}: {left[:5]}"


@pytest.fixture
def fmpy_scratch(tmp_path, monkeypatch):
    """fmpy's temporary folders inside the test's tmp_path, for a test whose fmpy call fails on
    purpose: simulate_fmu and simulate_ssp remove the FMUs they extracted only when they return."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    return tmp_path


@pytest.fixture(scope="session")
def fmus():
    return {n: _require(os.path.join(FMU_DIR, n + ".fmu"), n + ".fmu") for n in NAMES}


@pytest.fixture(scope="session")
def ssp():
    return _require(os.path.join(FMU_DIR, "AerialArm.ssp"), "AerialArm.ssp")


def in_process(tmp_dir, *args):
    """Runs the in-process Rust case study (no FMI) and returns its CSV as a numpy record array."""
    import numpy as np

    exe = _require(os.path.join(ROOT, "target", "release", "aerial-arm-case-study"), "aerial-arm-case-study")
    subprocess.run([exe, "--out", str(tmp_dir), *args], check=True, capture_output=True)
    return np.genfromtxt(os.path.join(tmp_dir, "case_study.csv"), delimiter=",", names=True, deletechars="")
