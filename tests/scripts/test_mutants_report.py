"""scripts/mutants_report.py on made-up runs: how the parts of a resumed run, and the runs of one
file made after it changed, merge into a crate's score."""
import hashlib
import json
import pathlib
import subprocess
import sys

REPORT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "mutants_report.py"


def make_run(d, outcomes, start="2026-12-24T00:00:00Z", ended=True, file=None, parts=()):
    """A run directory as scripts/mutants leaves it: outcomes {name: summary}; parts, earlier
    parts' outcomes of a resumed run."""
    out = d / "mutants.out"
    out.mkdir(parents=True)
    names = list(dict.fromkeys([n for p in parts for n in p] + list(outcomes)))
    (out / "mutants.json").write_text(json.dumps([{"name": n, "diff": f"--- {n}\n"} for n in names]))

    def doc(o):
        return {"start_time": start, "end_time": "2026-12-24T01:00:00Z" if ended else None,
                "outcomes": [{"scenario": "Baseline", "summary": "Success"}]
                + [{"scenario": {"Mutant": {"name": n}}, "summary": s} for n, s in o.items()]}

    (out / "outcomes.json").write_text(json.dumps(doc(outcomes)))
    for i, p in enumerate(parts):
        (d / "parts").mkdir(exist_ok=True)
        (d / "parts" / f"{i:03d}.json").write_text(json.dumps(doc(p)))
    (d / "commit").write_text("0123456789abcdef\n")
    if file:
        (d / "file").write_text(file + "\n")


def report(root):
    r = subprocess.run([sys.executable, str(REPORT), str(root), "model"],
                       capture_output=True, text=True)
    return r.returncode, r.stdout


def test_parts_merge_with_the_last_outcome_counting(tmp_path):
    make_run(tmp_path / "all",
             {"model/src/a.rs:1:1: x": "CaughtMutant", "model/src/a.rs:2:1: y": "CaughtMutant"},
             parts=[{"model/src/a.rs:1:1: x": "MissedMutant", "model/src/a.rs:3:1: z": "Unviable"}])
    status, out = report(tmp_path)
    assert "caught 2, missed 0, timeout 0, unviable 1" in out, out
    assert "score 100.0 % of 2 viable" in out and "in 2 parts" in out, out
    assert status == 0


def test_a_file_run_replaces_that_files_mutants(tmp_path):
    make_run(tmp_path / "all", {
        "model/src/dopri.rs:10:5: replace + with -": "MissedMutant",
        "model/src/dopri.rs:20:5: replace < with <=": "MissedMutant",
        "model/src/dopri_extra.rs:1:1: replace f -> bool with true": "MissedMutant",
        "model/src/other.rs:5:1: replace * with /": "CaughtMutant",
    })
    status, out = report(tmp_path)
    assert "caught 1, missed 3" in out and status == 1, out
    # dopri.rs changed (its lines moved): its new mutants, all caught, replace the old two;
    # dopri_extra.rs, whose name begins with the same letters, keeps its outcome.
    make_run(tmp_path / "file-model_src_dopri.rs", {
        "model/src/dopri.rs:11:5: replace + with -": "CaughtMutant",
        "model/src/dopri.rs:21:5: replace < with <=": "Timeout",
        "model/src/dopri.rs:30:1: replace g -> f64 with 0.0": "Unviable",
    }, start="2026-12-24T05:00:00Z", file="model/src/dopri.rs")
    status, out = report(tmp_path)
    assert "caught 2, missed 1, timeout 1, unviable 1" in out, out
    assert "model/src/dopri.rs (2 mutants of earlier runs replaced by 3" in out, out
    assert "missed: model/src/dopri_extra.rs:1:1" in out and "dopri.rs:10:5" not in out, out
    assert status == 1  # 3 of 4 is below 90 %


def test_the_latest_run_of_a_file_counts(tmp_path):
    # By start time, not by name: the older run's directory name sorts after the newer one's.
    make_run(tmp_path / "all", {"model/src/b.rs:1:1: m": "MissedMutant"})
    make_run(tmp_path / "file-model_src_b.rs-old", {"model/src/b.rs:2:1: m": "MissedMutant"},
             start="2026-12-24T02:00:00Z", file="model/src/b.rs")
    make_run(tmp_path / "file-model_src_b.rs", {"model/src/b.rs:3:1: m": "CaughtMutant"},
             start="2026-12-24T03:00:00Z", file="model/src/b.rs")
    status, out = report(tmp_path)
    assert "caught 1, missed 0" in out and status == 0, out


