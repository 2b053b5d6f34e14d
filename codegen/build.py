"""Compile the generated C and load it through ctypes (signatures from :data:`codegen.sources.API`)."""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import threading
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from ..symbolic.errors import CodegenError, InputArrayError
from .sources import API, ApiFunction

CFLAGS: tuple[str, ...] = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")


def compiler(cc: str | None = None) -> str:
    """The C compiler: ``cc`` argument, else ``$CC``, else ``cc``; must be on the PATH."""
    cc = cc or os.environ.get("CC") or "cc"
    path = shutil.which(cc)
    if path is None:
        raise CodegenError(f"C compiler {cc!r} not found; install one or set CC")
    return cc


def have_compiler(cc: str | None = None) -> bool:
    """True when :func:`compiler` finds a C compiler."""
    return shutil.which(cc or os.environ.get("CC") or "cc") is not None


def _sources(src: str | Path | Iterable[str | Path]) -> list[Path]:
    if isinstance(src, (str, Path)) and Path(src).is_dir():
        files = sorted(Path(src).glob("*.c"))
        files = [f for f in files if f.name != "bench.c" and not f.stem.endswith("_reference")]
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
    """Run the compiler (no shell); a non-zero exit is a :class:`CodegenError` with its stderr."""
    cmd = [compiler(cc), *args]
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CodegenError(f"compilation failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")
    return proc


def build_shared(src: str | Path | Iterable[str | Path], build_dir: str | Path, cc: str | None = None,
                 flags: Sequence[str] = CFLAGS, name: str | None = None) -> Path:
    """Compile the controller sources (a directory's ``*.c`` or a list of files) to a shared library.

    Returns ``build_dir/lib<name>.so`` where ``name`` defaults to the stem of the first source.
    """
    files = _sources(src)
    build = Path(build_dir)
    build.mkdir(parents=True, exist_ok=True)
    so = build / f"lib{name or files[0].stem}.so"
    run_cc([*flags, "-fPIC", "-shared", "-o", str(so), *map(str, files), "-lm"], cc)
    return so


def build_executable(sources: Iterable[str | Path], exe: str | Path, cc: str | None = None,
                     flags: Sequence[str] = CFLAGS, extra: Sequence[str] = ()) -> Path:
    """Compile and link an executable (bench harness, sanitizer and valgrind drivers)."""
    exe = Path(exe)
    exe.parent.mkdir(parents=True, exist_ok=True)
    run_cc([*flags, *extra, "-o", str(exe), *map(str, sources), "-lm"], cc)
    return exe


def compiler_version(cc: str | None = None) -> str:
    proc = subprocess.run([compiler(cc), "--version"], check=False, capture_output=True, text=True)
    return proc.stdout.splitlines()[0] if proc.stdout else "unknown"


# ------------------------------------------------------------------------------------------- ctypes
def _ctype(kind: str, real):
    return {"long": ctypes.c_long, "int": ctypes.c_int, "void": None, "const char *": ctypes.c_char_p,
            "real_in": ctypes.c_void_p, "real_out": ctypes.c_void_p, "int_out": ctypes.c_void_p}[kind]


def _bind(lib: ctypes.CDLL, prefix: str, fn: ApiFunction, real) -> ctypes._CFuncPtr:
    try:
        f = getattr(lib, f"{prefix}_{fn.name}")
    except AttributeError:
        raise CodegenError(f"{lib._name} has no function {prefix}_{fn.name}; wrong plant name?") from None
    f.argtypes = [_ctype(a.kind, real) for a in fn.args]
    f.restype = _ctype(fn.ret, real)
    return f


