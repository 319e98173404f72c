"""Run the numerically sensitive tests under perturbed arithmetic, as another machine would.

    python tests/perturbed_arithmetic.py [--only NAME ...] [--reference LOG] [--keep DIR]

A fresh machine may have another processor (AVX2 rather than AVX-512, another OpenBLAS
kernel), another compiler's contraction of ``a * b + c`` into one rounding, or the oldest
versions of the dependencies that finemotion declares. Their numbers move in the last digits,
and in a run that amplifies rounding, further. This script runs the tests marked
``numerics`` (``pytest -m numerics``) once as they are and once under each perturbation:

- ``openblas-haswell-numpy-avx2``: OpenBLAS's Haswell kernels (``OPENBLAS_CORETYPE``) and
  numpy's SIMD dispatch limited to AVX2 (``NPY_DISABLE_CPU_FEATURES``), an AVX2 machine;
- ``openblas-prescott-numpy-baseline``: OpenBLAS's SSE kernels and numpy's baseline only;
- ``fma-contraction``: the compiled step built with FMA and ``-ffp-contract=fast`` (the
  default build has no FMA, hence no contraction; see :data:`FMA_FLAGS`), in a fresh
  virtual environment;
- ``oldest-dependencies``: a fresh virtual environment with the oldest versions of the
  runtime dependencies that ``pyproject.toml`` declares (``tests/oldest-dependencies.txt``);
- ``oldest-dependencies-fma``: both of the last two in one fresh virtual environment (what CI
  runs: one environment to build instead of two; when it fails, the two alone tell which).

Without ``--only``, the script runs the first two and the last. The fresh environment is built
while the first two run (the build and the tests each keep one core busy).

Each run logs every quoted number it checked (``tests/quoting.py``); the script prints, per
perturbation, the largest relative change it caused in a quoted number against the run as it
is, and exits non-zero when any run failed. ``--reference LOG`` takes the run as it is from a
log the whole suite already wrote (``FINEMOTION_QUOTED_LOG=LOG python -m pytest``, as CI does)
instead of running the numerics tests once more. It writes only into a temporary folder (or
``--keep DIR``), and changes nothing of the environment it runs in.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OLDEST = REPO / "tests" / "oldest-dependencies.txt"
FMA_FLAGS = (
    "-mfma -ffp-contract=fast -DEIGEN_DONT_VECTORIZE -DEIGEN_MAX_ALIGN_BYTES=16 "
    "-DEIGEN_MAX_STATIC_ALIGN_BYTES=16"
)
"""FMA, and the compiler free to contract ``a * b + c`` into it. ``-mfma`` brings AVX, which
changes Eigen's alignment and vectorization away from those of the pin wheel's Pinocchio
(built for SSE): the extension then crashes (SIGSEGV, or ``std::bad_alloc`` copying a
``pin.Model``). Eigen's explicit vectorization off and its 16-byte alignment kept, the
layouts are the library's, and the compiler contracts the scalar arithmetic."""


def _dispatch(python: str) -> tuple[list[str], list[str]]:
    """numpy's dispatched SIMD targets on this machine, and those above AVX2."""
    code = (
        "import json, numpy as np\n"
        "try:\n from numpy._core import _multiarray_umath as m\n"
        "except ImportError:\n from numpy.core import _multiarray_umath as m\n"
        "print(json.dumps(list(m.__cpu_dispatch__)))"
    )
    names = json.loads(subprocess.check_output([python, "-c", code], text=True))
    above_avx2 = [n for n in names if "512" in n or n in ("X86_V4",)]
    return names, above_avx2


def _has_fma() -> bool:
    try:
        flags = Path("/proc/cpuinfo").read_text().split()
    except OSError:
        return False
    return "fma" in flags


FIGURE = "tests/test_code_blocks.py::test_python_block_runs_as_a_file[docs/index.md#python1]"
"""The block whose check compares the page's figure, pixel by pixel, with the one the block
draws: with another matplotlib the pixels differ (fonts, antialiasing) whatever the numbers."""


def _run_pytest(
    python: str, env: dict[str, str], log: Path, out: Path, deselect: tuple[str, ...] = ()
) -> tuple[int, float]:
    env = {**env, "FINEMOTION_QUOTED_LOG": str(log)}
    log.unlink(missing_ok=True)
    start = time.monotonic()
    options = [f"--deselect={test}" for test in deselect]
    with out.open("w") as f:
        done = subprocess.run(
            # Two workers, as the suite itself (the quoted log takes whole lines from both).
            [
                python,
                "-m",
                "pytest",
                "-m",
                "numerics",
                "-n",
                "2",
                "-p",
                "no:cacheprovider",
                "-q",
                *options,
            ],
            cwd=REPO,
            env=env,
            stdout=f,
            stderr=subprocess.STDOUT,
        )
    return done.returncode, time.monotonic() - start


