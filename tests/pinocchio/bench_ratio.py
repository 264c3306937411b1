#!/usr/bin/env python3
"""Speed of the Rust model against Pinocchio on the same 11-joint system.

Prints a table: operation, ours (ns), Pinocchio (ns), ratio ours / Pinocchio, for

    mass_matrix       M(xi)                      vs  crba(q)
    bias_forces       C(xi, xi') xi' + g(xi)     vs  rnea(q, v, 0)
    forward_dynamics  xi'' = M^-1 (u - C xi' - g)  vs  aba(q, v, tau)

plus Pinocchio's full rnea(q, v, a) for reference. The model is the one built by
crosscheck.py (`build_model`), so both sides time the same chain.

Ours: the criterion results of `cargo bench -p aerial-arm-model --bench dynamics`, the median
point estimate in target/criterion/dynamics/<id>/new/estimates.json (ns). If a file is missing,
or with --run-cargo-bench, the script runs that bench first. Each Rust figure includes the
kinematics of the chain at the configuration (see model/benches/dynamics.rs), as Pinocchio's
algorithms include their forward pass.

Pinocchio, two ways (the Python wheel exposes no benchmark of its own):

1. C++ (the figure the ratio uses, when available). The script writes a small C++ benchmark,
   compiles it against the headers shipped in the `pin` wheel (header-only, so Pinocchio's
   templates are compiled here with `-O3 -DNDEBUG` for generic x86-64, the same target level as
   the Rust bench, which does not use target-cpu=native), loads the model the script built
   (Model.saveToText / loadFromText) and times each algorithm: 64 random states cycled,
   200k calls per round, median of 11 rounds. Needs g++ and the Eigen 3 headers
   (`apt-get install libeigen3-dev`); compiling takes a few minutes on a slow machine, and the
   binary is cached under target/pinocchio-bench/ by source hash. --skip-cpp turns it off.
   Limits: it is one compile of Pinocchio's source with these flags, not the binary the wheel
   ships; -march=native would make it (and Rust with target-cpu=native) faster.

2. Through Python (always). Each call is timed in a tight loop (default 200k calls per round,
   median of 7 rounds, garbage collector off) over the same kind of random states, and the
   Python/boost-python overhead is estimated by the same call on an empty Pinocchio model (no
   joints: argument conversion, dispatch and the algorithm's fixed cost) and subtracted.
   Limits: the overhead that grows with the size (copying an 11-vector or an 11x11 matrix back
   into a new numpy array, checking argument sizes) is not subtracted, and this is the wheel's
   precompiled library; so this "net" figure is rather an upper bound on the C++ cost. On the
   development machine it came out 0.4-0.5 us above the C++ figure for crba (whose 11x11
   result is copied into a new array), ~0.1 us above for rnea and level for aba. Used for the
   ratio only when there is no C++ figure.

Both sides are single-threaded wall-clock medians on whatever else the machine is doing: run on
an idle machine, and read ratios to one significant figure.

Run from the repository root, after the setup in crosscheck.py's docstring:

    .venv-pin/bin/python tests/pinocchio/bench_ratio.py [--skip-cpp] [--run-cargo-bench]
"""

from __future__ import annotations

import argparse
import gc
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
import crosscheck  # noqa: E402  (same model, same parameters)

REPO = crosscheck.REPO
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
CRITERION = TARGET / "criterion" / "dynamics"
RUST_IDS = ["mass_matrix", "bias_forces", "forward_dynamics"]
N_STATES = 64

CPP_SOURCE = r"""
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/serialization.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

using Clock = std::chrono::steady_clock;

// Nanoseconds per call of f over `iters` calls cycling through `states` states.
template <class F> double per_call_ns(F f, int states, int iters) {
  auto t0 = Clock::now();
  for (int i = 0; i < iters; ++i) f(i % states);
  return std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / iters;
}

double median(std::vector<double> r) {
  std::sort(r.begin(), r.end());
  return r[r.size() / 2];
}

int main(int argc, char** argv) {
  if (argc < 4) { std::fprintf(stderr, "usage: bench MODEL.txt ITERS ROUNDS\n"); return 2; }
  pinocchio::Model model;
  model.loadFromText(argv[1]);
  const int iters = std::atoi(argv[2]), rounds = std::atoi(argv[3]);
  pinocchio::Data data(model);
  const int S = 64;
  std::mt19937 gen(2014);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::VectorXd> q(S), v(S), a(S), tau(S);
  for (int s = 0; s < S; ++s) {
    q[s] = Eigen::VectorXd::NullaryExpr(model.nq, [&] { return 1.2 * u(gen); });
    v[s] = Eigen::VectorXd::NullaryExpr(model.nv, [&] { return 2.0 * u(gen); });
    a[s] = Eigen::VectorXd::NullaryExpr(model.nv, [&] { return 2.0 * u(gen); });
    tau[s] = Eigen::VectorXd::NullaryExpr(model.nv, [&] { return 10.0 * u(gen); });
  }
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(model.nv);
  double sink = 0.0;  // keeps the results alive
  // Rounds go round-robin over the algorithms, so that a change of load on the machine hits
  // them all alike.
  std::vector<double> crba, rnea0, rnea, aba;
  for (int k = 0; k < rounds; ++k) {
    crba.push_back(per_call_ns([&](int s) { pinocchio::crba(model, data, q[s]); sink += data.M(0, 0); }, S, iters));
    rnea0.push_back(per_call_ns([&](int s) { pinocchio::rnea(model, data, q[s], v[s], zero); sink += data.tau[0]; }, S, iters));
    rnea.push_back(per_call_ns([&](int s) { pinocchio::rnea(model, data, q[s], v[s], a[s]); sink += data.tau[0]; }, S, iters));
    aba.push_back(per_call_ns([&](int s) { pinocchio::aba(model, data, q[s], v[s], tau[s]); sink += data.ddq[0]; }, S, iters));
  }
  std::printf("{\"crba\": %.3f, \"rnea_zero_acc\": %.3f, \"rnea\": %.3f, \"aba\": %.3f, \"sink\": %.17g}\n",
              median(crba), median(rnea0), median(rnea), median(aba), sink);
  return 0;
}
"""

