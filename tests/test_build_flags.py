"""Every C build of the project rounds each multiply and add on its own (R2 findings 4, 5):

- compile_c (the shim, the runtime, the cross-built native binaries, hsvcs-cdriver) passes
  ``-ffp-contract=off``: even with ``-std=gnu99`` on aarch64 (FMA in the baseline ISA, where
  GCC fuses a*b + c by default) the object has no fmadd (objdump);
- the native FMU's CMake build: C99 without GNU extensions and the same flag;
- the win64 build writes every vector move unaligned (GCC PR 54412: Win64 aligns the stack
  to 16 bytes only), and MinGW's assembler accepts the option.
"""

from __future__ import annotations

import shutil
import subprocess

import pytest

from hsvcs.fmu.shim import FP_FLAGS, compile_c
from hsvcs.native.build import CMAKE_OPTIONS
from hsvcs.native.platforms import PLATFORMS, _tool

FMA_SOURCE = "double f(double a, double b, double c) { return a * b + c; }\n"


def test_the_flags_name_no_contraction():
    assert "-ffp-contract=off" in FP_FLAGS
    assert "-ffp-contract=off" in CMAKE_OPTIONS["CMAKE_C_FLAGS:STRING"].split()
    assert CMAKE_OPTIONS["CMAKE_C_EXTENSIONS:BOOL"] == "OFF"
    assert "-Wa,-muse-unaligned-vector-move" in PLATFORMS["win64"].flags


def _object(tmp_path, cc: str, *flags: str) -> str:
    src = tmp_path / "fma.c"
    src.write_text(FMA_SOURCE)
    obj = compile_c([src], tmp_path / "fma.o", flags=("-c", *flags), libs=(), cc=cc)
    return str(obj)


@pytest.mark.skipif(shutil.which(PLATFORMS["aarch64-linux"].cc or "") is None,
                    reason="aarch64-linux-gnu-gcc not installed")  # fmt: skip
def test_aarch64_gnu99_does_not_fuse_through_compile_c(tmp_path):
    p = PLATFORMS["aarch64-linux"]
    obj = _object(tmp_path, p.cc or "", "-std=gnu99")  # gnu99 alone gives an fmadd
    text = subprocess.run([_tool(p, "objdump"), "-d", obj], capture_output=True, text=True,
                          check=True).stdout  # fmt: skip
    assert "fmul" in text and "fadd" in text
    assert "fmadd" not in text and "fmla" not in text


@pytest.mark.skipif(shutil.which(PLATFORMS["win64"].cc or "") is None,
                    reason="x86_64-w64-mingw32-gcc not installed")  # fmt: skip
def test_mingw_accepts_the_unaligned_vector_move_flag(tmp_path):
    p = PLATFORMS["win64"]
    _object(tmp_path, p.cc or "", *p.flags, "-mavx")
