"""A small FMI 2.0 co-simulation master over fmpy's FMU2Slave, for the closed loop of AerialArm.ssp.

It reads the components and connections from the SSP (fmpy's SSD reader, validated against the
SSP 1.0 schema), instantiates each FMU with fmpy, and steps them with a fixed communication step in
Gauss-Seidel order derived from each FMU's ModelStructure: FMUs whose outputs have no direct
feedthrough (trajectory, plant) are read first, the controller (direct feedthrough) after its inputs
are set. Initialisation is done the same way in Initialization Mode, so the controller starts at the
plant's first measurement. Time advances as t += h.

Why not fmpy.ssp.simulate_ssp: it starts every connection at 0.0 (the controller's first step would
see a zero quaternion) and reads outputs after each doStep in a Jacobi sweep, ignoring feedthrough.

Calling patterns (docs/SPEC.md §5, "Sampled-data semantics"; the FMUs must not depend on them):
- feedthrough (default): at each communication point set the inputs, read the controller's
  outputs, then fmi2DoStep all three;
- plain: a sequential master that, for each FMU in turn (controller, plant, trajectory), sets
  its inputs, steps it, then reads its outputs;
- plain-plant-first: the same in the order trajectory, plant, controller: the plant steps on the
  previous sample's command, one step of delay by the master's own order;
- --no-init-exchange: no values exchanged in Initialization Mode (the first exchange is at t = 0
  after fmi2ExitInitializationMode).

Usage: python tests/fmpy/master.py target/fmu/AerialArm.ssp [--stop-time 60] [--step 0.004]
       [--pattern feedthrough|plain] [--no-init-exchange] [--out run.csv]
"""

import argparse
import os
import shutil
import sys
import tempfile
import time
import zipfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.ssd import read_ssd


class Component:
    def __init__(self, name, fmu_path, instance_name, unzipdir):
        self.name = name
        self.md = read_model_description(fmu_path)
        # Into the run's own folder (removed when the run ends): extract() without a folder
        # leaves a temporary copy of the FMU behind.
        self.unzipdir = extract(fmu_path, unzipdir=unzipdir)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        # An output has direct feedthrough when its ModelStructure entry lists inputs.
        self.feedthrough = any(len(u.dependencies) > 0 for u in self.md.outputs)
        self.inputs = []  # (vr, source component, source vr)
        self.outputs_vr = []
        self.values = {}

    def vr(self, name):
        return self.vars[name].valueReference