def _venv(where: Path, *, constraints: Path | None, cxxflags: str | None) -> str:
    """A fresh virtual environment with finemotion and its test dependencies (the ``dev``
    extra), on ``constraints`` (the build's environment too), its extension built with
    ``cxxflags``; returns its interpreter."""
    subprocess.run([sys.executable, "-m", "venv", str(where)], check=True)
    python = str(where / "bin" / "python3")
    pip = [python, "-m", "pip", "install", "--quiet"]
    subprocess.run([*pip, "--upgrade", "pip"], check=True)
    command = [*pip, "-e", f"{REPO}[dev]"]
    if cxxflags is not None:
        command += ["-C", f"cmake.define.CMAKE_CXX_FLAGS={cxxflags}"]
    if constraints is not None:  # the build's environment too: the extension is built
        # against the pin it runs with
        command += ["-c", str(constraints), "--build-constraint", str(constraints)]
    subprocess.run(command, check=True, cwd=where)
    return python


def _largest_change(base: Path, other: Path) -> tuple[float, str, int]:
    def read(path: Path) -> dict[str, list[float]]:
        if not path.exists():
            return {}
        seen: dict[str, list[float]] = {}
        for line in path.read_text().splitlines():
            entry = json.loads(line)
            seen.setdefault(entry["where"], entry["values"])
        return seen

    a, b = read(base), read(other)
    worst, where, compared = 0.0, "-", 0
    for key in a.keys() & b.keys():
        for x, y in zip(a[key], b[key], strict=False):
            compared += 1
            if x == y:
                continue
            change = abs(y - x) / max(abs(x), 1e-300)
            if change > worst:
                worst, where = change, f"{key}: {x:.6g} -> {y:.6g}"
    return worst, where, compared


DEFAULT = (
    "openblas-haswell-numpy-avx2",
    "openblas-prescott-numpy-baseline",
    "oldest-dependencies-fma",
)
"""What runs without ``--only`` (and in CI)."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", nargs="*", help="run only these perturbations")
    parser.add_argument(
        "--reference", type=Path, help="the run as it is: a quoted-number log the suite wrote"
    )
    parser.add_argument("--keep", type=Path, help="keep logs and venvs in this folder")
    args = parser.parse_args(argv)
    work = args.keep or Path(tempfile.mkdtemp(prefix="finemotion-perturbed-"))
    work.mkdir(parents=True, exist_ok=True)
    python = sys.executable
    names, above_avx2 = _dispatch(python)
    base_env = dict(os.environ)  # as it is: a machine's own OPENBLAS_CORETYPE stays
    base_env.pop("FINEMOTION_QUOTED_LOG", None)
    environments = {
        "openblas-haswell-numpy-avx2": {
            **base_env,
            "OPENBLAS_CORETYPE": "Haswell",
            "NPY_DISABLE_CPU_FEATURES": " ".join(above_avx2),
        },
        "openblas-prescott-numpy-baseline": {
            **base_env,
            "OPENBLAS_CORETYPE": "Prescott",
            "NPY_DISABLE_CPU_FEATURES": " ".join(names),
        },
    }
    fma = FMA_FLAGS if _has_fma() else None
    venvs = {  # name -> (constraints, C++ flags)
        "fma-contraction": (None, fma),
        "oldest-dependencies": (OLDEST, None),
        "oldest-dependencies-fma": (OLDEST, fma),
    }
    known = [*environments, *venvs]
    unknown = set(args.only or []) - set(known)
    if unknown:
        parser.error(f"no perturbation {sorted(unknown)}; they are {known}")
    chosen = [p for p in known if p in (args.only or DEFAULT)]
    if args.reference is not None:
        if not args.reference.is_file():
            parser.error(f"--reference {args.reference}: no such log")
        base_log = args.reference
        print(f"perturbed: as it is: the suite's own run ({base_log})", flush=True)
        failed: list[str] = []
    else:
        base_log = work / "as-is.jsonl"
        status, seconds = _run_pytest(python, base_env, base_log, work / "as-is.txt")
        print(f"perturbed: as it is: pytest exit {status} in {seconds:.0f} s", flush=True)
        failed = [] if status == 0 else ["as it is"]
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as builder:
        # The fresh environments are built one after the other, beside the runs in this one.
        built = {
            name: builder.submit(
                _venv, work / f"venv-{name}", constraints=venvs[name][0], cxxflags=venvs[name][1]
            )
            for name in chosen
            if name in venvs and not ("fma" in name and fma is None)
        }
        for name in chosen:
            if name in environments:
                interpreter, env = python, environments[name]
            elif name in built:
                try:
                    interpreter, env = built[name].result(), base_env
                except subprocess.CalledProcessError as e:
                    print(f"perturbed: {name}: its environment could not be built: {e}")
                    failed.append(name)
                    continue
            else:
                print(f"perturbed: {name}: not run: this processor has no FMA", flush=True)
                continue
            log = work / f"{name}.jsonl"
            deselect = (FIGURE,) if name.startswith("oldest") else ()
            for test in deselect:
                print(f"perturbed: {name}: not run: {test} (another matplotlib draws other pixels)")
            status, seconds = _run_pytest(interpreter, env, log, work / f"{name}.txt", deselect)
            change, where, compared = _largest_change(base_log, log)
            print(
                f"perturbed: {name}: pytest exit {status} in {seconds:.0f} s; largest relative "
                f"change over {compared} quoted numbers {change:.2g} ({where})",
                flush=True,
            )
            if status != 0:
                failed.append(name)
                print((work / f"{name}.txt").read_text()[-6000:], flush=True)
    if args.keep is None:
        shutil.rmtree(work, ignore_errors=True)
    if failed:
        print(f"perturbed: failed under {failed}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
