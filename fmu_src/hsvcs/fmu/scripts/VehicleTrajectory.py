"""VehicleTrajectory: FMI 2.0 co-simulation slave (pythonfmu) that plays a rigid
pitch-plunge vehicle's ascent and produces the nine inputs of HSVControlSurface.

A thin adapter over :class:`hsvcs.analysis.manoeuvre.Manoeuvre` (exact, mutually
consistent derivatives; q_inf and a_inf from the standard atmosphere). Outputs
at the end of each step are the signals at that time. SI units.
Built by :func:`hsvcs.build.build_vehicle` (``examples/ssp/build_ssp.py``).
"""

from __future__ import annotations

import json
from dataclasses import fields, replace
from typing import Any

from _hsvcs_fmu.analysis.manoeuvre import SIGNALS, Manoeuvre, ascent
from _hsvcs_fmu.fmu.slave import read_build_info
from _hsvcs_fmu.fmu.variables import VarSpec, enrich_model_description
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment

TYPES = {
    "alpha": "Angle",
    "alpha_dot": "AngularVelocity",
    "alpha_ddot": "AngularAcceleration",
    "h_dot": "Velocity",
    "h_ddot": "Acceleration",
    "mach": "MachNumber",
    "q_inf": "Pressure",
    "a_inf": "Velocity",
    "delta_T": "TemperatureDifference",
    "alpha_mean": "Angle",
    "alpha_amplitude": "Angle",
    "plunge_amplitude": "Length",
    "mach_start": "MachNumber",
    "mach_end": "MachNumber",
    "altitude_start": "Length",
    "altitude_end": "Length",
    "t_ref_start": "TemperatureDifference",
    "t_ref_end": "TemperatureDifference",
}
PARAMETERS = {
    "duration": "length of the Mach, altitude and heating ramps [s]",
    "alpha_mean": "mean pitch angle [rad]",
    "alpha_amplitude": "pitch oscillation amplitude [rad]",
    "alpha_frequency": "pitch oscillation frequency [Hz]",
    "plunge_amplitude": "plunge oscillation amplitude (down positive) [m]",
    "plunge_frequency": "plunge oscillation frequency [Hz]",
    "mach_start": "Mach number at t = 0 [1]",
    "mach_end": "Mach number at the end of the ramp [1]",
    "altitude_start": "geometric altitude at t = 0 [m]",
    "altitude_end": "geometric altitude at the end of the ramp [m]",
    "t_ref_start": "surface heating T_ref at t = 0 [K]",
    "t_ref_end": "surface heating T_ref at the end of the ramp [K]",
}
DESCRIPTIONS = {
    "alpha": "rigid pitch angle, nose up positive",
    "alpha_dot": "pitch rate",
    "alpha_ddot": "pitch acceleration",
    "h_dot": "plunge velocity, down positive",
    "h_ddot": "plunge acceleration, down positive",
    "mach": "free-stream Mach number",
    "q_inf": "free-stream dynamic pressure (standard atmosphere)",
    "a_inf": "free-stream speed of sound (standard atmosphere)",
    "delta_T": "surface heating T_ref (temperature rise)",
}


class VehicleTrajectory(Fmi2Slave):
    author = "hsvcs project"
    description = "Rigid pitch-plunge vehicle ascent producing the HSVControlSurface inputs (SI)"
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=1e-3)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        # hsvcs' version at build time (resources/hsvcs_fmu.json, written by hsvcs.build)
        self.version = read_build_info(self.resources)["version"]
        base = ascent()
        self.time = 0.0
        for name, text in PARAMETERS.items():
            setattr(self, name, float(getattr(base, name)))
            self.register_variable(
                Real(
                    name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=text,
                )
            )
        for i, name in enumerate(SIGNALS):
            self.register_variable(
                Real(
                    name,
                    causality=Fmi2Causality.output,
                    variability=Fmi2Variability.continuous,
                    description=DESCRIPTIONS[name],
                    getter=lambda i=i: self._values[i],
                )
            )
        self._manoeuvre = base
        # the signals at self.time, SIGNALS order (Manoeuvre.scalar_inputs: floats, no
        # numpy or scipy call per step)
        self._values: tuple[float, ...] = base.scalar_inputs(0.0)

    def to_xml(self, model_options: dict[str, str] | None = None):
        base = ascent()
        specs = [
            VarSpec(k, "Real", "parameter", text, float(getattr(base, k)), TYPES.get(k))
            for k, text in PARAMETERS.items()
        ]
        specs += [
            VarSpec(
                k,
                "Real",
                "output",
                DESCRIPTIONS[k],
                None,
                TYPES[k],
                initial_depends_on=tuple(PARAMETERS),
            )
            for k in SIGNALS
        ]
        return enrich_model_description(super().to_xml(model_options or {}), specs)

    def _update(self) -> None:
        self._values = self._manoeuvre.scalar_inputs(self.time)

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        self.time = float(start_time)

    def exit_initialization_mode(self) -> None:
        known = {f.name for f in fields(Manoeuvre)}
        try:
            self._manoeuvre = replace(
                ascent(), **{k: getattr(self, k) for k in PARAMETERS if k in known}
            )
            self._update()
            self._failed = ""
        except Exception as exc:  # e.g. an altitude outside the standard atmosphere
            self._failed = str(exc)
            self.log(f"VehicleTrajectory: invalid parameters: {exc}")

    # FMU state: the time and the parameters determine everything
    def _get_fmu_state(self) -> dict[str, Any]:
        return {"time": self.time, **{k: getattr(self, k) for k in PARAMETERS}}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        for k in PARAMETERS:
            setattr(self, k, float(state[k]))
        self.exit_initialization_mode()
        self.time = float(state["time"])
        self._update()

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return json.dumps(state).encode()

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return json.loads(bytes(state).decode())

    def do_step(self, current_time: float, step_size: float) -> bool:
        if getattr(self, "_failed", ""):
            self.log(f"VehicleTrajectory: not stepping, invalid parameters: {self._failed}")
            return False
        try:
            self.time = current_time + step_size
            self._update()
        except Exception as exc:  # never raise into pythonfmu (fmi2Fatal)
            self.log(f"VehicleTrajectory: step at t = {current_time:g} s failed: {exc}")
            return False
        return True
