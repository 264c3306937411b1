#!/usr/bin/env python3
"""One crate's mutation score, merged over the runs that scripts/mutants kept in
target/mutants/CRATE/: the whole crate (`all`) or its shards (`shard-K-of-N`), each possibly
spread over several sessions (`--resume`: the outcomes of the earlier parts are kept in
RUN/parts/, the full list of the run's mutants in RUN/all-mutants.json), and the runs of one
source file (`file-*`, scripts/mutants --file, its path in RUN/file) made after that file changed:
such a run replaces every mutant of its file in the whole-crate or shard runs (the file's
mutants are named by its path), the latest run of a file counting.

Usage: mutants_report.py DIR CRATE
       mutants_report.py --remaining RUN
       mutants_report.py --save RUN RECORD
       mutants_report.py --restore RECORD RUN
The second form prints, one per line, an anchored regex (cargo-mutants' --re) for each mutant of
the run RUN not yet caught, timed out or found unviable: what a resumed run has left to test.
--save writes the record of the run RUN, small enough to commit (mutation/CRATE/RUN.json): the
commit mutated (and those resumed at), the mutants the run found, each by name and the SHA-256 of
its diff, and the last outcome of each one tested. --restore makes a run directory from a record,
which the report reads like the run and `scripts/mutants --resume` goes on with: a new checkout
has no target/, and a crate whose run takes longer than a session (verification, 20-30 h on 2
cores) is finished over sessions, shard by shard, from the records.
Prints the mutants caught, missed, timed out and unviable, the score (caught + timeout) /
(caught + missed + timeout) (a mutant whose tests time out did not pass them: it hangs), how
much of the crate the runs cover, the commit each run mutated, and every mutant missed. A
mutant tested in several parts counts once, with its last outcome. A run stopped before its
end (no end time, or fewer mutants tested than it found) is reported as such. Exit status 0
only when the runs cover the whole crate and the score is at least 90 %.
"""
import hashlib
import json
import pathlib
import re
import sys

THRESHOLD = 90.0
KINDS = {"CaughtMutant": "caught", "MissedMutant": "missed", "Timeout": "timeout",
         "Unviable": "unviable", "Failure": "failure"}


def mutant_name(outcome):
    s = outcome.get("scenario")
    return s["Mutant"]["name"] if isinstance(s, dict) and "Mutant" in s else None


def run_mutants(d):
    """The mutants a run found (its first part's list), or None when it has none."""
    found = d / "all-mutants.json"
    if not found.is_file():
        found = d / "mutants.out" / "mutants.json"
    return json.loads(found.read_text()) if found.is_file() else None


def run_outcomes(d):
    """The last outcome of every mutant a run tested over its parts, the mutants it found, and
    whether its last part reached its end; None when it has no outcomes. Outcomes of mutants
    not in the run's list are left out (cargo-mutants tests struct-field deletions that a
    resumed run's --re does not select)."""
    last = d / "mutants.out" / "outcomes.json"
    parts = sorted((d / "parts").glob("*.json")) if (d / "parts").is_dir() else []
    files = parts + ([last] if last.is_file() else [])
    if not files:
        return None
    found = run_mutants(d)
    names = {m["name"] for m in found} if found is not None else None
    merged = {}
    for p in files:
        for x in json.loads(p.read_text()).get("outcomes", []):
            name = mutant_name(x)
            if name is not None and (names is None or name in names):
                merged[name] = KINDS.get(x.get("summary"), "failure")
    ended = last.is_file() and json.loads(last.read_text()).get("end_time") is not None
    return merged, (len(names) if names is not None else None), ended, len(files)


def rust_regex_escape(text):
    """`regex::escape` of the Rust regex crate: a backslash before each of its meta characters."""
    return "".join("\\" + c if c in "\\.+*?()|[]{}^$#&-~" else c for c in text)


def remaining(d) -> int:
    r = run_outcomes(d)
    merged = r[0] if r else {}
    for m in run_mutants(d) or []:
        if merged.get(m["name"]) not in ("caught", "timeout", "unviable"):
            print("^" + rust_regex_escape(m["name"]) + "$")
    return 0


def diff_sha256(mutant):
    """The SHA-256 of a mutant's diff (with its context), as a record keeps it."""
    if "diff_sha256" in mutant:
        return mutant["diff_sha256"]
    return hashlib.sha256(mutant["diff"].encode()).hexdigest()


def save(d, record) -> int:
    r = run_outcomes(d)
    found = run_mutants(d)
    if r is None or found is None:
        print(f"--save: {d} has no outcomes or no list of mutants", file=sys.stderr)
        return 1
    merged, _, ended, _ = r
    o = d / "mutants.out" / "outcomes.json"
    lines = lambda name: (d / name).read_text().split() if (d / name).is_file() else []
    doc = {
        "run": d.name,
        "commit": (d / "commit").read_text().splitlines() if (d / "commit").is_file() else [],
        "resumed": lines("resumed"),
        "file": (d / "file").read_text().strip() if (d / "file").is_file() else None,
        "start_time": json.loads(o.read_text()).get("start_time") if o.is_file() else None,
        "ended": ended,
        "mutants": [{"name": m["name"], "diff_sha256": diff_sha256(m)} for m in found],
        "outcomes": dict(sorted(merged.items())),
    }
    record = pathlib.Path(record)
    record.parent.mkdir(parents=True, exist_ok=True)
    # One mutant a line, so that a record's change reads as a diff.
    head = [f"{json.dumps(k)}: {json.dumps(v)}" for k, v in doc.items()
            if k not in ("mutants", "outcomes")]
    mutants = ",\n".join(json.dumps(m) for m in doc["mutants"])
    outcomes = ",\n".join(f"{json.dumps(k)}: {json.dumps(v)}" for k, v in doc["outcomes"].items())
    record.write_text("{\n" + ",\n".join(head) + ',\n"mutants": [\n' + mutants
                      + '\n],\n"outcomes": {\n' + outcomes + "\n}\n}\n")
    return 0


