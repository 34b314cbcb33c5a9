"""Allowed ranges and validity thresholds: the one place the model's limits live.

Two kinds of limit (docs/model.md §10, "Validity ranges and input limits"):

- *ranges*: a value outside is an error (a configuration key, a flight input,
  a CLI option, a trajectory cell, a Python argument, an FMU parameter):
  :class:`Range`, whose :meth:`Range.check` raises :class:`RangeError` naming
  the quantity, the value and the allowed range, in one line;
- *validity thresholds* of piston theory: a condition beyond them is computed
  but reported as a warning (:func:`validity_issues`).

The FMU (its variable table, input checks and warnings), the configuration
loader, the trajectory reader, the Python API and the command line all take
their numbers from here.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "InputError",
    "Range",
    "RangeError",
    "MACH_INPUT",
    "Q_INF",
    "A_INF",
    "ALPHA",
    "DELTA_T",
    "ALTITUDE",
    "MACH_MAX_SEARCH",
    "MACH_MIN",
    "MACH_THICKNESS_MAX",
    "MACH_ALPHA_MAX",
    "validity_issues",
    "TAPER_MIN",
    "TAPER_MAX",
    "TAPER",
    "SWEEP_MAX",
    "PLATE_THICKNESS_MIN",
    "TERMS_MAX",
    "N_MODES_MAX",
    "PISTON_ORDERS",
    "TERMS",
    "N_MODES",
    "PISTON_ORDER",
    "COUNT",
    "check_array",
]


class InputError(ValueError):
    """A user mistake (a value, a file, a missing optional package): the message is
    one line naming what is wrong; the command line prints it without a traceback."""


class RangeError(InputError):
    """A number outside its allowed range (or not a finite number)."""


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class Range:
    """An interval of allowed values; ``None`` bounds are unbounded.

    ``lo_open``/``hi_open``: the bound itself is excluded (``a_inf > 0``);
    ``integer``: only integers. Values must also be finite numbers.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    why: str = ""  # appended to the message, e.g. "piston theory needs supersonic flow"
    integer: bool = False

    def contains(self, value: float) -> bool:
        """True if ``value`` is a finite number inside the range (an integer if required)."""
        if not math.isfinite(value) or (self.integer and value != int(value)):
            return False
        if self.lo is not None and (value < self.lo or (self.lo_open and value <= self.lo)):
            return False
        return self.hi is None or not (value > self.hi or (self.hi_open and value >= self.hi))

    def text(self) -> str:
        """The range in interval notation, e.g. ``[1, inf)`` or ``(0, inf) m/s``."""
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        left = "(" if self.lo is None or self.lo_open else "["
        right = ")" if self.hi is None or self.hi_open else "]"
        unit = f" {self.unit}" if self.unit and self.unit != "1" else ""
        kind = " (integers)" if self.integer else ""
        return f"{left}{lo}, {hi}{right}{unit}{kind}"

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is not allowed, starting with the value (None: allowed)."""
        kind = "an integer" if self.integer else "a number"
        if not _is_number(value) or (self.integer and not isinstance(value, numbers.Integral)):
            return f"{value!r} is not {kind} (allowed: {self.text()})"
        v = float(value)
        if not math.isfinite(v):
            return f"{value!r} is not a finite number (allowed: {self.text()})"
        if not self.contains(v):
            why = f" ({self.why})" if self.why else ""
            return f"{value!r} is outside the allowed range {self.text()}{why}"
        return None

    def message(self, what: str, value: Any) -> str:
        """One-line error text for ``value`` of ``what`` (e.g. "--mach", "planform.taper")."""
        return f"{what} = {self.problem(value) or f'{value!r} is allowed'}"

    def check(self, what: str, value: Any) -> Any:
        """Return ``value`` as float (int if ``integer``); raise :class:`RangeError` naming
        ``what``, the value and the range if it is not a number inside the range.
        Strings and booleans are not numbers (see :meth:`parse` for text)."""
        bad = self.problem(value)
        if bad is not None:
            raise RangeError(f"{what} = {bad}")
        return int(value) if self.integer else float(value)

    def parse(self, what: str, text: str) -> Any:
        """:meth:`check` for a number written as text (a CLI option, a CSV cell)."""
        try:
            value: Any = int(text) if self.integer else float(text)
        except (TypeError, ValueError):
            raise RangeError(
                f"{what} = {text!r} is not {'an integer' if self.integer else 'a number'} "
                f"(allowed: {self.text()})"
            ) from None
        return self.check(what, value)

    def argtype(self) -> Callable[[str], Any]:
        """An argparse ``type=``: parses and checks the option's text (argparse names the
        option in its one-line error)."""
        import argparse

        def convert(text: str) -> Any:
            try:
                return self.parse("", text)
            except RangeError as exc:
                msg = str(exc)[len(" = ") :]
                head = msg.split(" is ", 1)
                raise argparse.ArgumentTypeError(
                    f"{text} is {head[1]}" if len(head) == 2 else msg
                ) from None

        convert.__name__ = "integer" if self.integer else "number"
        return convert


def check_array(what: str, values: Any, rng: Range) -> np.ndarray:
    """``values`` (scalar or array) as a float array; RangeError naming the first element
    outside ``rng`` (``what[i]`` for arrays of more than one element)."""
    a = np.asarray(values)
    if a.dtype.kind in "iuf":
        f = a.astype(float)
        ok = np.isfinite(f)
        if rng.lo is not None:
            ok &= (f > rng.lo) if rng.lo_open else (f >= rng.lo)
        if rng.hi is not None:
            ok &= (f < rng.hi) if rng.hi_open else (f <= rng.hi)
        if rng.integer:
            ok &= np.where(np.isfinite(f), f == np.round(f), False) & (a.dtype.kind != "f")
        if ok.all():
            return f
        bad = int(np.argmin(ok.ravel()))
    else:
        bad = next(i for i, v in enumerate(a.ravel()) if rng.problem(v) is not None)
    rng.check(what if a.size == 1 else f"{what}[{bad}]", a.ravel()[bad].item())
    raise AssertionError("unreachable")  # pragma: no cover


# -- flight condition (FMU inputs, CLI options, trajectory columns) ------------------
#: Mach number: piston theory needs supersonic flow (below MACH_MIN it only warns)
MACH_INPUT = Range(1.0, None, why="piston theory needs supersonic flow")
#: dynamic pressure q_inf [Pa]
Q_INF = Range(0.0, None, unit="Pa")
#: speed of sound a_inf [m/s]
A_INF = Range(0.0, None, lo_open=True, unit="m/s")
#: rigid pitch angle alpha [rad]
ALPHA = Range(-0.5 * math.pi, 0.5 * math.pi, unit="rad")
#: temperature rise T_ref of the heating profile [K] (a finite number; negative = cooling)
DELTA_T = Range(unit="K")
#: interval [s] between updates of the FMU's computed temperature field: the structure
#: lags the field by up to this, against thermal time scales of seconds
THERMAL_STEP = Range(
    0.0, 1.0, lo_open=True, unit="s", why="the structure lags the field by up to it"
)
#: geometric altitude [m]: the range of the standard atmosphere (ambiance, ISO 2533)
ALTITUDE = Range(-5004.0, 81020.0, unit="m", why="the standard atmosphere's range")
#: upper end of a Mach search
MACH_MAX_SEARCH = Range(1.0, 1e3, lo_open=True)
#: counts given by a user (number of frequencies, temperatures, grid points, ...)
COUNT = Range(1, None, integer=True)

# -- validity of piston theory (warnings, docs/model.md "Aerodynamics") ---------------
#: piston theory is valid for roughly M >= 2-3: below MACH_MIN it is not
MACH_MIN = 2.0
#: ... and for M tau_w and |M alpha| "not too large": above these it loses accuracy
MACH_THICKNESS_MAX = 1.0
MACH_ALPHA_MAX = 1.0


def validity_issues(mach: float, thickness_ratio: float, alpha: float = 0.0) -> dict[str, str]:
    """Where piston theory is outside its validity range, as ``{kind: message}``
    (empty: valid). Kinds: ``"mach_low"`` (M < MACH_MIN), ``"mach_thickness"``
    (M tau_w > MACH_THICKNESS_MAX), ``"mach_alpha"`` (|M alpha| > MACH_ALPHA_MAX).
    Issues no warnings: the caller decides how to report."""
    issues = {}
    if mach < MACH_MIN:
        issues["mach_low"] = (
            f"mach = {mach:g} < {MACH_MIN:g}: piston theory is not valid (use M >= 2-3)"
        )
    if mach * thickness_ratio > MACH_THICKNESS_MAX:
        issues["mach_thickness"] = (
            f"mach * thickness_ratio = {mach * thickness_ratio:g} > "
            f"{MACH_THICKNESS_MAX:g}: piston theory loses accuracy"
        )
    if abs(mach * alpha) > MACH_ALPHA_MAX:
        issues["mach_alpha"] = (
            f"|mach * alpha| = {abs(mach * alpha):g} > {MACH_ALPHA_MAX:g}: "
            f"piston theory loses accuracy"
        )
    return issues


# -- configuration ranges that do not depend on other values ---------------------------
TAPER_MIN = 0.0  #: taper > TAPER_MIN (exclusive)
TAPER_MAX = 1.0  #: taper <= TAPER_MAX
#: taper ratio r = c_tip / c_r in (0, 1]: the one range of the configuration key, the FMU
#: parameter (whose modelDescription can state only min/max: its description names the
#: open end) and the sweep grid
TAPER = Range(TAPER_MIN, TAPER_MAX, lo_open=True)
SWEEP_MAX = math.radians(60.0)  #: |sweep| < SWEEP_MAX [rad] (exclusive)
PLATE_THICKNESS_MIN = 0.0  #: plate_thickness > PLATE_THICKNESS_MIN [m] (exclusive)
TERMS_MAX = 14  #: 1 <= terms, stress_terms <= TERMS_MAX
N_MODES_MAX = TERMS_MAX**2  #: 0 <= n_modes <= terms^2 <= N_MODES_MAX (0 = full Ritz basis)
PISTON_ORDERS = (1, 3)  #: piston_order in [1, 3]
TERMS = Range(1, TERMS_MAX, integer=True)  #: terms, stress_terms
N_MODES = Range(0, N_MODES_MAX, integer=True, why="0 = full Ritz basis")  #: n_modes
PISTON_ORDER = Range(*PISTON_ORDERS, integer=True)  #: piston_order
