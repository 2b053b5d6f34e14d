"""Benchmark of stages 3-4 and the conservatism table: every library plant, every relaxation.

Each plant runs in its own process (so that the peak memory is its own).  Per plant:

* the whole default design as ``lmict design`` does it (factorize, bound, synthesize, verify) after
  imports, with ``construct_s``, ``solve_s``, ``verify_s`` of the synthesis and the peak memory;
* for every relaxation (tuan, wang, input, common) that fits: the number of stability LMIs, the times,
  the largest certified decay rate alpha (bisection, each step a full certified design), and the volume
  of the certified ellipsoid (log-det objective at the plant's alpha) relative to the box.

Goals (issue 11) are reported ok / missed, with the numbers they are judged on.  Writes
``OUT/design.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import resource
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

RELAXATIONS = ("tuan", "wang", "input", "common")
BISECTION_STEPS = 6
#: the table measures relaxations up to this many stability LMIs (beyond: reported as skipped, with why)
TABLE_MAX_LMIS = 4096
#: and bisects alpha only where one certified design takes at most this long
BISECTION_MAX_DESIGN_S = 5.0


def _ellipsoid_fraction(P, box) -> float:
    """vol{e' P e <= 1} / vol(box) = V_n det(P)^(-1/2) / prod(hi - lo), V_n the unit-ball volume."""
    import numpy as np

    n = P.shape[0]
    log_vn = (n / 2) * math.log(math.pi) - math.lgamma(n / 2 + 1)
    log_box = float(np.sum(np.log(np.asarray(box.upper, float) - np.asarray(box.lower, float))))
    return math.exp(log_vn - 0.5 * np.linalg.slogdet(P)[1] - log_box)


def _certified(poly, spec):
    from lmict.symbolic.design.synthesis import synthesize
    from lmict.symbolic.errors import LmictError

    try:
        d = synthesize(poly, spec)
    except LmictError:
        return None
    return d if d.certificate.certified else None


def _max_alpha(poly, spec, hi0: float) -> float:
    """Largest alpha with a certified design, by bisection on [0, hi] (hi doubled until it fails)."""
    if _certified(poly, replace(spec, alpha=0.0)) is None:
        return float("nan")
    lo, hi = 0.0, hi0
    while _certified(poly, replace(spec, alpha=hi)) is not None and hi < 64:
        lo, hi = hi, 2 * hi
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if _certified(poly, replace(spec, alpha=mid)) is not None:
            lo = mid
        else:
            hi = mid
    return lo


def one(name: str, runs: int) -> dict:
    """All measurements of one plant (run in a fresh process)."""
    from lmict.symbolic.design.certificate import formulation_of
    from lmict.symbolic.design.synthesis import synthesize
    from lmict.symbolic.errors import LmictError, ProblemSizeError
    from lmict.symbolic.library import plants
    from lmict.symbolic.pipeline import sector_model
    from lmict.symbolic.sector.bounds import bound_sector
    from lmict.symbolic.sector.polytope import build_polytope

    warm = plants.problem("cartpole")                 # imports and first-call overheads
    wsm = sector_model(warm)
    synthesize(build_polytope(wsm, bound_sector(wsm)), warm.spec)
    problem = plants.problem(name)
    t0 = time.perf_counter()
    sm = sector_model(problem)
    t1 = time.perf_counter()
    bounds = bound_sector(sm)
    poly = build_polytope(sm, bounds)
    t2 = time.perf_counter()
    design = synthesize(poly, problem.spec)
    t3 = time.perf_counter()
    row: dict = {"p": sm.p, "vertices": 2 ** sm.p, "factorize_s": t1 - t0, "bound_s": t2 - t1,
                 "design_s": t3 - t2, "whole_design_s": t3 - t0, "exactness_residual": poly.max_residual,
                 "max_enclosure_overestimate": max((z.overestimate for z in bounds.z), default=0.0),
                 "certified": design.certificate.certified, "relaxation": design.formulation.kind,
                 "relaxation_reason": design.formulation.reason, "n_lmis": design.n_lmis, **design.timings}
    if runs > 1 and sm.p <= 6:
        times = []
        for _ in range(runs):
            t = time.perf_counter()
            sector_model(problem)
            b = bound_sector(sm)
            synthesize(build_polytope(sm, b), problem.spec)
            times.append(time.perf_counter() - t)
        row["whole_design_s"] = statistics.median(times)
    table = {}
    for kind in RELAXATIONS:
        spec = replace(problem.spec, relaxation=kind)
        try:
            f = formulation_of(poly, spec)
        except ProblemSizeError as err:
            table[kind] = {"refused": str(err).split(";")[0]}
            continue
        if kind == "input" and f.r_gains == 2 ** sm.p:
            table[kind] = {"same_as": "tuan (B depends on every premise)"}
            continue
        entry: dict = {"stability_lmis": f.n_stability(), "gains": f.r_gains}
        if f.n_stability() > TABLE_MAX_LMIS:
            entry["skipped"] = (f"{f.n_stability()} stability LMIs: beyond this benchmark's budget "
                                f"({TABLE_MAX_LMIS}); the design itself is possible (lmict design --relaxation {kind})")
            table[kind] = entry
            continue
        t = time.perf_counter()
        try:
            d = synthesize(poly, spec)
            entry.update(certified=d.certificate.certified, n_lmis=d.n_lmis, **d.timings)
        except LmictError as err:
            entry.update(certified=False, error=f"{type(err).__name__}: {str(err)[:160]}")
        one_design = time.perf_counter() - t
        entry["design_s"] = one_design
        if one_design > BISECTION_MAX_DESIGN_S:
            entry["max_certified_alpha"] = None
            entry["ellipsoid_fraction_of_box"] = None
            entry["skipped"] = (f"one design takes {one_design:.1f} s: no bisection "
                                f"(limit {BISECTION_MAX_DESIGN_S:g} s per design)")
            table[kind] = entry
            continue
        entry["max_certified_alpha"] = _max_alpha(poly, spec, max(problem.spec.alpha, 0.25))
        vol = _certified(poly, replace(spec, objective="logdet"))
        entry["ellipsoid_fraction_of_box"] = None if vol is None else _ellipsoid_fraction(vol.P, sm.box)
        table[kind] = entry
    row["relaxations"] = table
    row["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return row


def _goals(res: dict) -> dict:
    goals = {}
    P = res["plants"]
    for name, row in P.items():
        if "error" in row:
            continue
        goals[f"{name}: construct_s <= solve_s"] = {
            "ok": row["construct_s"] <= row["solve_s"], "construct_s": row["construct_s"], "solve_s": row["solve_s"]}
        if row["p"] >= 7 or row["n"] >= 3:
            goals[f"{name}: certified design <= 60 s, <= 4 GB"] = {
                "ok": row["certified"] and row["whole_design_s"] <= 60 and row["peak_rss_mb"] <= 4096,
                "whole_design_s": row["whole_design_s"], "peak_rss_mb": row["peak_rss_mb"]}
        if row["p"] == 4:
            goals[f"{name}: design after imports <= 0.5 s"] = {"ok": row["whole_design_s"] <= 0.5,
                                                               "whole_design_s": row["whole_design_s"]}
    if "cartpole" in P and "error" not in P["cartpole"]:
        goals["cartpole: design after imports <= 0.2 s"] = {"ok": P["cartpole"]["whole_design_s"] <= 0.2,
                                                            "whole_design_s": P["cartpole"]["whole_design_s"]}
    return goals


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--plants", nargs="*")
    args = ap.parse_args(argv)
    if args.one:
        from lmict.symbolic.library import plants

        row = one(args.one, args.runs)
        row["n"] = plants.get(args.one).n
        print(json.dumps(row))
        return 0
    from lmict.symbolic.library import plants

    names = args.plants or sorted(plants.LIBRARY)
    res: dict = {"plants": {}, "machine": {"python": platform.python_version(), "platform": platform.platform()}}
    print(f"{'plant':16s} {'p':>2s} {'whole s':>8s} {'constr s':>8s} {'solve s':>8s} {'verify s':>8s} {'MB':>6s}  "
          "relaxation: LMIs, max alpha, ellipsoid/box")
    for name in names:
        out = subprocess.run([sys.executable, __file__, "--one", name, "--runs", str(args.runs)],
                             capture_output=True, text=True, check=False)
        if out.returncode != 0:
            res["plants"][name] = {"error": out.stderr.strip().splitlines()[-1] if out.stderr.strip() else "?"}
            print(f"{name:16s} ERROR {res['plants'][name]['error']}")
            continue
        row = json.loads(out.stdout.strip().splitlines()[-1])
        res["plants"][name] = row
        def cell(k: str, v: dict) -> str:
            if "refused" in v or "same_as" in v or "skipped" in v:
                return f"{k}: {v.get('stability_lmis', '-')}, " + ("refused" if "refused" in v else
                                                                  "= tuan" if "same_as" in v else "skipped")
            a = v.get("max_certified_alpha")
            vol = v.get("ellipsoid_fraction_of_box")
            return (f"{k}: {v['stability_lmis']}, {'n/a' if a is None or a != a else f'{a:.3g}'}, "
                    f"{'n/a' if vol is None else f'{vol:.2e}'}")

        rel = "; ".join(cell(k, v) for k, v in row["relaxations"].items())
        print(f"{name:16s} {row['p']:2d} {row['whole_design_s']:8.3f} {row['construct_s']:8.3f} "
              f"{row['solve_s']:8.3f} {row['verify_s']:8.3f} {row['peak_rss_mb']:6.0f}  {rel}", flush=True)
    res["goals"] = _goals(res)
    for g, v in res["goals"].items():
        print(f"  {'ok    ' if v['ok'] else 'MISSED'} {g}")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "design.json").write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
        print(f"wrote {args.out / 'design.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