CPP_FLAGS = [
    "-O3",
    "-DNDEBUG",
    "-std=c++17",
    # As Pinocchio's CMake config exports them (pinocchio::pinocchio_headers).
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
]


def random_states(nv: int, rng: np.random.Generator) -> list[tuple[np.ndarray, ...]]:
    out = []
    for _ in range(N_STATES):
        q = np.concatenate(
            [
                rng.uniform(-5.0, 5.0, 3),
                rng.uniform(-np.pi, np.pi, 1),
                rng.uniform(-1.2, 1.2, 2),
                rng.uniform(-np.pi, np.pi, nv - 6),
            ]
        )
        out.append((q, rng.uniform(-2, 2, nv), rng.uniform(-2, 2, nv), rng.uniform(-10, 10, nv)))
    return out


def time_calls(calls: dict, args_list, iterations: int, rounds: int) -> dict[str, float]:
    """Median over rounds of the wall-clock time per call (ns) of each of `calls`. The rounds go
    round-robin over the calls, so that a change of load on the machine hits them all alike."""
    n_args = len(args_list)
    per_call: dict[str, list[float]] = {name: [] for name in calls}
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(rounds):
            for name, call in calls.items():
                t0 = time.perf_counter_ns()
                for i in range(iterations):
                    call(*args_list[i % n_args])
                per_call[name].append((time.perf_counter_ns() - t0) / iterations)
    finally:
        if gc_was_enabled:
            gc.enable()
    return {name: statistics.median(t) for name, t in per_call.items()}


def python_timings(model: pin.Model, iterations: int, rounds: int) -> dict[str, dict]:
    data = model.createData()
    empty = pin.Model()
    empty_data = empty.createData()
    states = random_states(model.nv, np.random.default_rng(2014))
    nothing = np.zeros(0)
    zero = np.zeros(model.nv)
    ops = {
        "crba": (
            lambda q, v, a, t: pin.crba(model, data, q),
            lambda *_: pin.crba(empty, empty_data, nothing),
        ),
        "rnea_zero_acc": (
            lambda q, v, a, t: pin.rnea(model, data, q, v, zero),
            lambda *_: pin.rnea(empty, empty_data, nothing, nothing, nothing),
        ),
        "rnea": (
            lambda q, v, a, t: pin.rnea(model, data, q, v, a),
            lambda *_: pin.rnea(empty, empty_data, nothing, nothing, nothing),
        ),
        "aba": (
            lambda q, v, a, t: pin.aba(model, data, q, v, t),
            lambda *_: pin.aba(empty, empty_data, nothing, nothing, nothing),
        ),
    }
    calls = {}
    for name, (call, baseline) in ops.items():
        calls[name] = call
        calls[name + " (empty model)"] = baseline
    t = time_calls(calls, states, iterations, rounds)
    out = {}
    for name in ops:
        gross, overhead = t[name], t[name + " (empty model)"]
        out[name] = {"gross": gross, "overhead": overhead, "net": gross - overhead}
    return out


