"""The generated folder works on its own (issue 12.1): copied to an empty place, its wrapper builds the
library and runs in a fresh virtual environment that has numpy and nothing else; its Makefile builds the
static and the shared library with strict warnings."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import venv

import numpy as np
import pytest

from lmict import codegen
from lmict.codegen.api import api_table
from lmict.codegen.build import ENV
from lmict.codegen.states import box_states
from lmict.codegen.tree import generate_tree

pytestmark = pytest.mark.needs_cc

SCRIPT = r"""
import sys
import numpy as np
sys.path.insert(0, sys.argv[1])
try:
    import lmict  # noqa: F401
except ImportError:
    pass
else:
    raise SystemExit("lmict is importable: this is not a fresh environment")
from cartpole import Controller, InputArrayError, DESIGN_SHA256, STATE_NAMES, STATE_UNITS
c = Controller()
X = np.load(sys.argv[2])
T, S = c.control_batch(X)
tau, st = c.control(X[0])
assert np.array_equal(tau, T[0]) and st == S[0]
try:
    c.control(X[0].astype(complex))
except InputArrayError as exc:
    assert isinstance(exc, ValueError)
else:
    raise SystemExit("complex input was accepted")
np.save(sys.argv[3], T)
np.save(sys.argv[4], S)
print(DESIGN_SHA256, c.sha256, c.path.name, STATE_NAMES, STATE_UNITS)
"""


@pytest.fixture(scope="module")
def fresh_venv(tmp_path_factory):
    """A virtual environment with numpy only (pip installs it from the configured index)."""
    root = tmp_path_factory.mktemp("venv")
    venv.EnvBuilder(with_pip=True, clear=True).create(root)
    py = root / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    proc = subprocess.run([str(py), "-m", "pip", "install", "-q", "numpy"], capture_output=True, text=True,
                          check=False, env=env, timeout=600)
    if proc.returncode != 0:
        pytest.skip(f"pip could not install numpy into a fresh environment: {proc.stderr.strip()[-500:]}")
    return py, env


def test_generated_folder_runs_on_its_own(ctrl, tmp_path, fresh_venv):
    generate_tree(ctrl, tmp_path / "generated", "cartpole")
    away = tmp_path / "elsewhere" / "controller"
    away.parent.mkdir()
    shutil.copytree(tmp_path / "generated", away)
    assert sorted(p.name for p in away.iterdir() if not p.name.startswith(".")) == [
        "Makefile", "README.md", "cartpole.c", "cartpole.h", "cartpole.py", "design.json"]
    X = np.vstack([box_states(ctrl, 500, seed=9), [[np.nan, 0, 0, 0], [-0.1, -1e308, 0, 0]]])
    np.save(tmp_path / "X.npy", X)
    (tmp_path / "run.py").write_text(SCRIPT)
    py, env = fresh_venv
    proc = subprocess.run([str(py), "-s", str(tmp_path / "run.py"), str(away), str(tmp_path / "X.npy"),
                           str(tmp_path / "T.npy"), str(tmp_path / "S.npy")], capture_output=True, text=True,
                          check=False, env=env, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    sha_file, sha_lib, so, names, units = proc.stdout.split(" ", 4)
    assert sha_file == sha_lib == codegen.make_spec(ctrl, sha256=sha_file).sha256
    assert so == "libcartpole.so" and (away / "libcartpole.so").is_file()  # built next to the wrapper
    assert "theta" in names and "rad/s" in units
    T, S = np.load(tmp_path / "T.npy"), np.load(tmp_path / "S.npy")
    ref = ctrl.evaluate(X)
    assert np.all(np.abs(T - ref["tau"]) <= 1e-12 * np.maximum(1, np.abs(ref["tau"])))
    np.testing.assert_array_equal(S, ref["status"])
    assert list(S[-2:]) == [-1, -2] and np.all(T[-2:] == 0)


def test_wrapper_rebuilds_when_the_c_is_newer(ctrl, tmp_path):
    """The wrapper loads the module from its file (as a user would, with lmict importable here)."""
    codegen.generate(ctrl, tmp_path)
    sys.path.insert(0, str(tmp_path))
    try:
        import importlib

        mod = importlib.import_module("cartpole")
        first = mod.build()
        t0 = first.stat().st_mtime_ns
        assert mod.build() == first and first.stat().st_mtime_ns == t0  # up to date: not rebuilt
        os.utime(tmp_path / "cartpole.c", ns=(t0 + 10**9, t0 + 10**9))
        assert mod.build().stat().st_mtime_ns > t0
        c = mod.Controller()
        assert c.sha256 == mod.DESIGN_SHA256 and c.nx == 4
        from lmict.symbolic.errors import InputArrayError

        with pytest.raises(InputArrayError):  # the lmict error class when lmict is there
            c.control(np.zeros(4, complex))
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("cartpole", None)


def test_wrapper_is_the_runtime_lmict_uses(spec):
    """One ctypes implementation: the generated wrapper contains the runtime text lmict executes, rendered
    from the same API table as the header; and it passes ruff."""
    py = codegen.render(spec)["cartpole.py"]
    runtime_text = ENV.get_template("runtime.py.j2").render(api_table=api_table(), generator=codegen.GENERATOR_VERSION)
    assert runtime_text in py
    for f in api_table():
        assert f"({f['name']!r}, {f['ret']!r}," in py
        assert f"cartpole_{f['name']}(" in codegen.render(spec)["cartpole.h"]
    if shutil.which("ruff") or (sys.prefix and os.path.exists(os.path.join(sys.prefix, "bin", "ruff"))):
        ruff = shutil.which("ruff") or os.path.join(sys.prefix, "bin", "ruff")
        proc = subprocess.run([ruff, "check", "--no-cache", "--select", "E,F,W,B", "--line-length", "120", "-"],
                              input=py, capture_output=True, text=True, check=False)
        assert proc.returncode == 0, proc.stdout


@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
@pytest.mark.parametrize("precision", ["double", "single"])
def test_makefile_builds_both_libraries_with_strict_warnings(ctrl, tmp_path, precision):
    codegen.generate(ctrl, tmp_path, precision=precision)
    proc = subprocess.run(["make", "-C", str(tmp_path)], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "-Wdouble-promotion" in proc.stdout and "-Werror" in proc.stdout
    assert (tmp_path / "libcartpole.a").is_file() and (tmp_path / "libcartpole.so").is_file()
    lib = codegen.load(tmp_path / "libcartpole.so")
    assert lib.dtype == (np.float64 if precision == "double" else np.float32)
