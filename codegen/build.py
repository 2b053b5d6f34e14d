"""Compile the generated C and load it through ctypes (signatures from :data:`lmict.codegen.api.API`)."""

from __future__ import annotations

import functools
import os
import re
import shutil
import subprocess
import types
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ..symbolic.errors import CodegenError
from .api import api_table
from .handwritten import REFERENCE_FILE
from .sources import BENCH_FILE, ENV, GENERATOR_VERSION, STRICT_WARNINGS

#: lmict's own builds: C99, -O2, IEEE (no contraction into fused multiply-adds), strict warnings
CFLAGS: tuple[str, ...] = ("-std=c99", "-O2", "-ffp-contract=off", *STRICT_WARNINGS)


def compiler(cc: str | None = None) -> str:
    """The C compiler: ``cc`` argument, else ``$CC``, else ``cc``; must be on the PATH.

    Parameters
    ----------
    cc : str, optional
        The C compiler command; None means ``$CC``, else ``cc``.

    Returns
    -------
    str
        The command as given (not its resolved path).

    Raises
    ------
    CodegenError
        When the command is not found on the PATH.
    """
    cc = cc or os.environ.get("CC") or "cc"
    path = shutil.which(cc)
    if path is None:
        raise CodegenError(f"C compiler {cc!r} not found; install one or set CC")
    return cc


def have_compiler(cc: str | None = None) -> bool:
    """True when :func:`compiler` finds a C compiler.

    Parameters
    ----------
    cc : str, optional
        The C compiler command; None means ``$CC``, else ``cc``.

    Returns
    -------
    bool
        Whether the command is on the PATH (the tests that need a compiler are skipped otherwise).
    """
    return shutil.which(cc or os.environ.get("CC") or "cc") is not None


def _sources(src: str | Path | Iterable[str | Path]) -> list[Path]:
    if isinstance(src, (str, Path)) and Path(src).is_dir():
        files = sorted(Path(src).glob("*.c"))
        files = [f for f in files if f.name not in (BENCH_FILE, REFERENCE_FILE)]
    elif isinstance(src, (str, Path)):
        files = [Path(src)]
    else:
        files = [Path(s) for s in src]
    files = [f for f in files if f.suffix == ".c"]
    if not files:
        raise CodegenError(f"no C sources in {src}")
    for f in files:
        if not f.is_file():
            raise CodegenError(f"C source {f} does not exist")
    return files


def run_cc(args: Sequence[str], cc: str | None = None) -> subprocess.CompletedProcess:
    """Run the compiler (no shell); a non-zero exit is a :class:`CodegenError` with its stderr.

    Parameters
    ----------
    args : sequence of str
        The compiler's arguments (flags, ``-o`` output, sources, libraries).
    cc : str, optional
        The C compiler command; None means ``$CC``, else ``cc``.

    Returns
    -------
    subprocess.CompletedProcess
        The finished run, its stdout and stderr as text (the warnings of a successful build).

    Raises
    ------
    CodegenError
        When the compiler is not found (:func:`compiler`) or exits with a non-zero status.
    """
    cmd = [compiler(cc), *args]
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CodegenError(f"compilation failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")
    return proc


def build_shared(src: str | Path | Iterable[str | Path], build_dir: str | Path, cc: str | None = None,
                 flags: Sequence[str] = CFLAGS, name: str | None = None) -> Path:
    """Compile the controller sources (a directory's ``*.c`` or a list of files) to a shared library.

    Returns ``build_dir/lib<name>.so`` where ``name`` defaults to the stem of the first source.

    Parameters
    ----------
    src : str, Path or iterable of them
        A folder (its ``*.c`` except the benchmark's harness and the hand-written reference) or the C files.
    build_dir : str or Path
        Where the library is written (created if missing).
    cc : str, optional
        The C compiler command; None means ``$CC``, else ``cc``.
    flags : sequence of str, optional
        Compiler flags (:data:`CFLAGS`: C99, -O2, no FMA contraction, strict warnings as errors);
        ``-fPIC -shared`` and ``-lm`` are added.
    name : str, optional
        The library's ``<name>``; None means the first source's stem.

    Returns
    -------
    Path
        ``build_dir/lib<name>.so``.

    Raises
    ------
    CodegenError
        When there is no C source, a listed source does not exist, or the compilation fails.
    """
    files = _sources(src)
    build = Path(build_dir)
    build.mkdir(parents=True, exist_ok=True)
    so = build / f"lib{name or files[0].stem}.so"
    run_cc([*flags, "-fPIC", "-shared", "-o", str(so), *map(str, files), "-lm"], cc)
    return so


