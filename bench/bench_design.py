"""Benchmark of stages 3-4: factorize + bound each library plant, and design those with p <= 6.

Writes ``OUT/design.json``: per plant the number of nonlinearities p, the time to factorize and to
bound (median of runs), the exactness residual, the worst enclosure over-estimate, and for p <= 6 the
design time after imports (warm), the number of LMIs and their sizes, and whether it is certified.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

from lmict.symbolic import plants
from lmict.symbolic.bounds import bound_sector
from lmict.symbolic.design import synthesize
from lmict.symbolic.errors import LmictError
from lmict.symbolic.pipeline import sector_model
from lmict.symbolic.polytope import build_polytope


def _median_time(fn, runs: int):
    times, out = [], None
    for _ in range(runs):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    res: dict = {"plants": {}, "machine": {"python": platform.python_version(), "platform": platform.platform()}}
    # warm the imports and cvxpy's first-call overhead
    warm_problem = plants.problem("cartpole")
    warm = sector_model(warm_problem)
    synthesize(build_polytope(warm, bound_sector(warm)), warm_problem.spec)
    print(f"{'plant':16s} {'p':>2s} {'factorize s':>11s} {'bound s':>8s} {'residual':>9s} {'design s':>9s} "
          f"{'LMIs':>5s} {'sizes':>10s} certified")
    for name in sorted(plants.LIBRARY):
        problem = plants.problem(name)
        t_f, sm = _median_time(lambda problem=problem: sector_model(problem), args.runs)
        t_b, b = _median_time(lambda sm=sm: bound_sector(sm), args.runs)
        poly = build_polytope(sm, b)
        row = {"p": sm.p, "factorize_s": t_f, "bound_s": t_b, "factorize_and_bound_s": t_f + t_b,
               "exactness_residual": poly.max_residual,
               "max_enclosure_overestimate": max((z.overestimate for z in b.z), default=0.0)}
        if sm.p <= 6:
            try:
                t_d, d = _median_time(lambda poly=poly, problem=problem: synthesize(poly, problem.spec), args.runs)
                row.update(design_s=t_d, n_lmis=d.n_lmis, lmi_sizes=sorted(set(d.lmi_sizes)),
                           certified=d.certificate.certified, mu=list(d.mu) if d.mu else None)
            except LmictError as err:
                row.update(design_s=None, design_error=f"{type(err).__name__}: {err}")
        res["plants"][name] = row
        print(f"{name:16s} {sm.p:2d} {t_f:11.3f} {t_b:8.3f} {poly.max_residual:9.1e} "
              f"{row.get('design_s') or float('nan'):9.3f} {row.get('n_lmis', 0):5d} "
              f"{str(row.get('lmi_sizes', '-')):>10s} {row.get('certified', '-')}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "design.json").write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out / 'design.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
