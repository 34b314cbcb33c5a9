"""The pythonfmu FMU's shim when Python cannot serve a call (R2 findings 1 and 3):

- after the shim's exit handler has finalized the interpreter (a host's exit handler
  registered before the first fmi2Instantiate runs later): fmi2SetReal, fmi2DoStep,
  fmi2GetReal and fmi2FreeInstance return fmi2Error with a message, no crash (was SIGSEGV:
  the armed fast path stepped the runtime that Python had freed);
- after a failed sync of the fast path (the test hook ``HSVCS_FMU_FASTPATH=test-fail-sync``):
  that call and every later one return fmi2Error with a message until fmi2Reset, after
  which the instance steps again.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from hsvcs.fmu import fastpath
from hsvcs.fmu.shim import compile_c

LIBPYTHON = Path(sysconfig.get_config_var("LIBDIR") or "") / (
    sysconfig.get_config_var("LDLIBRARY") or ""
)

HOST = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
static fmi2Component c;
static void *lib;
static fmi2ValueReference vin, vout;
static double t = 0.0;
#define F(name) ((name##TYPE *)dlsym(lib, #name))
static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String cat,
                   fmi2String m, ...) {
    (void)e; (void)n; (void)cat;
    fprintf(stderr, "LOG %d %s\n", s, m);
}
static int run(void) {
    F(fmi2SetupExperiment)(c, fmi2False, 0, 0, fmi2False, 0);
    F(fmi2EnterInitializationMode)(c);
    F(fmi2ExitInitializationMode)(c);
    for (int k = 0; k < 4; k++) {  /* the first in Python, then served by the fast path */
        double mach = 5.0 + 0.01 * k;
        if (F(fmi2SetReal)(c, &vin, 1, &mach) > fmi2Warning) return 4;
        if (F(fmi2DoStep)(c, t, 1e-3, fmi2True) > fmi2Warning) return 5;
        t += 1e-3;
    }
    return 0;
}
static void late(void) {
    double mach = 5.5, y = -1.0;
    int a = F(fmi2SetReal)(c, &vin, 1, &mach);
    int b = F(fmi2DoStep)(c, t, 1e-3, fmi2True);
    int d = F(fmi2GetReal)(c, &vout, 1, &y);
    F(fmi2FreeInstance)(c);
    printf("LATE %d %d %d\n", a, b, d);
    fflush(stdout);
}
int main(int argc, char **argv) {
    char path[4096], res[4096];
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    if (argc != 6) return 2;
    vin = (fmi2ValueReference)atoi(argv[3]);
    vout = (fmi2ValueReference)atoi(argv[4]);
    if (strcmp(argv[5], "exit") == 0) atexit(late);  /* before the FMU registers its own */
    snprintf(path, sizeof path, "%s/binaries/linux64/HSVControlSurface.so", argv[1]);
    snprintf(res, sizeof res, "file://%s/resources", argv[1]);
    lib = dlopen(path, RTLD_NOW);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    c = F(fmi2Instantiate)("a", fmi2CoSimulation, argv[2], res, &cb, fmi2False, fmi2False);
    if (!c) return 3;
    if (run() != 0) return 6;
    if (strcmp(argv[5], "sync") == 0) {  /* a forwarded call: the sync fails */
        fmi2Integer i = 0;
        fmi2ValueReference none = 0;
        double y = 0.0;
        int a = F(fmi2GetInteger)(c, &none, 0, &i);
        int b = F(fmi2DoStep)(c, t, 1e-3, fmi2True);
        int d = F(fmi2GetReal)(c, &vout, 1, &y);
        int r = F(fmi2Reset)(c);
        t = 0.0;
        int again = run();
        printf("SYNC %d %d %d %d %d\n", a, b, d, r, again);
        F(fmi2FreeInstance)(c);
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def host(tmp_path_factory, fmu_path) -> dict:
    if not LIBPYTHON.is_file():
        pytest.skip(f"this Python has no shared libpython ({LIBPYTHON})")
    from fmpy import extract, read_model_description

    d = tmp_path_factory.mktemp("shim_exit")
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    src = d / "host.c"
    src.write_text(HOST)
    exe = compile_c([src], d / "host")
    env = {
        "HOME": os.environ.get("HOME", "/root"),
        "OPENBLAS_NUM_THREADS": "1",
        "LD_PRELOAD": str(LIBPYTHON),
        "PATH": str(Path(sys.executable).parent) + ":/usr/bin:/bin",
    }
    args = [str(extract(str(fmu_path), str(d / "x"))), md.guid, str(vr["mach"])]
    return {"cmd": [str(exe), *args, str(vr["tip_displacement"])], "env": env}


def _run(host: dict, mode: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*host["cmd"], mode], env={**host["env"], **env}, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip


ERROR = 3  # fmi2Error


@pytest.mark.parametrize("fast", ["1", "0"])
def test_calls_after_the_interpreter_is_finalized_return_fmi2error(host, fast):
    r = _run(host, "exit", **{fastpath.ENV: fast})
    assert r.returncode == 0, r.stderr[-3000:]  # was -11 (SIGSEGV) on either path
    assert f"LATE {ERROR} {ERROR} {ERROR}" in r.stdout, r.stdout + r.stderr[-3000:]
    for name in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal", "fmi2FreeInstance"):
        assert f"{name}: the FMU's Python interpreter was finalized at process exit" in r.stderr


def test_a_failed_sync_refuses_every_call_until_reset(host):
    r = _run(host, "sync", **{fastpath.ENV: fastpath.FAIL_SYNC})
    assert r.returncode == 0, r.stderr[-3000:]
    # getInteger, doStep, getReal: fmi2Error; fmi2Reset: fmi2OK; the new slave steps again
    assert f"SYNC {ERROR} {ERROR} {ERROR} 0 0" in r.stdout, r.stdout + r.stderr[-3000:]
    for name in ("fmi2GetInteger", "fmi2DoStep", "fmi2GetReal"):
        assert f"{name}: the fast path could not hand its state back" in r.stderr
