"""One stock fmpy call runs the closed loop: fmpy.simulate_fmu on AerialArmClosedLoop.fmu (the
three FMUs in one, wired as in AerialArm.ssp) tracks as the paper says, reproduces the in-process
run, and gives the same figures at any output interval.

Why not fmpy.ssp.simulate_ssp on AerialArm.ssp: it starts every connection at 0.0 and moves values
only after all FMUs have stepped, so the controller's first sample sees q_ed = (0, 0, 0, 0); the
controller reports that wiring as an error (test below) rather than hide it."""

import fmpy
import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp

from conftest import in_process

ERRORS = ["e_p_norm", "e_o_norm", "max_e_p", "max_e_o"]


def _simulate(path, **kw):
    return fmpy.simulate_fmu(path, stop_time=kw.pop("stop_time", 60.0), **kw)


def test_simulate_fmu_runs_the_case_study_and_matches_in_process(fmus, tmp_path):
    path = fmus["AerialArmClosedLoop"]
    outputs = ERRORS + [f"plant.p_e[{k}]" for k in (1, 2, 3)] + [f"controller.rotor_thrust[{k}]" for k in (1, 2, 3, 4)]
    r = _simulate(path, output_interval=0.004, output=outputs)
    t = r["time"]
    max_e_p, max_e_o = r["max_e_p"][-1], r["max_e_o"][-1]
    print(f"fmpy.simulate_fmu(AerialArmClosedLoop.fmu): max ||e_p|| = {max_e_p:.4f} m, max ||e_o|| = {max_e_o:.4f} after 2 s")
    assert max_e_p <= 0.015 and max_e_o <= 0.025
    # The maxima are those of the error outputs at the sample points after `transient` (2 s).
    after = t >= 2.0 - 1e-9
    assert max_e_p == r["e_p_norm"][after].max() and max_e_o == r["e_o_norm"][after].max()
    assert np.all(r["max_e_p"][~after] == 0.0)

    ref = in_process(tmp_path)
    assert len(ref) == len(r)
    for k in (1, 2, 3):
        d = np.abs(r[f"plant.p_e[{k}]"] - ref[f"p_e[{k}]"]).max()
        assert d <= 1e-9, f"p_e[{k}] differs from the in-process run by {d} m"
    for k in (1, 2, 3, 4):
        d = np.abs(r[f"controller.rotor_thrust[{k}]"] - ref[f"rotor_thrust[{k}]"]).max()
        assert d <= 1e-9, f"rotor_thrust[{k}] differs by {d} N"
    # The in-process figure, computed here from its CSV columns of the true pose.
    e_p_ref = np.linalg.norm(np.stack([ref[f"p_ed[{k}]"] - ref[f"p_e[{k}]"] for k in (1, 2, 3)], axis=1), axis=1)
    assert abs(e_p_ref[ref["time"] >= 2.0 - 1e-9].max() - max_e_p) <= 1e-9


@pytest.mark.parametrize("interval", [0.001, 0.003, 0.01])
def test_the_figures_do_not_depend_on_the_output_interval(fmus, interval):
    path = fmus["AerialArmClosedLoop"]
    a = _simulate(path, stop_time=20.0, output_interval=0.004, output=ERRORS + ["plant.p_e[3]"])
    b = _simulate(path, stop_time=20.0, output_interval=interval, output=ERRORS + ["plant.p_e[3]"])
    for name in ("max_e_p", "max_e_o", "plant.p_e[3]"):
        assert abs(a[name][-1] - b[name][-1]) <= 1e-9, (name, a[name][-1], b[name][-1])


def test_start_values_reach_the_components(fmus):
    path = fmus["AerialArmClosedLoop"]
    a = _simulate(path, stop_time=1.0, output=["plant.p_b[1]"])
    b = _simulate(path, stop_time=1.0, output=["plant.p_b[1]"], start_values={"plant.noise_seed": 7})
    assert np.abs(a["plant.p_b[1]"] - b["plant.p_b[1]"]).max() > 0, "another noise seed, other measurements"
    # Without adaptation the loop is another one (the adaptive term acts within the first second).
    c = _simulate(path, stop_time=1.0, output=["controller.rotor_thrust[1]"], start_values={"controller.adaptive_enabled": False})
    d = _simulate(path, stop_time=1.0, output=["controller.rotor_thrust[1]"])
    assert np.abs(c["controller.rotor_thrust[1]"] - d["controller.rotor_thrust[1]"]).max() > 1e-6


def test_the_paper_preset_fails_with_a_message(fmus, fmpy_scratch):
    """Table 1 verbatim diverges (README); the closed loop reports it as an error, not numbers."""
    with pytest.raises(Exception, match="fmi2DoStep"):
        _simulate(fmus["AerialArmClosedLoop"], stop_time=2.0, start_values={"controller.preset": 2})


def test_simulate_ssp_cannot_run_the_ssp_and_says_why(ssp, fmpy_scratch):
    """fmpy's simulate_ssp starts every connection at 0: the controller refuses q_ed = 0 (a
    wiring error); the closed-loop FMU is the stock one-call path instead."""
    with pytest.raises(Exception, match="fmi2DoStep"):
        simulate_ssp(ssp, stop_time=0.1, step_size=0.004)


def _run_slave(path, unzipdir, tune_at=None, steps=100, h=0.004):
    """The closed-loop FMU through fmpy's FMU2Slave, extracted into `unzipdir`;
    controller.k_thetaP doubled at step `tune_at` (before the outputs are read there). Returns
    rotor_thrust[1] at every point."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    extract(path, unzipdir=unzipdir)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="loop")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    k = vr["controller.k_thetaP"]
    out, t = [], 0.0
    for n in range(steps + 1):
        if n == tune_at:
            fmu.setReal([k], [2.0 * fmu.getReal([k])[0]])
        out.append(fmu.getReal([vr["controller.rotor_thrust[1]"]])[0])
        if n < steps:
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
    fmu.terminate()
    fmu.freeInstance()
    return np.array(out)


def test_a_tunable_gain_changed_between_steps_applies_at_that_sample(fmus, tmp_path):
    path = fmus["AerialArmClosedLoop"]
    a = _run_slave(path, tmp_path / "a")
    b = _run_slave(path, tmp_path / "b", tune_at=50)
    assert np.array_equal(a[:50], b[:50]), "nothing changes before the sample"
    assert a[50] != b[50], "the sample at the change uses the new gain"
