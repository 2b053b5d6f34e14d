"""Benchmark: derivation of M(q) and N(q, dq) by lmict versus sympy's LagrangesMethod.

For every library plant, times

* lmict: the library function (``Plant.from_lagrangian`` on CasADi symbols, including its input
  checks), median of ``--lmict-runs`` runs;
* sympy: ``sympy.physics.mechanics.LagrangesMethod`` on the same Lagrangian (the plant's
  :class:`~lmict.symbolic.library.lagrangians.LagrangianSpec` evaluated with sympy symbols; Rayleigh dissipation as
  generalized forces), ``form_lagranges_equations()`` plus ``mass_matrix`` and ``forcing``, median
  of ``--sympy-runs`` runs.

``lmict_core_s`` additionally times only the symbolic part (Hessian, Christoffel form, gradients)
without the input checks of ``Plant``.  Both results are also compared numerically at random
points (``max_abs_diff``) so the two derivations are known to agree.  Writes ``DIR/model.json``::

    {"plants": {name: {"lmict_s": .., "sympy_s": .., "speedup": .., "lmict_core_s": ..,
                       "speedup_core": .., "max_abs_diff": .., ...}},
     "machine": {...}}

Usage: ``python bench/bench_model.py --out DIR``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import sympy as sp
from sympy.physics import mechanics as me

from lmict.symbolic.library import lagrangians, plants
from lmict.symbolic.model.lagrange import coriolis
from lmict.symbolic.model.plant import Plant


def _median_time(fn: Callable[[], Any], runs: int) -> tuple[float, Any]:
    times, out = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def sympy_derivation(spec: lagrangians.LagrangianSpec) -> tuple[sp.Matrix, sp.Matrix, list, list, dict]:
    """Mass matrix and forcing of ``spec`` by ``LagrangesMethod``.

    Returns
    -------
    mass_matrix, forcing : sympy.Matrix
        :math:`M(q)` and :math:`-N(q, \\dot q)` (no input torque).
    q, dq : list
        The dynamic symbols and their derivatives.
    psyms : dict
        Parameter name -> sympy symbol.
    """
    t = me.dynamicsymbols._t
    q = list(me.dynamicsymbols(" ".join(f"q_{c}" for c in spec.coords)))
    dq = [qi.diff(t) for qi in q]
    psyms = {k: sp.Symbol(k) for k in spec.params}
    T, V, D = spec.energies(q, dq, psyms, sp)
    frame = me.ReferenceFrame("F")
    forces = []
    D = sp.sympify(D)
    if D != 0:
        # Rayleigh dissipation: one point per coordinate moving with velocity dq_i along F.x
        # carries the force -dD/d(dq_i), which is then exactly the generalized force on q_i.
        for c, dqi in zip(spec.coords, dq, strict=True):
            pt = me.Point(f"P_{c}")
            pt.set_vel(frame, dqi * frame.x)
            forces.append((pt, -sp.diff(D, dqi) * frame.x))
    lm = me.LagrangesMethod(T - V, q, forcelist=forces or None, frame=frame)
    lm.form_lagranges_equations()
    return lm.mass_matrix, lm.forcing, q, dq, psyms


def lmict_core(spec: lagrangians.LagrangianSpec) -> tuple[ca.SX, ca.SX]:
    """Only the symbolic part of ``Plant.from_lagrangian``: M = d2T/ddq2, N by Christoffel symbols.

    No input validation, no positive-definiteness sampling; used to show where the time of the
    library call goes.
    """
    q = ca.vertcat(*[ca.SX.sym(c) for c in spec.coords])
    dq = ca.vertcat(*[ca.SX.sym(v) for v in spec.velocity_names()])
    p = {k: ca.SX.sym(k) for k in spec.params}
    T, V, D = spec.energies(ca.vertsplit(q), ca.vertsplit(dq), p, ca)
    M = ca.hessian(T, dq)[0]
    N = coriolis(M, q, dq) + ca.gradient(V, q) + ca.gradient(ca.SX(D), dq)
    return M, N


def _compare(plant: Plant, spec: lagrangians.LagrangianSpec, M_s, F_s, q, dq, psyms, k: int = 8) -> float:
    qs = sp.symbols(f"qq0:{len(q)}")
    dqs = sp.symbols(f"dd0:{len(q)}")
    sub = dict(zip(dq, dqs, strict=True))
    sub.update(dict(zip(q, qs, strict=True)))
    vals = [spec.params[k_] for k_ in psyms]
    args = (*qs, *dqs, *psyms.values())
    fM = sp.lambdify(args, M_s.xreplace(sub), "numpy")
    fF = sp.lambdify(args, F_s.xreplace(sub), "numpy")
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(k):
        qv, dv = rng.uniform(-np.pi, np.pi, plant.n), rng.uniform(-3, 3, plant.n)
        a = (*qv, *dv, *vals)
        worst = max(worst, np.abs(np.array(fM(*a), float) - plant.M(qv)).max(),
                    np.abs(np.array(fF(*a), float).ravel() + plant.N(qv, dv)).max())
    return float(worst)


def machine() -> dict[str, Any]:
    """A description of the machine and the library versions."""
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "casadi": ca.__version__,
        "sympy": sp.__version__,
        "numpy": np.__version__,
    }


def run(lmict_runs: int = 7, sympy_runs: int = 3, names: list[str] | None = None) -> dict[str, Any]:
    """Time every plant; return the JSON-able result."""
    out: dict[str, Any] = {}
    for name in names or list(plants.LIBRARY):
        factory = plants.LIBRARY[name]
        spec = lagrangians.SPECS[name]
        factory()  # warm-up (imports, CasADi JIT-free first call)
        t_l, plant = _median_time(factory, lmict_runs)
        t_c, _ = _median_time(lambda spec=spec: lmict_core(spec), lmict_runs)
        t_s, (M_s, F_s, q, dq, psyms) = _median_time(lambda spec=spec: sympy_derivation(spec), sympy_runs)
        out[name] = {
            "lmict_s": t_l,
            "sympy_s": t_s,
            "speedup": t_s / t_l,
            "lmict_core_s": t_c,
            "speedup_core": t_s / t_c,
            "max_abs_diff": _compare(plant, spec, M_s, F_s, q, dq, psyms),
            "n": plant.n,
            "lmict_runs": lmict_runs,
            "sympy_runs": sympy_runs,
        }
    return {"plants": out, "machine": machine()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path, help="output directory (model.json is written there)")
    ap.add_argument("--lmict-runs", type=int, default=7)
    ap.add_argument("--sympy-runs", type=int, default=3)
    ap.add_argument("--plants", nargs="*", default=None, help="subset of library plants")
    args = ap.parse_args(argv)
    if args.lmict_runs < 5 or args.sympy_runs < 3:
        ap.error("use at least 5 lmict runs and 3 sympy runs")
    res = run(args.lmict_runs, args.sympy_runs, args.plants)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "model.json").write_text(json.dumps(res, indent=2) + "\n")
    print(f"{'plant':<16} {'n':>2} {'lmict [ms]':>11} {'sympy [ms]':>11} {'speedup':>8} "
          f"{'core [ms]':>10} {'core x':>7} {'|diff|':>9}")
    for name, r in res["plants"].items():
        print(f"{name:<16} {r['n']:>2} {1e3 * r['lmict_s']:>11.2f} {1e3 * r['sympy_s']:>11.2f} "
              f"{r['speedup']:>7.1f}x {1e3 * r['lmict_core_s']:>10.2f} {r['speedup_core']:>6.1f}x "
              f"{r['max_abs_diff']:>9.1e}")
    slow = [n for n, r in res["plants"].items() if r["speedup"] < 20]
    print(f"goal lmict >= 20x faster: {'met' if not slow else 'NOT met for ' + ', '.join(slow)}")
    print(f"wrote {args.out / 'model.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
