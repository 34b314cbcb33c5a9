"""RigidVehicle: FMI 2.0 co-simulation slave (pythonfmu): the closed-loop example's rigid
air-breathing hypersonic vehicle (longitudinal short period + flight path) with its
pitch-attitude controller; it computes the nine inputs of HSVControlSurface and takes
the surface's lift and pivot moment back (docs/vehicle_loop.md states the equations,
the data and their sources).

Small perturbations about the trim flight of the ascent schedule (Mach, altitude and
T_ref ramps of ``hsvcs.analysis.manoeuvre.ascent``; q_inf, a_inf of the standard
atmosphere; speed V = Mach a_inf, held over each step), constant speed, gravity and
thrust perturbations neglected. States: pitch attitude theta, pitch rate q, flight-path
angle gamma (rad, rad/s, rad; nose up / climb positive); alpha_v = theta - gamma.

    m V gamma' = q_inf S CL_alpha alpha_v + n L_s
    I q'       = q_inf S c (Cm_alpha alpha_v + Cm_q c q / (2 V)) + n (M_p - l L_s)
    theta'     = q

L_s = lift [N, up] and M_p = pivot_moment [N m, nose up] of one surface (inputs), n
surfaces, pivot l metres aft of the centre of gravity. Controller (nose-up surface
deflection delta positive): delta_cmd = k_theta (theta - theta_cmd) + k_q q, with
theta_cmd = theta_step for t_step <= t < t_return (else 0). The surface's inputs in the
trim flight-path frame: alpha = theta + delta, alpha_dot = q + delta_dot,
alpha_ddot = q' + delta_ddot, h_dot = -V gamma + l q, h_ddot = -V gamma' + l q' (down
positive): its piston-theory incidence alpha + h_dot / V is alpha_v + delta + l q / V.
Built by :func:`hsvcs.build.build_rigid_vehicle`.
"""

from __future__ import annotations

import math

from _hsvcs_fmu.analysis.manoeuvre import Manoeuvre, ascent
from loop_slave import LoopSlave

# Winged-cone data (Shaughnessy et al., NASA TM-102610, 1990, as given by Wang & Stengel,
# J. Guid. Control Dyn. 23(4), 2000): 9375 slug, 7e6 slug ft^2, 3603 ft^2, 80 ft; SI here.
SLUG, FT = 14.593903, 0.3048
_A = ascent()
_POS = (0.0, None)
PARAMETERS = {
    "mass": (9375 * SLUG, "vehicle mass m [kg]", None, (1.0, None)),
    "pitch_inertia": (7e6 * SLUG * FT**2, "pitch moment of inertia I [kg m2]", None, (1.0, None)),
    "ref_area": (3603 * FT**2, "aerodynamic reference area S [m2]", None, (1e-3, None)),
    "ref_chord": (80 * FT, "mean aerodynamic chord c [m]", "Length", (1e-3, None)),
    "CL_alpha": (0.6203, "vehicle lift-curve slope [1/rad]", None, (None, None)),
    "Cm_alpha": (0.036617, "vehicle pitch-moment slope, + = unstable [1/rad]", None, (None, None)),
    "Cm_q": (-0.2289, "vehicle pitch-damping derivative (per c q / (2 V)) [1]", None, (None, None)),
    "pivot_arm": (20.0, "surface pivot station aft of the centre of gravity l [m]", "Length", _POS),
    "n_surfaces": (2.0, "number of identical surfaces driven together [1]", None, (0.0, 10.0)),
    "k_theta": (4.0, "controller pitch-attitude gain [rad/rad]", None, (None, None)),
    "k_q": (1.0, "controller pitch-rate gain [rad/(rad/s)] = [s]", None, (None, None)),
    "theta_step": (math.radians(1.0), "pitch-attitude command step [rad]", "Angle", (-0.2, 0.2)),
    "t_step": (1.0, "time of the command step [s]", "Time", _POS),
    "t_return": (15.0, "time the command returns to 0 [s]", "Time", _POS),
    "duration": (
        _A.duration,
        "length of the Mach, altitude and heating ramps [s]",
        "Time",
        (1e-3, None),
    ),
    "mach_start": (_A.mach_start, "trim Mach number at t = 0 [1]", "MachNumber", (1.0, None)),
    "mach_end": (
        _A.mach_end,
        "trim Mach number at the end of the ramp [1]",
        "MachNumber",
        (1.0, None),
    ),
    "altitude_start": (_A.altitude_start, "trim altitude at t = 0 [m]", "Length", (0.0, 80000.0)),
    "altitude_end": (
        _A.altitude_end,
        "trim altitude at the end of the ramp [m]",
        "Length",
        (0.0, 80000.0),
    ),
    "t_ref_start": (
        _A.t_ref_start,
        "surface heating T_ref at t = 0 [K]",
        "TemperatureDifference",
        _POS,
    ),
    "t_ref_end": (
        _A.t_ref_end,
        "surface heating T_ref at the end of the ramp [K]",
        "TemperatureDifference",
        _POS,
    ),
}
INPUTS = {
    "lift": (0.0, "lift of one surface, up positive [N]", "Force", (None, None)),
    "pivot_moment": (
        0.0,
        "moment of one surface about its pivot, nose up [N m]",
        "Torque",
        (None, None),
    ),
    "delta": (0.0, "actuator deflection, nose up positive [rad]", "Angle", (-1.0, 1.0)),
    "delta_dot": (0.0, "actuator deflection rate [rad/s]", "AngularVelocity", (None, None)),
    "delta_ddot": (
        0.0,
        "actuator deflection acceleration [rad/s2]",
        "AngularAcceleration",
        (None, None),
    ),
}
OUTPUTS = {
    "alpha": ("surface pitch theta + delta, nose up [rad]", "Angle"),
    "alpha_dot": ("surface pitch rate q + delta_dot [rad/s]", "AngularVelocity"),
    "alpha_ddot": ("surface pitch acceleration q' + delta_ddot [rad/s2]", "AngularAcceleration"),
    "h_dot": ("pivot plunge velocity -V gamma + l q, down positive [m/s]", "Velocity"),
    "h_ddot": ("pivot plunge acceleration -V gamma' + l q', down positive [m/s2]", "Acceleration"),
    "mach": ("trim Mach number [1]", "MachNumber"),
    "q_inf": ("free-stream dynamic pressure (standard atmosphere) [Pa]", "Pressure"),
    "a_inf": ("free-stream speed of sound (standard atmosphere) [m/s]", "Velocity"),
    "delta_T": ("surface heating T_ref [K]", "TemperatureDifference"),
    "delta_cmd": ("commanded surface deflection, nose up [rad]", "Angle"),
    "theta": ("pitch attitude perturbation, nose up [rad]", "Angle"),
    "theta_cmd": ("commanded pitch attitude perturbation [rad]", "Angle"),
    "pitch_rate": ("pitch rate q, nose up [rad/s]", "AngularVelocity"),
    "gamma": ("flight-path angle perturbation, climb positive [rad]", "Angle"),
    "alpha_vehicle": ("vehicle angle-of-attack perturbation theta - gamma [rad]", "Angle"),
}

