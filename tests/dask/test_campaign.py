"""The sharded campaign on a real Dask cluster (a LocalCluster of 2 worker processes): the
merged report equals the single-process campaign's, an interrupted campaign resumes without
rerunning its finished shards, and a failing shard is reported, not hidden, and nothing merged."""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BINARY = os.path.join(ROOT, "target", "release", "aerial-arm")
LAUNCHER = os.path.join(ROOT, "scripts", "dask_campaign.py")

try:
    import dask.distributed  # noqa: F401
except ImportError:
    pytest.fail("dask.distributed is missing: pip install -r tests/requirements.txt (scripts/test does)", pytrace=False)


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    for p in [BINARY] + [os.path.join(ROOT, "target", "fmu", f"AerialArm{n}.fmu") for n in ("Trajectory", "Controller", "Plant")]:
        if not os.path.exists(p):
            pytest.fail(f"{p} is missing: cargo build --release and scripts/build-fmus (scripts/test does)", pytrace=False)
    d = tmp_path_factory.mktemp("dask")
    text = open(os.path.join(ROOT, "scenarios", "case-study.toml")).read()
    text = text.replace("stop_time = 60.0", "stop_time = 4.0").replace("transient = 2.0", "transient = 1.0")
    text = text.replace('"../target/', f'"{ROOT}/target/')
    path = d / "short.toml"
    path.write_text(text + '\n[baselines]\nvariants = ["none"]\n')
    return str(path)


def launch(scenario, out, *extra, binary=BINARY):
    return subprocess.run(
        [sys.executable, LAUNCHER, scenario, "--runs", "12", "--shards", "4", "--out", str(out),
         "--local-workers", "2", "--binary", binary, *extra],
        capture_output=True, text=True, timeout=600)


def untimed(out):
    def strip(v):
        if isinstance(v, dict):
            return {k: (None if k in ("wall_time", "real_time_factor", "threads", "shards") else strip(x)) for k, x in v.items()}
        if isinstance(v, list):
            return [strip(x) for x in v]
        return v
    return strip(json.load(open(os.path.join(out, "campaign.json"))))


def same(a, b):
    for f in ("runs.csv", "baselines.csv"):
        assert open(os.path.join(a, f)).read() == open(os.path.join(b, f)).read(), f
    assert untimed(a) == untimed(b)


@pytest.fixture(scope="module")
def single(scenario, tmp_path_factory):
    out = tmp_path_factory.mktemp("single")
    p = subprocess.run([BINARY, "--quiet", "--out", str(out), "campaign", scenario, "--runs", "12"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    return str(out)


def test_the_merged_report_is_the_single_process_one(scenario, single, tmp_path):
    p = launch(scenario, tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "0 already done (not rerun), 4 to run (12 runs)" in p.stdout, p.stdout
    assert "2 workers" in p.stdout, p.stdout
    assert p.stdout.count(" done on ") == 4, p.stdout
    assert "ETA" in p.stdout and "runs/s" in p.stdout, p.stdout
    assert "campaign of 12 runs" in p.stdout, p.stdout
    same(single, str(tmp_path))
    assert "12 runs merged from 4 shards" in open(os.path.join(tmp_path, "campaign.md")).read()


def test_an_interrupted_campaign_resumes_without_rerunning_finished_shards(scenario, single, tmp_path):
    p = launch(scenario, tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    # The interruption: two shards and the report lost; the other shards' files kept.
    shards = tmp_path / "shards"
    kept = {f: (shards / f).stat().st_mtime_ns for f in ("shard-00000-of-00004.cbor", "shard-00002-of-00004.cbor")}
    for f in ("shard-00001-of-00004.cbor", "shard-00003-of-00004.cbor", "campaign.json"):
        (shards / f if f.startswith("shard") else tmp_path / f).unlink()
    p = launch(scenario, tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "2 already done (not rerun), 2 to run (6 runs)" in p.stdout, p.stdout
    assert p.stdout.count(" done on ") == 2, p.stdout
    for f, t in kept.items():
        assert (shards / f).stat().st_mtime_ns == t, f"{f} was rerun"
    same(single, str(tmp_path))


def test_a_failing_shard_is_reported_and_nothing_merged(scenario, tmp_path):
    # A binary that fails for shard 1/4 as a broken worker would (a missing library, a full
    # disk), and runs the harness for the others.
    wrapper = tmp_path / "flaky"
    wrapper.write_text(f'#!/bin/sh\ncase "$*" in *"--shard 1/4"*) echo "worker disk full" >&2; exit 3;; esac\nexec {BINARY} "$@"\n')
    wrapper.chmod(0o755)
    out = tmp_path / "out"
    p = launch(scenario, out, binary=str(wrapper))
    assert p.returncode == 1, p.stdout + p.stderr
    assert "shard 1/4 FAILED" in p.stderr and "exit status 3" in p.stderr, p.stderr
    assert "worker disk full" in p.stderr, p.stderr
    assert "1 of 4 shards failed: nothing merged" in p.stderr, p.stderr
    assert not (out / "campaign.json").exists()
    # The other shards are kept: the same command with a working binary runs only shard 1.
    p = launch(scenario, out)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "3 already done (not rerun), 1 to run (3 runs)" in p.stdout, p.stdout
