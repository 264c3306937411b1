"""fmpy's validation of the three FMUs and of the SSP, and the interface names of docs/SPEC.md §5."""

import fmpy
from fmpy.ssp.ssd import read_ssd
from fmpy.validation import validate_fmu


def test_fmpy_validate_reports_no_problems(fmus):
    for name, path in fmus.items():
        problems = validate_fmu(path)
        assert problems == [], f"{name}: {problems}"


def _vars(path):
    md = fmpy.read_model_description(path)
    return md, {v.name: v for v in md.modelVariables}


def test_interface_of_spec_section_5(fmus):
    md, v = _vars(fmus["AerialArmTrajectory"])
    assert md.coSimulation.modelIdentifier == "AerialArmTrajectory"
    for base, n, unit in [("p_ed", 3, "m"), ("v_ed", 3, "m/s"), ("a_ed", 3, "m/s2"), ("q_ed", 4, "1"), ("w_ed", 3, "rad/s"), ("dw_ed", 3, "rad/s2")]:
        for k in range(1, n + 1):
            x = v[f"{base}[{k}]"]
            assert x.causality == "output" and x.unit == unit, (base, k)

    md, v = _vars(fmus["AerialArmController"])
    for base, n, unit in [("p_ed", 3, "m"), ("q_ed", 4, "1"), ("p_b", 3, "m"), ("phi_b", 3, "rad"), ("dphi_b", 3, "rad/s"), ("q", 5, "rad")]:
        for k in range(1, n + 1):
            assert v[f"{base}[{k}]"].causality == "input" and v[f"{base}[{k}]"].unit == unit
    for base, n, unit in [("rotor_thrust", 4, "N"), ("joint_torque", 5, "N.m")]:
        for k in range(1, n + 1):
            assert v[f"{base}[{k}]"].causality == "output" and v[f"{base}[{k}]"].unit == unit
    assert v["adaptive_enabled"].type == "Boolean" and v["adaptive_enabled"].start == "true"
    assert v["nominal_factor"].causality == "parameter" and float(v["nominal_factor"].start) == 0.9
    assert v["preset"].type == "Enumeration"
    items = [i.name for i in v["preset"].declaredType.items]
    assert items == ["default", "paper"]

    md, v = _vars(fmus["AerialArmPlant"])
    assert v["noise_enabled"].type == "Boolean" and v["noise_enabled"].start == "true"
    assert v["noise_seed"].type == "Integer" and v["noise_seed"].causality == "parameter"
    for base, n in [("true_p_b", 3), ("true_phi_b", 3), ("true_q", 5), ("p_e", 3), ("q_e", 4), ("p_b", 3), ("q", 5)]:
        for k in range(1, n + 1):
            assert v[f"{base}[{k}]"].causality == "output", base
    for base, n in [("rotor_thrust", 4), ("joint_torque", 5)]:
        for k in range(1, n + 1):
            assert v[f"{base}[{k}]"].causality == "input"


def test_every_real_has_a_unit_and_the_default_experiment_is_the_case_study(fmus):
    for name, path in fmus.items():
        md, v = _vars(path)
        reals = [x for x in md.modelVariables if x.type == "Real"]
        assert reals and all(x.unit for x in reals), name
        e = md.defaultExperiment
        assert (float(e.startTime), float(e.stopTime), float(e.stepSize)) == (0.0, 60.0, 0.004)
        cats = {c.name for c in md.logCategories}
        assert {"logStatusError", "logStatusWarning", "logEvents", "logAll"} <= cats, name


def test_ssp_is_schema_valid_and_connects_the_loop(ssp):
    ssd = read_ssd(ssp, validate=True)
    names = {e.name: e.source for e in ssd.system.elements}
    assert names == {
        "trajectory": "resources/AerialArmTrajectory.fmu",
        "controller": "resources/AerialArmController.fmu",
        "plant": "resources/AerialArmPlant.fmu",
    }
    links = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    assert ("trajectory", "q_ed[1]", "controller", "q_ed[1]") in links
    assert ("plant", "phi_b[2]", "controller", "phi_b[2]") in links
    assert ("controller", "rotor_thrust[4]", "plant", "rotor_thrust[4]") in links
    assert ("controller", "joint_torque[5]", "plant", "joint_torque[5]") in links
    # Every controller input and every plant input is connected.
    ends = {(c.endElement, c.endConnector) for c in ssd.system.connections}
    assert len([e for e in ends if e[0] == "controller"]) == 3 + 3 + 3 + 4 + 3 + 3 + 3 + 3 + 3 + 5
    assert len([e for e in ends if e[0] == "plant"]) == 4 + 5


TUNABLE = (
    [f"K_pP[{k}]" for k in (1, 2, 3)] + [f"K_pV[{k}]" for k in (1, 2, 3)]
    + ["k_psiP", "k_psiV", "k_thetaP", "k_thetaV", "k_phiP", "k_phiV"]
    + [f"K_qP[{k}]" for k in range(1, 6)] + [f"K_qV[{k}]" for k in range(1, 6)]
    + [f"K_p[{k}]" for k in range(1, 7)] + [f"K_v[{k}]" for k in range(1, 7)]
    + ["k_N", "k_NP", "beta"]
)


def test_exactly_the_controller_gains_are_tunable(fmus):
    """As fmpy reads the XML: the PD gains of every channel, the CLIK gains, k_N, k_NP and beta
    are tunable parameters, nothing else of the three FMUs is; the closed loop keeps them."""
    _, v = _vars(fmus["AerialArmController"])
    tunable = sorted(n for n, x in v.items() if x.variability == "tunable")
    assert tunable == sorted(TUNABLE)
    assert all(v[n].causality == "parameter" and v[n].initial in (None, "exact") for n in TUNABLE)
    for name in ("AerialArmTrajectory", "AerialArmPlant"):
        _, w = _vars(fmus[name])
        assert not [n for n, x in w.items() if x.variability == "tunable"], name
    _, c = _vars(fmus["AerialArmClosedLoop"])
    assert sorted(n for n, x in c.items() if x.variability == "tunable") == sorted(f"controller.{n}" for n in TUNABLE)