#: the parameters of the trim schedule (fields of hsvcs.analysis.manoeuvre.Manoeuvre)
SCHEDULE = tuple(k for k in PARAMETERS if k in Manoeuvre.__dataclass_fields__)


class RigidVehicle(LoopSlave):
    description = (
        "Rigid hypersonic vehicle, short period + flight path, pitch-attitude controller (SI)"
    )
    PARAMETERS = PARAMETERS
    INPUTS = INPUTS
    OUTPUTS = OUTPUTS
    STATES = ("theta", "q", "gamma")

    def __init__(self, **kwargs) -> None:
        self._cond: tuple[tuple[float, ...], dict[str, float]] = ((), {})
        self._schedule: tuple[tuple[float, ...], Manoeuvre | None] = ((), None)
        super().__init__(**kwargs)

    def _condition(self, t: float) -> dict[str, float]:
        """Trim flight condition at t (evaluated once per communication point; the
        schedule is rebuilt only when its parameters change)."""
        key = tuple(float(getattr(self, k)) for k in SCHEDULE)
        if self._schedule[0] != key or self._schedule[1] is None:
            m = Manoeuvre(
                alpha_amplitude=0.0, plunge_amplitude=0.0, **dict(zip(SCHEDULE, key, strict=True))
            )
            self._schedule = (key, m)
        # keyed by the time in whole nanoseconds (libcosim's unit): the end of one step and
        # the start of the next (t + h, and the master's next time) share one evaluation
        ns = (round(t * 1e9), *key)
        if self._cond[0] != ns:
            s = self._schedule[1].inputs(t)
            self._cond = (ns, {k: float(s[k]) for k in ("mach", "q_inf", "a_inf", "delta_T")})
        return self._cond[1]

    def begin_step(self, t: float, h: float, x: list[float]) -> list[float]:
        c = self._condition(t)  # held over the step (ZOH)
        self._qs = c["q_inf"] * self.ref_area
        self._v = c["mach"] * c["a_inf"]
        return x

    def _rates(self, t: float, x: list[float]) -> tuple[float, float, float]:
        theta, q, gamma = x
        alpha_v = theta - gamma
        n, l_arm, c = self.n_surfaces, self.pivot_arm, self.ref_chord
        lift = self._qs * self.CL_alpha * alpha_v + n * self.lift
        moment = self._qs * c * (self.Cm_alpha * alpha_v + self.Cm_q * c * q / (2 * self._v))
        moment += n * (self.pivot_moment - l_arm * self.lift)
        return q, moment / self.pitch_inertia, lift / (self.mass * self._v)

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        return list(self._rates(t, x))

    def theta_cmd(self, t: float) -> float:
        return self.theta_step if self.t_step <= t < self.t_return else 0.0

    def outputs(self, t: float, x: list[float]) -> dict[str, float]:
        self.begin_step(t, 0.0, x)  # the condition at t (also held over the next step)
        theta, q, gamma = x
        _, q_dot, gamma_dot = self._rates(t, x)
        c = self._condition(t)
        v, l_arm = self._v, self.pivot_arm
        cmd = self.theta_cmd(t)
        return {
            "alpha": theta + self.delta,
            "alpha_dot": q + self.delta_dot,
            "alpha_ddot": q_dot + self.delta_ddot,
            "h_dot": -v * gamma + l_arm * q,
            "h_ddot": -v * gamma_dot + l_arm * q_dot,
            **c,
            "delta_cmd": self.k_theta * (theta - cmd) + self.k_q * q,
            "theta": theta,
            "theta_cmd": cmd,
            "pitch_rate": q,
            "gamma": gamma,
            "alpha_vehicle": theta - gamma,
        }
