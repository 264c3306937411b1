"""fmpy's simulate_fmu runs each FMU on its own."""

import numpy as np
import fmpy
import pytest


def test_trajectory_alone_follows_the_analytic_reference(fmus):
    r = fmpy.simulate_fmu(fmus["AerialArmTrajectory"], step_size=0.004, output_interval=0.004)
    t = r["time"]
    tau = np.clip(t / 55.0, 0, 1)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    assert np.allclose(r["p_ed[1]"], 1.0 + np.cos(4 * np.pi * s) - 1.0, atol=1e-12)
    assert np.allclose(r["p_ed[2]"], 0.4 * np.sin(4 * np.pi * s), atol=1e-12)
    assert np.allclose(r["p_ed[3]"], 6.0 * s, atol=1e-12)
    q = np.stack([r[f"q_ed[{k}]"] for k in (1, 2, 3, 4)], axis=1)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    assert abs(t[-1] - 60.0) < 1e-9


def test_plant_alone_hovers_on_constant_hover_thrusts(fmus):
    md = fmpy.read_model_description(fmus["AerialArmPlant"])
    start = {v.name: float(v.start) for v in md.modelVariables if v.causality == "input"}
    names = [f"rotor_thrust[{k}]" for k in (1, 2, 3, 4)] + [f"joint_torque[{k}]" for k in (1, 2, 3, 4, 5)]
    table = np.array(
        [(0.0, *[start[n] for n in names]), (2.0, *[start[n] for n in names])],
        dtype=[("time", np.float64)] + [(n, np.float64) for n in names],
    )
    assert abs(sum(start[n] for n in names[:4]) - 2.3 * 9.81) < 1e-9
    r = fmpy.simulate_fmu(
        fmus["AerialArmPlant"], stop_time=2.0, step_size=0.004, output_interval=0.004, input=table,
        output=["true_p_b[1]", "true_p_b[3]", "true_phi_b[2]", "p_b[3]"],
    )
    # Held still by its hover inputs (open-loop, so only for a while: attitude is unstable).
    assert np.abs(r["true_p_b[3]"] - r["true_p_b[3]"][0]).max() < 1e-6
    assert np.abs(r["true_phi_b[2]"]).max() < 1e-6
    # The measured altitude carries the configured noise (mean 1e-3, std 5e-3).
    e = r["p_b[3]"] - r["true_p_b[3]"]
    assert 2e-3 < e.std() < 8e-3


def _recorded_controller_inputs(ssp, stop_time):
    """The controller's inputs and rotor thrusts of a closed-loop run through the FMUs."""
    import master

    ins = ["p_ed", "v_ed", "a_ed", "q_ed", "w_ed", "dw_ed"]
    sizes = {"p_ed": 3, "v_ed": 3, "a_ed": 3, "q_ed": 4, "w_ed": 3, "dw_ed": 3, "p_b": 3, "phi_b": 3, "dphi_b": 3, "q": 5}
    record = [("trajectory", f"{b}[{k}]") for b in ins for k in range(1, sizes[b] + 1)]
    record += [("plant", f"{b}[{k}]") for b in ["p_b", "phi_b", "dphi_b", "q"] for k in range(1, sizes[b] + 1)]
    record += [("controller", f"rotor_thrust[{k}]") for k in (1, 2, 3, 4)]
    names, rows, _ = master.run(ssp, stop_time=stop_time, record=record)
    cols = [n.split(".", 1)[1] for n in names[1:]]
    table = np.array(
        [tuple(r[:-4]) for r in rows],
        dtype=[("time", np.float64)] + [(c, np.float64) for c in cols[:-4]],
    )
    return table, rows[:, -4:]


