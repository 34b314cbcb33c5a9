"""Fuzzing the native FMU's own C sources under AddressSanitizer and UBSan (issue 17).

The harness ``c/fuzz_harness.c`` (our code) is compiled together with the
sources that :func:`hsvcs.native.generator.generate` writes for the shipped
configurations, with :data:`SANITIZE` flags, and is run once per seed in a
subprocess: a fixed seed (:data:`FIXED_SEED`) and a few random ones. A seed
fails on a sanitizer report, a failed check of the harness, a signal, a call
that takes longer than 2 s (the harness's watchdog) or a run past its time
limit. Replay a failure with::

    python -m hsvcs.native.fuzz --seed SEED [--seconds 10] [--threads 2]

(docs/native_fmu.md, "Robustness").
"""

from __future__ import annotations

import argparse
import os
import secrets
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from . import generator

#: the seed every run starts with
FIXED_SEED = 20261218
#: sanitizers: every report aborts the harness
SANITIZE = (
    "-fsanitize=address,undefined",
    "-fsanitize=float-cast-overflow",
    "-fno-sanitize-recover=all",
    "-fno-omit-frame-pointer",
)
#: the sanitizers' run-time options (leaks are reported too)
SANITIZER_ENV = {
    "ASAN_OPTIONS": "abort_on_error=1:detect_leaks=1:detect_stack_use_after_return=1",
    "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1",
}
HARNESS = generator.TEMPLATES / "fuzz_harness.c"
#: what a sanitizer or the harness writes on stderr when it finds something
_FINDINGS = ("runtime error:", "Sanitizer", "HANG", "FAIL:")


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc") or shutil.which("clang")
    if not cc:
        raise RuntimeError(
            "the fuzz harness needs a C compiler with -fsanitize (gcc or clang) on PATH"
        )
    return cc


def build_harness(dest: str | Path, configs: Sequence[str | Path] | None = None) -> Path:
    """Generate the native FMU's sources (default: the shipped configurations) into
    ``dest/sources`` and compile them with the harness and :data:`SANITIZE`:
    return the executable."""

    from ..model.config import shipped_configs
    from ..model.system import load_model

    dest = Path(dest)
    src = dest / "sources"
    src.mkdir(parents=True, exist_ok=True)
    # as hsvcs.build builds the FMU: the shipped folder, n of the default configuration
    data = Path(str(resources.files("hsvcs") / "data"))
    baked = generator.load_configs(list(configs or shipped_configs()), data)
    files, _ = generator.generate(baked, int(load_model(None).n))
    for rel, text in files.items():
        if rel.startswith("sources/"):
            (dest / rel).write_text(text)
    return compile_harness(dest)


def compile_harness(dest: str | Path) -> Path:
    """Compile the harness with the sources in ``dest/sources`` and :data:`SANITIZE`
    into ``dest/fuzz_harness``; return it."""
    from ..fmu.shim import fmi2_header_dir

    dest = Path(dest)
    src = dest / "sources"
    exe = dest / "fuzz_harness"
    c_files = sorted(str(p) for p in src.glob("*.c"))
    cmd = [
        _compiler(),
        "-std=gnu99",
        "-O1",
        "-g",
        *SANITIZE,
        "-Wall",
        "-Wextra",
        "-I",
        str(src),
        "-I",
        str(fmi2_header_dir()),  # the FMI 2.0 headers fmpy ships
        "-o",
        str(exe),
        str(HARNESS),
        *c_files,
        "-lm",
        "-pthread",
    ]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}")
    return exe


@dataclass(frozen=True)
class SeedRun:
    """One run of the harness."""

    seed: int
    returncode: int | None  # None: killed at the time limit
    stdout: str
    stderr: str

    @property
    def ok(self) -> bool:
        return (
            self.returncode == 0
            and self.stdout.rstrip().endswith(": ok")
            and not any(f in self.stderr for f in _FINDINGS)
        )

    def report(self) -> str:
        head = f"seed {self.seed}: " + (
            "ok" if self.ok else f"FAILED (exit code {self.returncode})"
        )
        tail = "" if self.ok else "\n" + "\n".join(self.stderr.splitlines()[:60])
        replay = (
            ""
            if self.ok
            else f"\nreplay: python -m hsvcs.native.fuzz --seed {self.seed} --seconds S --threads N"
        )
        return head + " " + self.stdout.strip() + tail + replay


def run_seed(exe: str | Path, seed: int, seconds: float, threads: int = 2) -> SeedRun:
    """Run the harness for ``seconds`` with ``seed``; killed after ``seconds`` + 60 s."""
    env = {**os.environ, **SANITIZER_ENV}
    try:
        r = subprocess.run(
            [str(exe), str(seed), repr(float(seconds)), str(threads)],
            capture_output=True,
            text=True,
            timeout=seconds + 60.0,
            env=env,
        )
    except subprocess.TimeoutExpired as e:

        def text(b: bytes | str | None) -> str:
            return b.decode(errors="replace") if isinstance(b, bytes) else (b or "")

        return SeedRun(
            seed, None, text(e.stdout), text(e.stderr) + "\nHANG: the run exceeded its time limit"
        )
    return SeedRun(seed, r.returncode, r.stdout, r.stderr)


def seeds(n_random: int) -> list[int]:
    """:data:`FIXED_SEED` and ``n_random`` fresh random seeds."""
    return [FIXED_SEED] + [secrets.randbelow(2**63) for _ in range(n_random)]


def fuzz(
    seed_list: Sequence[int], seconds: float, threads: int = 2, workdir: str | Path | None = None
) -> list[SeedRun]:
    """Build the harness and run it once per seed (``seconds`` each)."""
    with tempfile.TemporaryDirectory(prefix="hsvcs_fuzz_") as tmp:
        exe = build_harness(workdir or tmp)
        return [run_seed(exe, s, seconds, threads) for s in seed_list]


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m hsvcs.native.fuzz", description=__doc__.splitlines()[0]
    )
    p.add_argument(
        "--seed",
        type=int,
        action="append",
        help="seed to run (repeatable); default: fixed + random",
    )
    p.add_argument(
        "--random", type=int, default=3, help="random seeds besides the fixed one (default 3)"
    )
    p.add_argument("--seconds", type=float, default=10.0, help="seconds per seed (default 10)")
    p.add_argument("--threads", type=int, default=2, help="threads per run (default 2)")
    a = p.parse_args(argv)
    seed_list = a.seed or seeds(a.random)
    print("fuzz seeds:", " ".join(map(str, seed_list)), flush=True)
    runs = fuzz(seed_list, a.seconds, a.threads)
    for r in runs:
        print(r.report(), flush=True)
    return 0 if all(r.ok for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
