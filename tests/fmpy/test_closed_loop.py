"""The closed loop of the three FMUs in fmpy, over the SSP's connections: the case study tracks,
and reproduces the in-process Rust simulation with the same noise seed."""

import numpy as np

import master
from conftest import in_process


def _pose(rows, names, comp, base, n):
    return np.stack([rows[:, names.index(f"{comp}.{base}[{k}]")] for k in range(1, n + 1)], axis=1)


def _errors(names, rows):
    p_ed, p_e = _pose(rows, names, "trajectory", "p_ed", 3), _pose(rows, names, "plant", "p_e", 3)
    q_d, q = _pose(rows, names, "trajectory", "q_ed", 4), _pose(rows, names, "plant", "q_e", 4)
    q = q * np.sign(np.sum(q * q_d, axis=1))[:, None]
    eta_d, eps_d, eta, eps = q_d[:, :1], q_d[:, 1:], q[:, :1], q[:, 1:]
    e_o = eps_d * eta - eps * eta_d - np.cross(eps_d, eps)
    return np.linalg.norm(p_ed - p_e, axis=1), np.linalg.norm(e_o, axis=1)


def test_case_study_through_the_fmus_tracks_and_matches_in_process(ssp, tmp_path):
    names, rows, wall = master.run(ssp, stop_time=60.0)
    t = rows[:, 0]
    e_p, e_o = _errors(names, rows)
    after = t >= 2.0
    print(f"fmpy closed loop: 60 s in {wall:.2f} s wall; after 2 s max ||e_p|| = {e_p[after].max():.4f} m, max ||e_o|| = {e_o[after].max():.4f}")
    assert e_p[after].max() <= 0.015
    assert e_o[after].max() <= 0.025

    ref = in_process(tmp_path)
    assert len(ref) == len(rows)
    assert np.array_equal(ref["time"], t), "both advance time as t += h"
    # Same code, same inputs, same order of floating-point operations: the co-simulation through
    # fmpy reproduces the in-process run exactly. 1e-9 m would still be far below the 5 mm
    # measurement noise; any larger difference means the FMI layer changes the computation.
    for k in (1, 2, 3):
        d = np.abs(rows[:, names.index(f"plant.p_e[{k}]")] - ref[f"p_e[{k}]"]).max()
        assert d <= 1e-9, f"p_e[{k}] differs by {d} m"
    for k in (1, 2, 3, 4):
        d = np.abs(rows[:, names.index(f"controller.rotor_thrust[{k}]")] - ref[f"rotor_thrust[{k}]"]).max()
        assert d <= 1e-9, f"rotor_thrust[{k}] differs by {d} N"


def test_noise_seed_parameter_reaches_the_plant(ssp, tmp_path):
    names, rows, _ = master.run(ssp, stop_time=1.0, parameters={"plant": {"noise_seed": 7}})
    ref = in_process(tmp_path, "--seed", "7", "--stop-time", "1")
    d = np.abs(rows[:, names.index("plant.p_e[1]")] - ref["p_e[1]"]).max()
    assert d <= 1e-9
    names2, rows2, _ = master.run(ssp, stop_time=1.0)
    assert np.abs(rows2[:, names2.index("plant.p_e[1]")] - rows[:, names.index("plant.p_e[1]")]).max() > 0
