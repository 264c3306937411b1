#!/usr/bin/env python3
"""One crate's mutation score, merged over the runs that scripts/mutants kept in
target/mutants/CRATE/: the whole crate (`all`) or its shards (`shard-K-of-N`).

Usage: mutants_report.py DIR CRATE
Prints the mutants caught, missed, timed out and unviable, the score (caught + timeout) /
(caught + missed + timeout) (a mutant whose tests time out did not pass them: it hangs), how much of the crate the runs cover, the commit each run mutated, and every mutant
missed. A run stopped before its end (no end time, or fewer outcomes than the mutants it found)
is reported as such. Exit status 0 only when the runs cover the whole crate and the score is at
least 90 %.
"""
import json
import pathlib
import re
import sys

THRESHOLD = 90.0


def main() -> int:
    root, crate = pathlib.Path(sys.argv[1]), sys.argv[2]
    runs = sorted(d for d in root.glob("*") if d.is_dir()) if root.is_dir() else []
    if (root / "all").is_dir():
        runs = [root / "all"]  # a whole-crate run supersedes shards
    if not runs:
        print(f"{crate}: no run in {root}")
        return 1
    n = dict.fromkeys(("caught", "missed", "timeout", "unviable"), 0)
    missed, timeouts, commits, shards, total = [], [], set(), set(), None
    unfinished = []
    for d in runs:
        f = d / "mutants.out" / "outcomes.json"
        if not f.is_file():
            print(f"{crate}: {d.name} has no outcomes (stopped, or its baseline failed: "
                  f"see {d}/mutants.out/log)")
            return 1
        o = json.loads(f.read_text())
        for k in n:
            n[k] += o.get(k, 0)
        # A run stopped before its end keeps the outcomes it reached (and no end time).
        found = d / "mutants.out" / "mutants.json"
        found = len(json.loads(found.read_text())) if found.is_file() else None
        done = sum(1 for x in o.get("outcomes", []) if x.get("scenario") != "Baseline")
        if o.get("end_time") is None or (found is not None and done < found):
            unfinished.append(f"{d.name}: {done} of {found} mutants")
        commit = (d / "commit").read_text().splitlines() if (d / "commit").is_file() else ["?"]
        commits.add(commit[0][:8] + (" with local changes" if any(commit[1:]) else ""))
        m = re.fullmatch(r"shard-(\d+)-of-(\d+)", d.name)
        if m:
            shards.add(int(m[1]))
            if total not in (None, int(m[2])):
                print(f"{crate}: shards of different counts in {root}")
                return 1
            total = int(m[2])
        for name, into in (("missed.txt", missed), ("timeout.txt", timeouts)):
            p = d / "mutants.out" / name
            if p.is_file():
                into += [line for line in p.read_text().splitlines() if line]
    viable = n["caught"] + n["missed"] + n["timeout"]
    score = 100.0 * (n["caught"] + n["timeout"]) / viable if viable else float("nan")
    cover = "the whole crate" if not shards else f"{len(shards)} of {total} shards"
    if unfinished:
        cover += "; stopped before the end: " + ", ".join(unfinished)
    print(f"{crate}: caught {n['caught']}, missed {n['missed']}, timeout {n['timeout']}, "
          f"unviable {n['unviable']}; score {score:.1f} % of {viable} viable "
          f"({cover}; mutated at {', '.join(sorted(commits))})")
    for line in missed:
        print(f"    missed: {line}")
    for line in timeouts:
        print(f"    timeout: {line}")
    complete = (not shards or len(shards) == total) and not unfinished
    return 0 if viable and score >= THRESHOLD and complete else 1


if __name__ == "__main__":
    sys.exit(main())