def cpp_timings(model: pin.Model, iterations: int, rounds: int) -> dict[str, float] | None:
    compiler = shutil.which("g++") or shutil.which("c++")
    eigen = Path("/usr/include/eigen3")
    # The cmeel wheels install everything under site-packages/cmeel.prefix, the Python package
    # too: cmeel.prefix/lib/python3.X/site-packages/pinocchio/__init__.py.
    prefix = next(
        (p for p in Path(pin.__file__).resolve().parents if p.name == "cmeel.prefix"),
        Path("/nonexistent"),
    )
    missing = [
        what
        for what, ok in [
            ("a C++ compiler (g++)", compiler is not None),
            ("the Eigen 3 headers (apt-get install libeigen3-dev)", (eigen / "Eigen").is_dir()),
            ("Pinocchio's headers in the wheel", (prefix / "include" / "pinocchio").is_dir()),
        ]
        if not ok
    ]
    if missing:
        print("C++ timing skipped: missing " + ", ".join(missing), file=sys.stderr)
        return None
    flags = CPP_FLAGS + [f"-I{eigen}", f"-I{prefix / 'include'}"]
    libs = [f"-L{prefix / 'lib'}", "-lboost_serialization", f"-Wl,-rpath,{prefix / 'lib'}"]
    key = hashlib.sha256(
        "\0".join([CPP_SOURCE, compiler, pin.__version__, *flags, *libs]).encode()
    ).hexdigest()[:16]
    work = TARGET / "pinocchio-bench"
    work.mkdir(parents=True, exist_ok=True)
    binary = work / f"bench-{key}"
    if not binary.exists():
        source = work / f"bench-{key}.cpp"
        source.write_text(CPP_SOURCE)
        print(f"compiling the C++ Pinocchio benchmark ({binary}), a few minutes ...",
              file=sys.stderr)
        build = subprocess.run(
            [compiler, *flags, str(source), *libs, "-o", str(binary)],
            capture_output=True, text=True,
        )
        if build.returncode != 0:
            print(build.stderr[-20000:], file=sys.stderr)
            raise SystemExit(f"compiling {source} failed")
    model_file = work / "model.txt"
    model.saveToText(str(model_file))
    run = subprocess.run(
        [str(binary), str(model_file), str(iterations), str(rounds)],
        check=True, capture_output=True, text=True,
    )
    result = json.loads(run.stdout)
    result.pop("sink")
    return result


def rust_timings(force_run: bool) -> dict[str, float]:
    paths = {i: CRITERION / i / "new" / "estimates.json" for i in RUST_IDS}
    if force_run or not all(p.exists() for p in paths.values()):
        cmd = ["cargo", "bench", "-p", "aerial-arm-model", "--bench", "dynamics"]
        print("running " + " ".join(cmd), file=sys.stderr)
        subprocess.run(cmd, cwd=REPO, check=True)
    out = {}
    for bench_id, path in paths.items():
        if path.exists():
            out[bench_id] = json.loads(path.read_text())["median"]["point_estimate"]
        else:
            print(f"no criterion result at {path}", file=sys.stderr)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--skip-cpp", action="store_true", help="no C++ Pinocchio timing")
    parser.add_argument("--skip-rust", action="store_true", help="Pinocchio timings only")
    parser.add_argument("--run-cargo-bench", action="store_true",
                        help="run the Rust benchmark even if criterion results exist")
    parser.add_argument("--iterations", type=int, default=200_000, help="calls per round")
    parser.add_argument("--json", type=Path, help="also write all figures to this file")
    args = parser.parse_args()

    model, _ = crosscheck.build_model(crosscheck.DEFAULT_PARAMS)
    py = python_timings(model, args.iterations, rounds=7)
    cpp = None if args.skip_cpp else cpp_timings(model, args.iterations, rounds=11)
    ours = {} if args.skip_rust else rust_timings(args.run_cargo_bench)

    rows = [
        ("M(xi)", "mass_matrix", "crba"),
        ("C xi' + g", "bias_forces", "rnea_zero_acc"),
        ("forward dynamics", "forward_dynamics", "aba"),
        ("inverse dynamics", None, "rnea"),
    ]
    print(f"Pinocchio {pin.__version__}, {model.nv} DOF; times in ns per call (medians)")
    print("Python overhead subtracted (empty-model call): "
          + ", ".join(f"{k} {v['overhead']:.0f}" for k, v in py.items()))
    header = (f"{'operation':<18} {'ours (Rust)':>12} {'pin C++':>10} {'pin Python net':>15} "
              f"{'ratio ours/pin':>15}")
    print(header)
    print("-" * len(header))
    for label, rust_id, pin_id in rows:
        r = ours.get(rust_id) if rust_id else None
        c = cpp[pin_id] if cpp else None
        p = py[pin_id]["net"]
        reference = c if c is not None else p
        if r:
            ratio = f"{r / reference:.2f}" + ("" if c is not None else " (vs Python)")
        else:
            ratio = "-"
        print(f"{label:<18} {(f'{r:.0f}' if r else '-'):>12} "
              f"{(f'{c:.0f}' if c is not None else '-'):>10} {p:>15.0f} {ratio:>15}")
    print("rows: ours = criterion dynamics/{mass_matrix, bias_forces, forward_dynamics}; "
          "pin = crba, rnea(q, v, 0), aba, rnea(q, v, a)")
    if args.json:
        args.json.write_text(json.dumps(
            {"pinocchio_version": pin.__version__, "ours_ns": ours, "pinocchio_cpp_ns": cpp,
             "pinocchio_python_ns": py}, indent=1) + "\n")


if __name__ == "__main__":
    main()