def run(ssp_path, stop_time=60.0, step=0.004, parameters=None, record=None,
        pattern="feedthrough", init_exchange=True):
    """Runs the closed loop; returns (names, rows) of the recorded signals and the wall time (s).

    parameters: {component: {variable: value}} applied in Initialization Mode.
    record: list of (component, variable) to record (default: a set for the case-study errors).
    pattern: "feedthrough" or "plain" (see the module's docstring); init_exchange: exchange
    values in Initialization Mode.
    """
    if pattern not in ("feedthrough", "plain", "plain-plant-first"):
        raise ValueError(f"unknown pattern {pattern!r}")
    parameters = parameters or {}
    ssd = read_ssd(ssp_path, validate=True)
    workdir = tempfile.mkdtemp(prefix="aerial-arm-ssp-")
    try:
        with zipfile.ZipFile(ssp_path) as z:
            z.extractall(workdir)
        comps = {}
        for element in ssd.system.elements:
            comps[element.name] = Component(
                element.name,
                os.path.join(workdir, element.source),
                element.name,
                os.path.join(workdir, "unzipped", element.name),
            )
        for c in ssd.system.connections:
            src, dst = comps[c.startElement], comps[c.endElement]
            dst.inputs.append((dst.vr(c.endConnector), src, src.vr(c.startConnector)))
            if src.vr(c.startConnector) not in src.outputs_vr:
                src.outputs_vr.append(src.vr(c.startConnector))
        order = sorted(comps.values(), key=lambda c: c.feedthrough)
        if record is None:
            record = [("trajectory", n) for n in ["p_ed[1]", "p_ed[2]", "p_ed[3]", "q_ed[1]", "q_ed[2]", "q_ed[3]", "q_ed[4]"]]
            record += [("plant", n) for n in ["p_e[1]", "p_e[2]", "p_e[3]", "q_e[1]", "q_e[2]", "q_e[3]", "q_e[4]"]]
            record += [("plant", f"true_p_b[{k}]") for k in (1, 2, 3)]
            record += [("controller", f"rotor_thrust[{k}]") for k in (1, 2, 3, 4)]
        rec = [(comps[c], comps[c].vr(n)) for c, n in record]

        def set_inputs(c):
            if c.inputs:
                c.fmu.setReal([i[0] for i in c.inputs], [i[1].values[i[2]] for i in c.inputs])

        def get_outputs(c):
            if c.outputs_vr:
                c.values.update(zip(c.outputs_vr, c.fmu.getReal(c.outputs_vr)))

        def exchange():
            # Outputs without feedthrough first; then the feedthrough FMUs, after their inputs;
            # then the inputs of the others, from the values just computed.
            for c in order:
                if c.feedthrough:
                    set_inputs(c)
                get_outputs(c)
            for c in order:
                if not c.feedthrough:
                    set_inputs(c)

        for c in comps.values():
            c.fmu.instantiate(loggingOn=False)
            c.fmu.setupExperiment(startTime=0.0, stopTime=stop_time + step)
            c.fmu.enterInitializationMode()
            for name, value in parameters.get(c.name, {}).items():
                v = c.vars[name]
                if v.type == "Real":
                    c.fmu.setReal([v.valueReference], [float(value)])
                elif v.type in ("Integer", "Enumeration"):
                    c.fmu.setInteger([v.valueReference], [int(value)])
                elif v.type == "Boolean":
                    c.fmu.setBoolean([v.valueReference], [bool(value)])
        if init_exchange:
            exchange()
        for c in comps.values():
            c.fmu.exitInitializationMode()
        # A plain master starts from the outputs as they are after initialisation.
        for c in comps.values():
            get_outputs(c)
        plain_order = sorted(comps.values(), key=lambda c: not c.feedthrough)
        if pattern == "plain-plant-first":
            plain_order = plain_order[::-1]

        def record_row(k, t):
            rec_values = {}
            for comp in {c for c, _ in rec}:
                vrs = [vr for c, vr in rec if c is comp]
                rec_values[comp.name] = dict(zip(vrs, comp.fmu.getReal(vrs)))
            rows[k, 0] = t
            rows[k, 1:] = [rec_values[c.name][vr] for c, vr in rec]

        n = int(round(stop_time / step))
        rows = np.empty((n + 1, 1 + len(rec)))
        t = 0.0
        wall = time.perf_counter()
        for k in range(n + 1):
            if pattern == "feedthrough" or k == n:
                exchange()
                record_row(k, t)
                if k == n:
                    break
                for c in order:
                    c.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            else:
                # Controller first: it samples the plant and trajectory outputs at t; its
                # output read after its step is the sample at t, which the plant then holds.
                for c in plain_order:
                    set_inputs(c)
                    if c.feedthrough:
                        # The controller's output after its step is what the plant is given
                        # next: record it with the plant state it goes with.
                        c.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
                        get_outputs(c)
                        record_row(k, t)
                    else:
                        c.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
                        get_outputs(c)
            t += step
        wall = time.perf_counter() - wall
        for c in comps.values():
            c.fmu.terminate()
            c.fmu.freeInstance()
        names = ["time"] + [f"{c}.{v}" for c, v in record]
        return names, rows, wall
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def errors(names, rows, transient=2.0):
    """Max and RMS of ||e_p|| (m) and ||e_o|| (the vector part of q_d q_e^-1, docs/SPEC.md §2) after the
    transient, from the default record."""
    col = {n: i for i, n in enumerate(names)}
    keep = rows[:, 0] >= transient - 1e-9
    p_ed = rows[keep][:, [col[f"trajectory.p_ed[{k}]"] for k in (1, 2, 3)]]
    p_e = rows[keep][:, [col[f"plant.p_e[{k}]"] for k in (1, 2, 3)]]
    qd = rows[keep][:, [col[f"trajectory.q_ed[{k}]"] for k in (1, 2, 3, 4)]]
    qe = rows[keep][:, [col[f"plant.q_e[{k}]"] for k in (1, 2, 3, 4)]]
    qe = np.where((np.sum(qd * qe, axis=1) < 0)[:, None], -qe, qe)
    eta_d, eps_d, eta_e, eps_e = qd[:, 0], qd[:, 1:], qe[:, 0], qe[:, 1:]
    e_o = eps_d * eta_e[:, None] - eps_e * eta_d[:, None] - np.cross(eps_d, eps_e)
    e_p = np.linalg.norm(p_ed - p_e, axis=1)
    e_o = np.linalg.norm(e_o, axis=1)
    rms = lambda x: float(np.sqrt(np.mean(x**2)))
    return {"max_e_p": float(e_p.max()), "rms_e_p": rms(e_p), "max_e_o": float(e_o.max()), "rms_e_o": rms(e_o)}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("ssp")
    p.add_argument("--stop-time", type=float, default=60.0)
    p.add_argument("--step", type=float, default=0.004)
    p.add_argument("--pattern", choices=["feedthrough", "plain", "plain-plant-first"], default="feedthrough")
    p.add_argument("--no-init-exchange", action="store_true")
    p.add_argument("--out")
    a = p.parse_args()
    names, rows, wall = run(a.ssp, a.stop_time, a.step, pattern=a.pattern,
                            init_exchange=not a.no_init_exchange)
    print(f"{a.stop_time} s simulated in {wall:.2f} s of wall time")
    e = errors(names, rows)
    print(f"after 2 s: max ||e_p|| {e['max_e_p']:.4f} m (RMS {e['rms_e_p']:.4f}), "
          f"max ||e_o|| {e['max_e_o']:.4f} (RMS {e['rms_e_o']:.4f})")
    if a.out:
        header = ",".join(f'"{n}"' for n in names)
        np.savetxt(a.out, rows, delimiter=",", header=header, comments="", fmt="%.17g")
    return 0


if __name__ == "__main__":
    sys.exit(main())