def restore(record, d) -> int:
    doc = json.loads(pathlib.Path(record).read_text())
    if (d / "mutants.out").exists():
        print(f"--restore: {d} exists", file=sys.stderr)
        return 1
    (d / "mutants.out").mkdir(parents=True)
    (d / "commit").write_text("\n".join(doc["commit"]) + "\n")
    if doc["resumed"]:
        (d / "resumed").write_text("\n".join(doc["resumed"]) + "\n")
    if doc["file"]:
        (d / "file").write_text(doc["file"] + "\n")
    (d / "all-mutants.json").write_text(json.dumps(doc["mutants"]))
    summary = {v: k for k, v in KINDS.items()}
    outcomes = [{"scenario": {"Mutant": {"name": n}}, "summary": summary[kind]}
                for n, kind in doc["outcomes"].items()]
    (d / "mutants.out" / "outcomes.json").write_text(json.dumps({
        "start_time": doc["start_time"],
        # Its end, when the run reached it, is not kept: only whether it did.
        "end_time": doc["start_time"] or "ended" if doc["ended"] else None,
        "restored_from": str(record),
        "outcomes": outcomes}))
    return 0


def main() -> int:
    if sys.argv[1] == "--remaining":
        return remaining(pathlib.Path(sys.argv[2]))
    if sys.argv[1] == "--save":
        return save(pathlib.Path(sys.argv[2]), sys.argv[3])
    if sys.argv[1] == "--restore":
        return restore(sys.argv[2], pathlib.Path(sys.argv[3]))
    root, crate = pathlib.Path(sys.argv[1]), sys.argv[2]
    runs = sorted(d for d in root.glob("*") if d.is_dir()) if root.is_dir() else []
    file_runs = [d for d in runs if d.name.startswith("file-")]
    runs = [d for d in runs if not d.name.startswith("file-")]
    if (root / "all").is_dir():
        runs = [root / "all"]  # a whole-crate run supersedes shards
    if not runs:
        print(f"{crate}: no run in {root}")
        return 1

    def started(d):
        o = d / "mutants.out" / "outcomes.json"
        return json.loads(o.read_text()).get("start_time") or "" if o.is_file() else ""

    combined = {}
    commits, shards, total = set(), set(), None
    unfinished, sessions, replaced = [], 0, []
    for d in runs + sorted(file_runs, key=started):
        r = run_outcomes(d)
        if r is None:
            print(f"{crate}: {d.name} has no outcomes (stopped, or its baseline failed: "
                  f"see {d}/mutants.out/log)")
            return 1
        merged, found, ended, parts = r
        sessions += parts
        if d in file_runs:
            path = (d / "file").read_text().strip()
            gone = [k for k in combined if k.startswith(path + ":")]
            for k in gone:
                del combined[k]
            replaced.append(f"{path} ({len(gone)} mutants of earlier runs replaced by "
                            f"{len(merged)} of {d.name})")
        combined.update(merged)
        if not ended or (found is not None and len(merged) < found):
            unfinished.append(f"{d.name}: {len(merged)} of {found} mutants")
        commit = (d / "commit").read_text().splitlines() if (d / "commit").is_file() else ["?"]
        label = commit[0][:8] + (" with local changes" if any(commit[1:]) else "")
        if (d / "resumed").is_file():
            resumed = [x[:8] for x in (d / "resumed").read_text().split()]
            label += f" (resumed at {', '.join(resumed)})"
        commits.add(label)
        m = re.fullmatch(r"shard-(\d+)-of-(\d+)", d.name)
        if m:
            shards.add(int(m[1]))
            if total not in (None, int(m[2])):
                print(f"{crate}: shards of different counts in {root}")
                return 1
            total = int(m[2])
    n = dict.fromkeys(("caught", "missed", "timeout", "unviable", "failure"), 0)
    for kind in combined.values():
        n[kind] += 1
    missed = [k for k, kind in combined.items() if kind == "missed"]
    timeouts = [k for k, kind in combined.items() if kind == "timeout"]
    viable = n["caught"] + n["missed"] + n["timeout"]
    score = 100.0 * (n["caught"] + n["timeout"]) / viable if viable else float("nan")
    cover = "the whole crate" if not shards else f"{len(shards)} of {total} shards"
    if unfinished:
        cover += "; stopped before the end: " + ", ".join(unfinished)
    if sessions > len(runs) + len(file_runs):
        cover += f"; in {sessions} parts"
    if replaced:
        cover += "; file runs: " + ", ".join(replaced)
    failure = f", failed to run {n['failure']}" if n["failure"] else ""
    print(f"{crate}: caught {n['caught']}, missed {n['missed']}, timeout {n['timeout']}, "
          f"unviable {n['unviable']}{failure}; score {score:.1f} % of {viable} viable "
          f"({cover}; mutated at {', '.join(sorted(commits))})")
    for line in sorted(missed):
        print(f"    missed: {line}")
    for line in sorted(timeouts):
        print(f"    timeout: {line}")
    complete = (not shards or len(shards) == total) and not unfinished and not n["failure"]
    return 0 if viable and score >= THRESHOLD and complete else 1


if __name__ == "__main__":
    sys.exit(main())
