"""The ctypes wrapper (the runtime of every generated <plant>.py): what it refuses, and that it never writes
into read-only memory (issue 10.7)."""

from __future__ import annotations

import mmap

import numpy as np
import pytest

from lmict.codegen.build import runtime
from lmict.codegen.states import box_states
from lmict.symbolic.errors import InputArrayError, LmictError

pytestmark = pytest.mark.needs_cc


def test_the_runtime_errors_are_lmict_errors():
    rt = runtime()
    assert rt.InputArrayError is InputArrayError and issubclass(rt.InputArrayError, (LmictError, ValueError))
    assert issubclass(rt.BuildError, LmictError)


def test_read_only_outputs_are_refused_and_untouched(lib, ctrl, tmp_path):
    X = box_states(ctrl, 8, seed=1)
    blob = bytes(8 * 8)
    T_ro = np.frombuffer(blob, dtype=np.float64).reshape(8, 1)  # over an immutable bytes object
    S = np.empty(8, lib.status_dtype)
    with pytest.raises(InputArrayError, match="read-only"):
        lib.control_batch(X, out=(T_ro, S))
    assert blob == bytes(8 * 8)
    path = tmp_path / "out.bin"
    path.write_bytes(bytes(8 * 8))
    with open(path, "rb") as fh:
        mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        T_map = np.frombuffer(mm, dtype=np.float64).reshape(8, 1)
        with pytest.raises(InputArrayError, match="read-only"):
            lib.control_batch(X, out=(T_map, S))
        del T_map
        mm.close()
    assert path.read_bytes() == bytes(8 * 8)
    T = np.empty((8, 1))
    S_ro = np.zeros(8, lib.status_dtype)
    S_ro.flags.writeable = False
    with pytest.raises(InputArrayError, match="read-only"):
        lib.control_batch(X, out=(T, S_ro))
    assert np.all(S_ro == 0)


def test_bad_output_layouts_are_refused(lib, ctrl):
    X = box_states(ctrl, 6, seed=2)
    good_S = np.empty(6, lib.status_dtype)
    for T, what in ((np.empty((6, 2)), "shape"), (np.empty((6, 1), np.float32), "float64"),
                    (np.empty((6, 2))[:, :1], "contiguous"), (np.ma.zeros((6, 1)), "ndarray")):
        with pytest.raises(InputArrayError, match=what):
            lib.control_batch(X, out=(T, good_S))
    with pytest.raises(InputArrayError, match="int"):
        lib.control_batch(X, out=(np.empty((6, 1)), np.empty(6, np.int16)))
    buf = np.zeros(12)
    T = buf[:6].reshape(6, 1)
    S = buf.view(lib.status_dtype)[:6]  # the statuses would land on the torques
    with pytest.raises(InputArrayError, match="overlap"):
        lib.control_batch(X, out=(T, S))
    Xc = np.ascontiguousarray(X)
    with pytest.raises(InputArrayError, match="overlap"):  # the torques would overwrite the states being read
        lib.control_batch(Xc, out=(Xc.reshape(-1)[:6].reshape(6, 1), good_S))
    with pytest.raises(InputArrayError, match="pair"):
        lib.control_batch(X, out=np.empty(6))


def test_complex_masked_and_non_numeric_inputs_are_refused(lib, ctrl):
    x = box_states(ctrl, 1, seed=3)[0]
    X = box_states(ctrl, 4, seed=4)
    for bad, what in ((x.astype(complex), "complex"), (np.ma.masked_array(x, mask=[0, 1, 0, 0]), "masked"),
                      (np.array(["a", "b", "c", "d"]), "real numbers"),
                      (np.array([1, 2, 3, object()]), "real numbers")):
        with pytest.raises(InputArrayError, match=what):
            lib.control(bad)
    for bad, what in ((X.astype(complex), "complex"), (np.ma.masked_array(X), "masked"), ([[1, 2], [3]], "numbers")):
        with pytest.raises(InputArrayError, match=what):
            lib.control_batch(bad)
    # what is accepted: lists, integers, booleans, read-only inputs, other float types (converted)
    t1, s1 = lib.control(x)
    x_ro = x.copy()
    x_ro.flags.writeable = False
    for ok in (list(x), x_ro, x.astype(np.float32).astype(np.float64)):
        t, s = lib.control(ok)
        assert s == s1
    assert lib.control(np.zeros(ctrl.nx, int))[1] == 0
    X_ro = X.copy()
    X_ro.flags.writeable = False
    T, S = lib.control_batch(X_ro)
    assert np.array_equal(T, lib.control_batch(X)[0])
