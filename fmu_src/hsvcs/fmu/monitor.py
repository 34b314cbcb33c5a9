"""Input checks and validity warnings of the FMU (its "validity monitor").

:class:`ValidityMonitor` turns the current inputs into

- *errors*: an input outside its range of :mod:`hsvcs.model.limits` (as declared in
  the variable table) or not a finite number; the FMU rejects the step;
- *warnings*: the flight condition is outside piston theory's validity range
  (:func:`hsvcs.model.limits.validity_issues`) or the plate is at or past its buckling
  temperature. Each warning is issued once per *episode*: when its condition
  starts to hold, again only after it has cleared.

The thresholds and ranges live in :mod:`hsvcs.model.limits`; the message texts here are
shared by the pythonfmu FMU and the native FMU (:data:`WARNING_TEXTS`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from ..model import edgeflow
from ..model.aero import local_validity_issues
from ..model.limits import (
    MACH_ALPHA_MAX,
    MACH_MIN,
    MACH_THICKNESS_MAX,
    InputError,
    validity_issues,
)
from .variables import VarSpec

#: warning kinds, in the order they are checked
WARNING_KINDS = ("mach_low", "mach_thickness", "mach_alpha", "buckled")

#: warning texts: ``str.format`` templates over mach, alpha, delta_T, tau_w, t_buckling
#: and issue (the text of hsvcs.model.limits.validity_issues)
WARNING_TEXTS: dict[str, str] = {
    "mach_low": (
        "input 'mach' = {mach!r} is below {mach_min:g}: piston theory is not valid "
        "there (valid for mach >= 2..3); results are unreliable"
    ),
    "mach_thickness": (
        "input 'mach' = {mach!r} (airfoil thickness_ratio = {tau_w!r}): {issue}; "
        "results are less accurate"
    ),
    "mach_alpha": (
        "inputs 'mach' = {mach!r}, 'alpha' = {alpha!r} rad: {issue}; results are less accurate"
    ),
    "buckled": (
        "input 'delta_T' = {delta_T!r} K is at or beyond the thermal buckling "
        "temperature {t_buckling:.6g} K: buckled = true. The linear model is not "
        "meaningful past buckling (the outputs are the response of the unstable "
        "linearization)"
    ),
}

#: aero_theory = 'local': local piston theory's own warning (a near-sonic face), reported
#: under the kind "mach_low" (docs/model.md, "Local piston theory")
LOCAL_WARNING_TEXT = (
    "inputs 'mach' = {mach!r}, 'alpha' = {alpha!r} rad: {issue}; results are unreliable"
)

Log = Callable[[str], None]


class ValidityMonitor:
    """Checks the FMU inputs (``names`` in ``inputs`` order) against their specs.

    ``thickness_ratio``: the airfoil's tau_w; ``buckling_t_ref`` [K]: None if the
    plate cannot buckle. :attr:`warned` holds which warnings are active (part of the
    FMU state).
    """

    def __init__(
        self,
        specs: Sequence[VarSpec],
        thickness_ratio: float,
        buckling_t_ref: float | None,
        theory: str = "classical",
    ) -> None:
        self.theory = theory
        self._local: tuple[tuple[float, float], str | None, dict[str, str]] | None = None
        self.specs = list(specs)
        self.names = [s.name for s in self.specs]
        idx = {n: i for i, n in enumerate(self.names)}
        self._i_mach, self._i_alpha, self._i_T = idx["mach"], idx["alpha"], idx["delta_T"]
        self.tau_w = float(thickness_ratio)
        self.t_buckling = buckling_t_ref
        self._ranges = [
            (i, s.range) for i, s in enumerate(self.specs) if s.min is not None or s.max is not None
        ]
        # the same ranges as closed intervals of floats (fast path of valid())
        self._closed = [
            (
                i,
                -math.inf
                if r.lo is None
                else (math.nextafter(r.lo, math.inf) if r.lo_open else r.lo),
                math.inf
                if r.hi is None
                else (math.nextafter(r.hi, -math.inf) if r.hi_open else r.hi),
            )
            for i, r in self._ranges
        ]
        self.warned: dict[str, bool] = dict.fromkeys(WARNING_KINDS, False)
        #: local piston theory: valid()'s edge-flow verdict on the inputs (in their ranges,
        #: None: the flow exists, else why not) from another implementation of the same
        #: edge flow (the compiled runtime's, whose step then finds it computed), or None:
        #: this module's (hsvcs.model.edgeflow), which also gives errors()' messages
        self.edge_check: Callable[[Sequence[float]], str | None] | None = None

    # -- errors ---------------------------------------------------------------------
    def valid(self, inputs: Sequence[float]) -> bool:
        """True if every input is finite and inside its range (fast path)."""
        if not math.isfinite(sum(inputs)) and not all(map(math.isfinite, inputs)):
            return False  # (a finite sum can overflow: then check each)
        for i, lo, hi in self._closed:
            if not lo <= inputs[i] <= hi:
                return False
        if self.theory == "local":
            if self.edge_check is not None:
                return self.edge_check(inputs) is None
            return self._local_flow(inputs[self._i_mach], inputs[self._i_alpha])[0] is None
        return True

    def _local_flow(self, mach: float, alpha: float) -> tuple[str | None, dict[str, str]]:
        """aero_theory = 'local': (the error of the edge flow at (mach, alpha) or None, its
        warnings) -- a detached shock (the message of edgeflow.detachment) or an expansion
        to vacuum is an error; cached for the last (mach, alpha)."""
        key = (mach, alpha)
        if self._local is None or self._local[0] != key:
            why = edgeflow.detachment(mach, alpha, self.tau_w) if mach > 1.0 else None
            issues: dict[str, str] = {}
            if why is None:
                try:
                    issues = local_validity_issues(mach, self.tau_w, alpha)
                except InputError as exc:
                    why = str(exc)
            self._local = (key, why, issues)
        return self._local[1], self._local[2]

    def errors(self, inputs: Sequence[float]) -> list[str]:
        """One message per invalid input (empty if all are valid)."""
        out = []
        for s, v in zip(self.specs, inputs, strict=False):
            if not math.isfinite(v) or not s.range.contains(v):
                out.append(s.range.message(f"input '{s.name}'", v))
        if not out and self.theory == "local":
            why = self._local_flow(inputs[self._i_mach], inputs[self._i_alpha])[0]
            if why is None and self.edge_check is not None:  # (a verdict at a rounding edge)
                why = self.edge_check(inputs)
            if why is not None:
                out.append(why)
        return out

    # -- warnings -------------------------------------------------------------------
    def active(self, inputs: Sequence[float]) -> dict[str, str]:
        """The warnings that hold for ``inputs``: kind -> message."""
        mach, alpha, T = inputs[self._i_mach], inputs[self._i_alpha], inputs[self._i_T]
        tb = self.t_buckling
        if self.theory == "local":
            local = self._local_flow(mach, alpha)[1]
            out = {}
            if "local_mach_low" in local:
                out["mach_low"] = LOCAL_WARNING_TEXT.format(
                    mach=mach, alpha=alpha, issue=local["local_mach_low"]
                )
            if tb is not None and T >= tb:
                out["buckled"] = WARNING_TEXTS["buckled"].format(delta_T=T, t_buckling=tb)
            return out
        issues = validity_issues(mach, self.tau_w, alpha)
        if tb is not None and T >= tb:
            issues["buckled"] = ""
        return {
            k: WARNING_TEXTS[k].format(
                mach=mach,
                alpha=alpha,
                delta_T=T,
                tau_w=self.tau_w,
                t_buckling=tb,
                mach_min=MACH_MIN,
                issue=v,
            )
            for k, v in issues.items()
        }

    def update(self, inputs: Sequence[float], log: Log) -> bool:
        """Log each warning whose episode starts with ``inputs``; True if any was logged."""
        mach, T = inputs[self._i_mach], inputs[self._i_T]
        if self.theory == "local":
            quiet = not self._local_flow(mach, inputs[self._i_alpha])[1] and (
                self.t_buckling is None or T < self.t_buckling
            )
        else:
            quiet = (
                mach >= MACH_MIN
                and mach * self.tau_w <= MACH_THICKNESS_MAX
                and abs(mach * inputs[self._i_alpha]) <= MACH_ALPHA_MAX
                and (self.t_buckling is None or T < self.t_buckling)
            )
        if quiet and not any(self.warned.values()):
            return False  # the common case, tested inline
        now = self.active(inputs)
        logged = False
        for k in WARNING_KINDS:
            if k in now and not self.warned[k]:
                log(now[k] + " (reported once until the condition clears).")
                logged = True
        # a new dict, never changed in place: a caller can keep the old one to undo
        self.warned = {k: k in now for k in WARNING_KINDS}
        return logged

    def restore(self, warned: Mapping[str, bool]) -> None:
        self.warned = {k: bool(warned.get(k, False)) for k in WARNING_KINDS}
