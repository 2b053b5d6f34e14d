"""A linear plant, p = 0 (issue 22.3), in C: the generated law (one gain, no membership) compiles with its own
Makefile's strict warnings, equals the Python law, and its ctypes wrappers (stabilizing and tracking) work."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lmict.cli import main
from lmict.codegen.build import CFLAGS, build_shared
from lmict.codegen.sources import render, write_tree
from lmict.codegen.tracking import make_track_spec
from lmict.symbolic import controller_for
from lmict.symbolic.errors import InputArrayError
from lmict.symbolic.pipeline import design_tracking
from lmict.symbolic.tracking.design import TrackingController, TrackingProblem
from lmict.symbolic.tracking.simulation import ellipsoid_starts

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import linear_plant as lp  # noqa: E402

pytestmark = pytest.mark.needs_cc

REF = f"{Path(lp.__file__)}:problem"


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(f"{path.stem}_{abs(hash(str(path)))}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _states(P, box, rng, k):
    """Half in the certified ellipsoid (status 0), half uniform in 1.2 x the box (some outside it)."""
    E = np.vstack([ellipsoid_starts(P, k // 2, rng), rng.uniform(1.2 * box.lo[:4], 1.2 * box.hi[:4], (k - k // 2, 4))])
    return -E                                                   # x = -Pi^T ebar, Pi = I


@pytest.mark.skipif(shutil.which("make") is None, reason="no make on the PATH")
def test_generated_c_builds_with_its_makefile_and_is_the_python_law(tmp_path, capsys):
    d, out = tmp_path / "d.json", tmp_path / "c"
    assert main(["design", REF, "--sample-period", "0.001", "--json", str(d)]) == 0
    assert main(["generate", REF, "--design", str(d), "--out", str(out)]) == 0
    capsys.readouterr()
    header = (out / "linpole.h").read_text()
    assert "#define LINPOLE_NR 1 " in header and "#define LINPOLE_NZ 0 " in header
    proc = subprocess.run(["make", "-C", str(out)], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "-Werror" in proc.stdout and "-pedantic" in proc.stdout and proc.stderr == ""
    law = _load(out / "linpole.py").Controller()
    ctrl = controller_for(lp.problem())
    rng = np.random.default_rng(11)
    X = _states(ctrl.design.P, ctrl.sector.box, rng, 4000)
    T, S = law.control_batch(X)
    want = ctrl.evaluate(X)
    assert np.max(np.abs(T - want["tau"]) / np.maximum(1.0, np.abs(want["tau"]))) <= 1e-12
    off = np.abs(want["V"] - 1.0) > 1e-9                         # on the ellipsoid's surface either bit is right
    assert np.array_equal(S[off], want["status"][off])
    assert (S == 0).sum() >= 2000 and (S > 0).any()
    for i in range(0, 4000, 400):
        tau, st = law.control(X[i])
        assert st == S[i] and np.array_equal(tau, T[i])
    tau, st = law.control([np.nan, 0, 0, 0])
    assert st == -1 and not tau.any()
    with pytest.raises(InputArrayError, match="shape"):
        law.control(np.zeros(3))
    # the compiled C in the loop: the command line's Monte Carlo on it finds nothing
    assert main(["-q", "verify", REF, "--design", str(d), "-n", "6", "--t-final", "0.5", "--c"]) == 0
    assert "violations: 0" in capsys.readouterr().out


def test_tracking_c_is_strict_clean_and_its_wrapper_is_the_python_law(tmp_path):
    tc = TrackingController(design_tracking(TrackingProblem(lp.problem(), lp.TRACKING_RANGES)))
    assert tc.design.polytope.r == 1
    write_tree(render(make_track_spec(tc)), tmp_path)
    so = build_shared([tmp_path / "linpole_track.c"], tmp_path / "lib", flags=CFLAGS)   # -Werror -pedantic ...
    assert "-Werror" in CFLAGS and "-pedantic" in CFLAGS
    m = _load(tmp_path / "linpole_track.py")
    law = m.TrackingController(so)
    rng = np.random.default_rng(12)
    k = 2000
    names = tc.inversion.ref_names
    lo = np.array([lp.TRACKING_RANGES.get(n, (0.0, 0.0))[0] for n in names])
    hi = np.array([lp.TRACKING_RANGES.get(n, (0.0, 0.0))[1] for n in names])
    Rho = rng.uniform(lo, hi, (k, lo.size))
    XD = Rho[:, :4]
    X = XD + _states(tc.design.P, tc.design.polytope.sector.box, rng, k)     # ebar = x_d - x
    DDQ = np.stack([Rho[:, 4], rng.uniform(-3, 3, k)], axis=1)               # the cart's is not read
    want = tc.evaluate(X, Rho)
    T, S = law.track_batch(X, XD, DDQ)
    assert np.max(np.abs(T - want["tau"]) / np.maximum(1.0, np.abs(want["tau"]))) <= 1e-12
    off = np.abs(want["V"] - 1.0) > 1e-9
    assert np.array_equal(S[off], want["status"][off]) and (S == 0).sum() >= 1000 and (S > 0).any()
    for i in range(0, k, 250):
        tau, st = law.track_y(np.concatenate([X[i], XD[i], DDQ[i]]))
        assert st == S[i] and np.array_equal(tau, T[i])
