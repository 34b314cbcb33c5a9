"""The pythonfmu FMU's C fast path (issue 21; docs/fmu.md, "Fast path").

The FMU's binary shim (``fmi2_shim.c``, :mod:`hsvcs.fmu.shim`) keeps one
:class:`FastBlock` per instance. The Python slave (:class:`hsvcs.fmu.slave.SlaveCore`)
finds it while it is constructed (during the forwarded fmi2Instantiate or fmi2Reset:
:func:`attach`) and, after each step on the compiled runtime, publishes its state there
and arms it. The shim then serves fmi2SetReal of the inputs, fmi2DoStep and fmi2GetReal
of the outputs itself (one hsvrt_step call on the slave's own buffers) until anything
else happens; before it forwards a call it calls the block's ``sync`` callback
(:data:`SYNC`), by which the slave takes the state back: 0, or nonzero if it could not
(the shim then returns fmi2Error from every call until fmi2Reset). The layout below is
the C struct ``HsvFast`` of fmi2_shim.c, field for field (``size`` and :data:`ABI` are
checked on attach).

Off when :data:`ENV` = ``0``, when the compiled runtime is not used, and when the FMU's
binary is not the shim (a pythonfmu FMU built without it): the slave then serves every
call in Python, with the same results.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

__all__ = [
    "ABI", "ENV", "FAIL_SYNC", "MARGIN", "NIN", "NVR", "SYNC", "WALL", "FastBlock", "attach",
    "enabled", "fail_sync",
]  # fmt: skip

#: the block layout's version (fmi2_shim.c, HSV_FAST_ABI)
ABI = 4  # 2: held[4], i_alpha; 3: margin, walls; 4: ycap, sync returns int
#: environment variable: ``0`` keeps every call in Python; :data:`FAIL_SYNC` (a test hook)
#: makes every sync fail
ENV = "HSVCS_FMU_FASTPATH"
FAIL_SYNC = "test-fail-sync"
NIN = 16  # inputs at most (HSV_FAST_NIN)
NVR = 1024  # value references mapped (HSV_FAST_NVR)
#: out_slot codes besides the slots of y (HSV_FAST_MARGIN, HSV_FAST_WALL): stability_margin,
#: and the wall temperature k (THERMAL_OUTPUT_NAMES[k]) at ``WALL - k``
MARGIN = -2
WALL = -3

_I, _D, _P = ctypes.c_int, ctypes.c_double, ctypes.c_void_p
#: the sync callback's type (HsvFastSync): 0 = the slave took the state over
SYNC = ctypes.CFUNCTYPE(_I)


class FastBlock(ctypes.Structure):
    """fmi2_shim.c's ``HsvFast`` (see there for each field)."""

    _fields_ = [
        ("size", _I),
        ("armed", _I),
        ("served", _I),
        ("pending", _I),
        ("warn", _I),
        ("known", _I),
        ("checked", _I),
        ("y_valid", _I),
        ("has_held", _I),
        ("nin", _I),
        ("nout", _I),
        ("i_mach", _I),
        ("i_q", _I),
        ("i_a", _I),
        ("i_T", _I),
        ("i_alpha", _I),
        ("time", _D),
        ("held_t", _D),
        ("held", _D * 4),
        ("inp", _D * NIN),
        ("rt", _P),
        ("z", _P),
        ("y", _P),
        ("step", _P),
        ("sync", _P),
        ("in_slot", ctypes.c_short * NVR),
        ("out_slot", ctypes.c_short * NVR),
        ("margin", _P),
        ("walls", _P),
        ("ycap", _I),
    ]


def enabled() -> bool:
    """False if :data:`ENV` switches the fast path off."""
    return os.environ.get(ENV, "").strip() != "0"


def fail_sync() -> bool:
    """True if :data:`ENV` is the test hook :data:`FAIL_SYNC` (read once per slave)."""
    return os.environ.get(ENV, "").strip() == FAIL_SYNC


def attach(binary: str | Path) -> FastBlock | None:
    """The block of the instance being instantiated by the already loaded shim
    ``binary`` (the FMU's binaries/<platform>/<id>.so), or None: switched off
    (:func:`enabled`), not loaded, not the shim, another layout, or not called from
    within the shim's fmi2Instantiate / fmi2Reset."""
    if not enabled():
        return None
    noload = getattr(os, "RTLD_NOLOAD", None)
    if noload is None:  # not a POSIX dlopen: no shim of ours
        return None
    try:
        lib = ctypes.CDLL(str(binary), mode=noload)
        fn = lib.hsvcs_shim_attach
    except (OSError, AttributeError):
        return None
    fn.restype, fn.argtypes = _P, [ctypes.c_size_t, _I]
    addr = fn(ctypes.sizeof(FastBlock), ABI)
    return None if not addr else FastBlock.from_address(addr)