def test_an_unfinished_file_run_leaves_the_crate_incomplete(tmp_path):
    make_run(tmp_path / "all", {"model/src/b.rs:1:1: m": "CaughtMutant"})
    make_run(tmp_path / "file-model_src_b.rs", {"model/src/b.rs:3:1: m": "CaughtMutant"},
             ended=False, file="model/src/b.rs")
    status, out = report(tmp_path)
    assert "stopped before the end: file-model_src_b.rs" in out and status == 1, out


def test_remaining_lists_what_a_resume_has_left(tmp_path):
    make_run(tmp_path / "all", {"model/src/a.rs:1:1: replace + with -": "CaughtMutant",
                                "model/src/a.rs:2:1: replace f -> bool with true": "MissedMutant"},
             ended=False)
    r = subprocess.run([sys.executable, str(REPORT), "--remaining", str(tmp_path / "all")],
                       capture_output=True, text=True, check=True)
    assert r.stdout.splitlines() == [r"^model/src/a\.rs:2:1: replace f \-> bool with true$"]


def remaining(run):
    return subprocess.run([sys.executable, str(REPORT), "--remaining", str(run)],
                          capture_output=True, text=True, check=True).stdout.splitlines()


def save_and_restore(run, tmp_path):
    """The run's record (--save), and a new crate directory with the run made from it (--restore)."""
    record = tmp_path / "mutation" / "model" / f"{run.name}.json"
    subprocess.run([sys.executable, str(REPORT), "--save", str(run), str(record)], check=True)
    restored = tmp_path / "restored" / run.name
    subprocess.run([sys.executable, str(REPORT), "--restore", str(record), str(restored)], check=True)
    return record, restored


def test_a_record_restores_the_score_and_what_is_left(tmp_path):
    run = tmp_path / "crate" / "all"
    make_run(run, {"model/src/a.rs:1:1: x": "CaughtMutant", "model/src/a.rs:2:1: y": "MissedMutant",
                   "model/src/a.rs:4:1: w": "Timeout"},
             parts=[{"model/src/a.rs:1:1: x": "MissedMutant", "model/src/a.rs:3:1: z": "Unviable",
                     "model/src/a.rs:5:1: v": "MissedMutant"}])
    record, restored = save_and_restore(run, tmp_path)
    doc = json.loads(record.read_text())
    # The diff's hash, which --resume compares with the tree's mutants: not the name's.
    assert doc["mutants"][0] == {"name": "model/src/a.rs:1:1: x", "diff_sha256":
                                 hashlib.sha256(b"--- model/src/a.rs:1:1: x\n").hexdigest()}
    assert len(record.read_text().splitlines()) > 2 * len(doc["mutants"]), "one mutant a line"
    _, before = report(tmp_path / "crate")
    status, after = report(tmp_path / "restored")
    assert "caught 1, missed 2, timeout 1, unviable 1; score 50.0 % of 4 viable" in before, before
    assert after.split(";")[0] == before.split(";")[0] and "score 50.0 % of 4 viable" in after, after
    assert "missed: model/src/a.rs:5:1: v" in after and status == 1, after
    assert remaining(restored) == remaining(run) == [r"^model/src/a\.rs:5:1: v$", r"^model/src/a\.rs:2:1: y$"]


def test_a_restored_unfinished_run_is_still_unfinished(tmp_path):
    run = tmp_path / "crate" / "shard-0-of-2"
    make_run(run, {"model/src/a.rs:1:1: x": "CaughtMutant"}, ended=False)
    _, restored = save_and_restore(run, tmp_path)
    make_run(tmp_path / "restored" / "shard-1-of-2", {"model/src/b.rs:1:1: x": "CaughtMutant"})
    status, out = report(tmp_path / "restored")
    assert "2 of 2 shards; stopped before the end: shard-0-of-2" in out and status == 1, out
    # A file run's path goes with it: it still replaces its file's mutants.
    file_run = tmp_path / "crate" / "file-model_src_a.rs"
    make_run(file_run, {"model/src/a.rs:9:1: x": "MissedMutant"}, file="model/src/a.rs")
    _, restored_file = save_and_restore(file_run, tmp_path)
    assert (restored_file / "file").read_text() == "model/src/a.rs\n"
