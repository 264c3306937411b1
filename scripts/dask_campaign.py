#!/usr/bin/env python3
"""A sharded aerial-arm campaign on a Dask cluster (dask.distributed).

Splits the campaign of N runs into K shards, runs each shard as
`aerial-arm --out DIR campaign SCENARIO --runs N --shard I/K` on a Dask worker, and merges the
shards into the campaign report (`--merge K`): the same report as the single-process campaign of
the same N runs, timing apart. A shard already in DIR/shards/ is not rerun, so an interrupted
campaign resumes where it stopped; a shard that fails (its command's exit status, or its worker
dying) is reported with its output, and then nothing is merged.

Clusters:
  --local-workers W    a LocalCluster of W worker processes on this machine (default 2);
  --scheduler ADDRESS  an existing cluster (e.g. tcp://10.0.0.5:8786, started with
                       `dask scheduler` and `dask worker ADDRESS` on the nodes);
  --slurm JOBS         dask-jobqueue's SLURMCluster with JOBS jobs (pip install dask-jobqueue;
                       --slurm-queue, --slurm-cores, --slurm-memory, --slurm-walltime). PBS and
                       SGE: the same with PBSCluster or SGECluster (see docs/CAMPAIGNS.md).
The workers run the aerial-arm binary, read the scenario and the FMUs and write the shard files
at the same paths as this process: a filesystem shared by the nodes (as on most clusters).

Exit status: 0 every required check passed in every run, 1 some did not or a shard failed,
2 the harness could not merge (its message says why).
"""

import argparse
import os
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


def shard_file(out, i, k):
    return os.path.join(out, "shards", f"shard-{i:05d}-of-{k:05d}.cbor")


def shard_range(n, i, k):
    """The runs of shard i of k (the harness's ShardSpec::range)."""
    return range(i * n // k, (i + 1) * n // k)


def run_shard(binary, scenario, runs, i, k, out, threads):
    """One shard, on a worker: the harness's exit status and output."""
    import socket

    cmd = [binary, "--quiet", "--out", out, "campaign", scenario, "--runs", str(runs), "--shard", f"{i}/{k}"]
    if threads:
        cmd += ["--threads", str(threads)]
    t0 = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True)
    return {
        "shard": i,
        "status": p.returncode,
        "stdout": p.stdout,
        "stderr": p.stderr,
        "seconds": time.time() - t0,
        "host": socket.gethostname(),
        "command": " ".join(cmd),
    }