def build_executable(sources: Iterable[str | Path], exe: str | Path, cc: str | None = None,
                     flags: Sequence[str] = CFLAGS, extra: Sequence[str] = ()) -> Path:
    """Compile and link an executable (bench harness, sanitizer and valgrind drivers).

    Parameters
    ----------
    sources : iterable of str or Path
        The C (and assembly) files, compiled and linked in one run with ``-lm``.
    exe : str or Path
        The executable to write (its folder is created).
    cc : str, optional
        The C compiler command; None means ``$CC``, else ``cc``.
    flags : sequence of str, optional
        Compiler flags (:data:`CFLAGS`).
    extra : sequence of str, optional
        More flags after ``flags`` (``-fsanitize=...``, ``-g``).

    Returns
    -------
    Path
        ``exe``.
    """
    exe = Path(exe)
    exe.parent.mkdir(parents=True, exist_ok=True)
    run_cc([*flags, *extra, "-o", str(exe), *map(str, sources), "-lm"], cc)
    return exe


def compiler_version(cc: str | None = None) -> str:
    """The first line of ``<cc> --version``, recorded with every benchmark result.

    Parameters
    ----------
    cc : str, optional
        The C compiler command; None means ``$CC``, else ``cc``.

    Returns
    -------
    str
        E.g. ``"cc (Debian 12.2.0-14) 12.2.0"``; ``"unknown"`` when the compiler prints nothing.
    """
    proc = subprocess.run([compiler(cc), "--version"], check=False, capture_output=True, text=True)
    return proc.stdout.splitlines()[0] if proc.stdout else "unknown"


# ------------------------------------------------------------------------------------------- ctypes
@functools.cache
def runtime() -> types.ModuleType:
    """The ctypes runtime of the generated ``<plant>.py`` (``templates/runtime.py.j2`` rendered from
    :data:`~lmict.codegen.api.API`), loaded as a module: lmict and the generated wrapper run the same
    code.

    Returns
    -------
    types.ModuleType
        ``lmict.codegen._runtime``, holding ``Library`` (rendered once per process and cached).
    """
    text = ENV.get_template("runtime.py.j2").render(api_table=api_table(), generator=GENERATOR_VERSION)
    mod = types.ModuleType("lmict.codegen._runtime", "the ctypes runtime of generated wrappers")
    exec(compile(text, "<lmict runtime.py.j2>", "exec"), mod.__dict__)  # noqa: S102 - our own template
    return mod


def ControllerLib(so_path: str | Path, name: str | None = None) -> Any:
    """A compiled controller (the generated wrapper's ``Library``): ``control(x) -> (tau, status)``,
    ``control_batch(X, out=None) -> (T, S)``; ``name`` defaults to the ``<name>`` of ``lib<name>.so``.

    Parameters
    ----------
    so_path : str or Path
        The shared library (:func:`build_shared`).
    name : str, optional
        The C prefix of its functions (``<name>_control``); None reads it from the file name.

    Returns
    -------
    Library
        The runtime's ``Library`` (:func:`runtime`): tau in the actuators' force units, one status per
        state, the arrays in the library's own floating type (``dtype``, ``status_dtype``).

    Raises
    ------
    CodegenError
        When ``name`` is None and the file is not named ``lib<name>.so``.
    """
    path = Path(so_path)
    if name is None:
        m = re.fullmatch(r"lib(\w+)\.so", path.name)
        if m is None:
            raise CodegenError(f"cannot infer the plant name from {path.name}; pass name=")
        name = m.group(1)
    return runtime().Library(path, name)


def load(so_path: str | Path, name: str | None = None) -> Any:
    """Load a shared library built by :func:`build_shared` (name inferred from ``lib<name>.so``).

    Parameters
    ----------
    so_path : str or Path
        The shared library.
    name : str, optional
        The C prefix; None reads it from ``lib<name>.so``.

    Returns
    -------
    Library
        As :func:`ControllerLib`.

    Raises
    ------
    CodegenError
        As :func:`ControllerLib`.
    """
    return ControllerLib(so_path, name)
