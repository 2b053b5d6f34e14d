"""The single-step wrapper keeps per-thread buffers: concurrent callers get their own results."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from lmict.codegen.states import box_states


@pytest.mark.needs_cc
def test_concurrent_single_calls_match_the_batch(ctrl, lib):
    X = box_states(ctrl, 4000, seed=5)
    T_ref, S_ref = lib.control_batch(X)
    results: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def worker(k: int) -> None:
        rows = X[k::4]
        tau = np.empty((len(rows), ctrl.nu))
        st = np.empty(len(rows), int)
        for i, x in enumerate(rows):
            tau[i], st[i] = lib.control(x)
        results[k] = (tau, st)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(4):
        tau, st = results[k]
        assert np.array_equal(tau, T_ref[k::4]) and np.array_equal(st, S_ref[k::4])


@pytest.mark.needs_cc
def test_single_call_accepts_lists_and_refuses_wrong_shapes(ctrl, lib):
    x = box_states(ctrl, 1, seed=6)[0]
    t1, s1 = lib.control(x)
    t2, s2 = lib.control(list(x))
    assert np.array_equal(t1, t2) and s1 == s2
    for bad in (np.zeros(ctrl.nx - 1), np.zeros((1, ctrl.nx)), 1.0):
        with pytest.raises(ValueError, match="shape"):
            lib.control(bad)