def client_for(args):
    from dask.distributed import Client, LocalCluster

    if args.scheduler:
        return Client(args.scheduler), None
    if args.slurm:
        try:
            from dask_jobqueue import SLURMCluster
        except ImportError:
            sys.exit("--slurm needs dask-jobqueue: pip install dask-jobqueue")
        cluster = SLURMCluster(
            queue=args.slurm_queue,
            cores=args.slurm_cores,
            processes=args.slurm_cores,
            memory=args.slurm_memory,
            walltime=args.slurm_walltime,
        )
        cluster.scale(jobs=args.slurm)
        return Client(cluster), cluster
    cluster = LocalCluster(
        n_workers=args.local_workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
    )
    return Client(cluster), cluster


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario file (TOML)")
    ap.add_argument("--runs", type=int, required=True, help="number of runs N (at least 1)")
    ap.add_argument("--shards", type=int, required=True, help="number of shards K (at least 1)")
    ap.add_argument("--out", required=True, help="results folder (shards in OUT/shards/)")
    ap.add_argument("--binary", default=os.path.join(ROOT, "target", "release", "aerial-arm"),
                    help="the aerial-arm binary (default: target/release/aerial-arm)")
    ap.add_argument("--threads-per-shard", type=int, default=1,
                    help="threads of each shard's process (default 1: one shard per worker core)")
    ap.add_argument("--local-workers", type=int, default=2, help="workers of the local cluster (default 2)")
    ap.add_argument("--scheduler", help="address of an existing Dask scheduler")
    ap.add_argument("--slurm", type=int, metavar="JOBS", help="run on Slurm through dask-jobqueue, JOBS jobs")
    ap.add_argument("--slurm-queue", default=None)
    ap.add_argument("--slurm-cores", type=int, default=1)
    ap.add_argument("--slurm-memory", default="2GB")
    ap.add_argument("--slurm-walltime", default="01:00:00")
    args = ap.parse_args(argv)
    if args.runs < 1 or args.shards < 1:
        ap.error("--runs and --shards must be at least 1")
    for what, path in [("scenario", args.scenario), ("binary", args.binary)]:
        if not os.path.exists(path):
            ap.error(f"{what} {path} does not exist" + (" (build it: cargo build --release)" if what == "binary" else ""))
    scenario, out, binary = (os.path.abspath(p) for p in (args.scenario, args.out, args.binary))
    n, k = args.runs, args.shards

    done = [i for i in range(k) if os.path.exists(shard_file(out, i, k))]
    todo = [i for i in range(k) if i not in done]
    runs_todo = sum(len(shard_range(n, i, k)) for i in todo)
    print(f"campaign of {n} runs in {k} shards: {len(done)} already done (not rerun), "
          f"{len(todo)} to run ({runs_todo} runs)", flush=True)

    failures = []
    if todo:
        from dask.distributed import as_completed

        client, cluster = client_for(args)
        try:
            workers = len(client.scheduler_info().get("workers", {}))
            print(f"dask: {client.scheduler.address}, {workers} workers", flush=True)
            futures = [
                client.submit(run_shard, binary, scenario, n, i, k, out, args.threads_per_shard,
                              key=f"aerial-arm-shard-{i}-of-{k}", pure=False, retries=0)
                for i in todo
            ]
            t0, runs_done, shards_done = time.time(), 0, 0
            for f in as_completed(futures):
                try:
                    r = f.result()
                except Exception as e:  # the worker died, or the task could not run
                    i = int(f.key.split("-")[3])
                    failures.append({"shard": i, "status": None, "stdout": "", "stderr": repr(e),
                                     "host": "?", "command": "(the task did not complete)"})
                    continue
                if r["status"] != 0:
                    failures.append(r)
                    continue
                shards_done += 1
                runs_done += len(shard_range(n, r["shard"], k))
                elapsed = time.time() - t0
                rate = runs_done / elapsed if elapsed > 0 else float("nan")
                eta = (runs_todo - runs_done) / rate if rate > 0 else float("nan")
                print(f"  shard {r['shard']}/{k} done on {r['host']} in {r['seconds']:.1f} s; "
                      f"{shards_done}/{len(todo)} shards, {runs_done}/{runs_todo} runs, "
                      f"{rate:.2f} runs/s, ETA {eta:.0f} s", flush=True)
            wall = time.time() - t0
            if runs_done:
                print(f"  {runs_done} runs in {wall:.1f} s: {runs_done / wall:.2f} runs/s on "
                      f"{workers} workers ({runs_done / wall / max(workers, 1):.3f} runs/s per worker)",
                      flush=True)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    if failures:
        for r in sorted(failures, key=lambda r: r["shard"]):
            print(f"shard {r['shard']}/{k} FAILED on {r['host']} (exit status {r['status']}): {r['command']}",
                  file=sys.stderr)
            for line in (r["stderr"] + r["stdout"]).strip().splitlines()[-10:]:
                print(f"    {line}", file=sys.stderr)
        print(f"{len(failures)} of {k} shards failed: nothing merged. Fix the cause and run the same "
              f"command again: the finished shards are not rerun.", file=sys.stderr)
        return 1
    merge = subprocess.run([binary, "--out", out, "campaign", scenario, "--runs", str(n), "--merge", str(k)])
    return merge.returncode


if __name__ == "__main__":
    sys.exit(main())