def test_controller_alone_with_recorded_inputs(fmus, ssp, tmp_path):
    # Record the controller's inputs from a closed-loop run through the FMUs, then drive the
    # controller alone with them through fmpy's own simulate_fmu: it reproduces the closed
    # loop's commands. fmpy records the outputs at t_k before it applies the inputs of t_k, so
    # what it records at t_k is the held sample k-1 (zero-order hold).
    table, thrust = _recorded_controller_inputs(ssp, 5.0)
    r = fmpy.simulate_fmu(
        fmus["AerialArmController"], stop_time=5.0, step_size=0.004, output_interval=0.004,
        input=table, output=["rotor_thrust[1]", "rotor_thrust[2]", "rotor_thrust[3]", "rotor_thrust[4]", "thrust", "V_i"],
    )
    total = sum(r[f"rotor_thrust[{k}]"] for k in (1, 2, 3, 4))
    assert np.all(np.isfinite(total))
    assert np.allclose(total, r["thrust"], rtol=1e-12)
    for k in (1, 2, 3, 4):
        alone = r[f"rotor_thrust[{k}]"]
        # (fmpy interpolates the input table at each time: float round-off, not a delay.)
        assert np.abs(alone[1:] - thrust[:-1, k - 1]).max() < 1e-8, k
        assert alone[0] == alone[1], "the output of sample 0 is held until sample 1"


@pytest.mark.parametrize("step", [0.001, 0.004, 0.010])
def test_controller_alone_at_other_communication_steps(fmus, ssp, step):
    # Any communication step works (canHandleVariableCommunicationStepSize): at 1 ms the
    # output is held between the 4 ms samples; at 10 ms each step takes two or three samples.
    # At the samples the controller sees the same inputs (the table's values at t_k).
    table, thrust = _recorded_controller_inputs(ssp, 1.0)
    r = fmpy.simulate_fmu(
        fmus["AerialArmController"], stop_time=1.0, step_size=step, output_interval=step,
        input=table, output=["rotor_thrust[1]"],
    )
    f = r["rotor_thrust[1]"]
    assert np.all(np.isfinite(f))
    assert abs(r["time"][-1] - 1.0) < 1e-9
    if step == 0.001:
        # Held for four 1 ms steps at a time, and the samples are the closed loop's.
        assert len(set(np.round(f[1:9], 12))) == 2
        k = np.arange(1, len(thrust) - 1)
        assert np.abs(f[4 * k + 1] - thrust[k, 0]).max() < 1e-8
def test_plant_compliance_checker_case_start_values_ten_seconds(fmus):
    # The FMU Compliance Checker drives the plant with its start values (no input file),
    # 4 ms steps, for 10 s; the Euler-angle plant ended in an error at 8.8 s. The floating-base
    # plant completes, every output finite.
    r = fmpy.simulate_fmu(fmus["AerialArmPlant"], stop_time=10.0, step_size=0.004, output_interval=0.004)
    assert abs(r["time"][-1] - 10.0) < 1e-9
    for name in r.dtype.names:
        assert np.all(np.isfinite(r[name].astype(float))), name


def test_plant_tumbles_through_pitch_ninety_degrees(fmus):
    # Unequal rotor forces and no joint torques spin the vehicle up; the Euler-angle plant ran
    # away to 1e34 at about 6 s. Body rates are outputs (defined at every attitude).
    table = np.array(
        [(0.0, 6.0, 6.0, 6.0, 7.5, 0.0, 0.0, 0.0, 0.0, 0.0)],
        dtype=[("time", float)] + [(f"rotor_thrust[{k}]", float) for k in (1, 2, 3, 4)]
        + [(f"joint_torque[{k}]", float) for k in (1, 2, 3, 4, 5)],
    )
    r = fmpy.simulate_fmu(
        fmus["AerialArmPlant"], stop_time=10.0, step_size=0.004, output_interval=0.004, input=table,
        start_values={"noise_enabled": False},
        output=["true_phi_b[2]", "true_omega_b[1]", "true_omega_b[2]", "true_omega_b[3]", "dphi_b[2]"],
    )
    assert abs(r["time"][-1] - 10.0) < 1e-9
    for name in r.dtype.names:
        assert np.all(np.isfinite(r[name])), name
    assert np.abs(r["true_omega_b[1]"]).max() > 1.0