class ControllerLib:
    """A compiled controller: ``control(x) -> (tau, status)``, ``control_batch(X) -> (T, status)``."""

    def __init__(self, so_path: str | Path, name: str | None = None):
        self.path = Path(so_path)
        if name is None:
            m = re.fullmatch(r"lib(\w+)\.so", self.path.name)
            if m is None:
                raise CodegenError(f"cannot infer the plant name from {self.path.name}; pass name=")
            name = m.group(1)
        self.name = name
        try:
            self._lib = ctypes.CDLL(str(self.path))
        except OSError as exc:
            raise CodegenError(f"cannot load {self.path}: {exc}") from None
        self._fn = {fn.name: _bind(self._lib, name, fn, None) for fn in API}
        size = self._fn["real_size"]()
        self.dtype = {8: np.float64, 4: np.float32}[size]
        self.nx = int(self._fn["nx"]())
        self.nu = int(self._fn["nu"]())
        self.sha256 = self._fn["design_sha256"]().decode()
        self._control = self._fn["control"]
        self._batch = self._fn["control_batch"]
        self._xshape = (self.nx,)
        spec = next(fn for fn in API if fn.name == "control")
        # the single step takes ~40 ns: keep the GIL (PyDLL) instead of releasing and re-taking it
        self._pylib = ctypes.PyDLL(str(self.path))
        proto = ctypes.PYFUNCTYPE(_ctype(spec.ret, None), *[_ctype(a.kind, None) for a in spec.args])
        self._control_fast = proto((f"{name}_control", self._pylib))
        self.control = self._make_control()

    def _make_control(self):
        """``control(x) -> (tau, status)`` as a closure over per-thread buffers (a thread switch may come
        between the copies and the call, so each thread gets its own input/output arrays)."""
        tls = threading.local()
        fast, xshape, nx, nu, dtype = self._control_fast, self._xshape, self.nx, self.nu, self.dtype

        def buffers():
            xb, tb = np.empty(nx, dtype), np.empty(nu, dtype)
            tls.buf = (xb, tb, xb.ctypes.data, tb.ctypes.data)
            return tls.buf

        def control(x) -> tuple[np.ndarray, int]:
            """One step at state ``x`` (nx,): ``(tau (nu,), status)``."""
            try:
                xb, tb, ax, at = tls.buf
            except AttributeError:
                xb, tb, ax, at = buffers()
            try:
                if x.shape != xshape:
                    raise ValueError
                xb[...] = x           # (faster than xb[:] = x)
            except (AttributeError, ValueError, TypeError):
                x = np.asarray(x, dtype=dtype)
                if x.shape != xshape:
                    raise InputArrayError(f"x must have shape ({nx},), not {x.shape}") from None
                xb[...] = x
            st = fast(ax, at)
            return tb.copy(), st

        return control

    def control_batch(self, X, out: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """All rows of ``X`` (k, nx) in one C call: torques (k, nu) and statuses (k,).

        ``out = (T, S)`` reuses preallocated C-contiguous arrays of shapes (k, nu) (this dtype) and (k,)
        (``np.intc``), as a real-time loop over repeated batches would.
        """
        X = np.ascontiguousarray(X, dtype=self.dtype)
        if X.ndim != 2 or X.shape[1] != self.nx:
            raise InputArrayError(f"X must have shape (k, {self.nx}), not {X.shape}")
        k = X.shape[0]
        if out is None:
            T = np.empty((k, self.nu), self.dtype)
            S = np.empty(k, np.intc)
        else:
            T, S = out
            if (T.shape != (k, self.nu) or T.dtype != self.dtype or not T.flags.c_contiguous
                    or S.shape != (k,) or S.dtype != np.intc or not S.flags.c_contiguous):
                raise InputArrayError(f"out must be C-contiguous arrays of shapes ({k}, {self.nu}) {self.dtype} and "
                                 f"({k},) intc")
        self._batch(k, X.ctypes.data, T.ctypes.data, S.ctypes.data)
        return T, S


def load(so_path: str | Path, name: str | None = None) -> ControllerLib:
    """Load a shared library built by :func:`build_shared` (name inferred from ``lib<name>.so``)."""
    return ControllerLib(so_path, name)
