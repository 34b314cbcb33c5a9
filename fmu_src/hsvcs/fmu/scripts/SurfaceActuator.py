"""SurfaceActuator: FMI 2.0 co-simulation slave (pythonfmu): the closed-loop example's
servo that holds the control surface at its commanded deflection against the hinge
moment (docs/vehicle_loop.md).

A position servo of finite stiffness on the surface's rotational inertia J about its
pivot line (SI; deflection delta nose up positive, the same sense as the surface's
alpha and pivot_moment):

    J delta'' = K (delta_ref - delta) - C delta' + H,   K = J omega^2,  C = 2 zeta omega J

H = hinge_moment [N m] (input: the surface's pivot_moment, nose up; it aids a positive
deflection, so a static hinge moment H moves the surface by H / K). The rate limit acts
on the servo's reference: delta_ref follows delta_cmd at |delta_ref'| <= rate_limit
(a flow-limited valve), and delta_ref is held within +-deflection_limit.
Built by :func:`hsvcs.build.build_actuator`.
"""

from __future__ import annotations

import math

from loop_slave import LoopSlave

# J of the shipped square plate about its mid-chord pivot: rho h_p a c_r^3 / 12 with
# rho = 550 kg/m3, h_p = 0.07 m, a = c_r = 3.15 m (docs/model.md section 2): 316 kg m2
PLATE_INERTIA = 550.0 * 0.07 * 3.15 * 3.15**3 / 12.0
PARAMETERS = {
    "inertia": (
        PLATE_INERTIA,
        "rotational inertia J of surface and drive [kg m2]",
        None,
        (1e-6, None),
    ),
    "frequency": (10.0, "servo natural frequency omega / (2 pi) [Hz]", None, (1e-3, 1e3)),
    "damping_ratio": (0.7, "servo damping ratio zeta [1]", "Ratio", (0.0, 10.0)),
    "rate_limit": (
        math.radians(60.0),
        "largest rate of the servo reference [rad/s]",
        "AngularVelocity",
        (1e-6, None),
    ),
    "deflection_limit": (math.radians(20.0), "largest |delta_ref| [rad]", "Angle", (0.0, 1.0)),
}
INPUTS = {
    "delta_cmd": (0.0, "commanded deflection, nose up positive [rad]", "Angle", (-1.0, 1.0)),
    "hinge_moment": (
        0.0,
        "aerodynamic hinge moment on the surface, nose up [N m]",
        "Torque",
        (None, None),
    ),
}
OUTPUTS = {
    "delta": ("surface deflection, nose up positive [rad]", "Angle"),
    "delta_dot": ("deflection rate [rad/s]", "AngularVelocity"),
    "delta_ddot": ("deflection acceleration (at the held inputs) [rad/s2]", "AngularAcceleration"),
    "delta_ref": ("rate-limited servo reference [rad]", "Angle"),
    "servo_torque": (
        "torque of the servo on the surface K (delta_ref - delta) - C delta' [N m]",
        "Torque",
    ),
}


class SurfaceActuator(LoopSlave):
    description = (
        "Second-order position servo of the control surface, rate-limited, hinge-moment load (SI)"
    )
    PARAMETERS = PARAMETERS
    INPUTS = INPUTS
    OUTPUTS = OUTPUTS
    STATES = ("delta", "delta_dot", "delta_ref")

    def begin_step(self, t: float, h: float, x: list[float]) -> list[float]:
        w = 2 * math.pi * self.frequency
        self._k = self.inertia * w * w
        self._c = 2 * self.damping_ratio * w * self.inertia
        if h > 0:  # the reference moves towards the held command, at most rate_limit h
            lim, step = self.deflection_limit, self.rate_limit * h
            target = min(lim, max(-lim, self.delta_cmd))
            x[2] += min(step, max(-step, target - x[2]))
        return x

    def _torque(self, x: list[float]) -> float:
        return self._k * (x[2] - x[0]) - self._c * x[1]

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        return [x[1], (self._torque(x) + self.hinge_moment) / self.inertia, 0.0]

    def outputs(self, t: float, x: list[float]) -> dict[str, float]:
        self.begin_step(t, 0.0, x)
        return {
            "delta": x[0],
            "delta_dot": x[1],
            "delta_ddot": self.derivatives(t, x)[1],
            "delta_ref": x[2],
            "servo_torque": self._torque(x),
        }
