"""Benchmark of the analysis (certificate check of given gains, issue 11) up to p = 12.

The plant is :func:`lmict.symbolic.library.plants.cartpole_chain`: k copies of the paper's cart-pole joined by
springs, p = 2k nonlinearities.  The one-cart design (common gain, mu lowered to the chain's certified
mu) is placed block-diagonally by :func:`lmict.compose`, and :func:`lmict.analyze` decides it on all 2^p
vertices in exact arithmetic.  A negative control (the same X with the gain's sign flipped, -F) must be
refused.  Each k runs in its own process (peak memory per k).  Writes ``OUT/analysis.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

KS = (4, 5, 6)
#: the goals of issue 11 for the analysis: certified at p = 12 in a process under 4 GB
GOAL_P, GOAL_RSS_GB = 12, 4.0


def _one(k: int) -> dict:
    from lmict import analyze, compose, synthesize
    from lmict.symbolic.design.certificate import certified_mu
    from lmict.symbolic.library import plants
    from lmict.symbolic.pipeline import polytope_of, sector_model
    from lmict.symbolic.sector.bounds import bound_sector
    from lmict.symbolic.sector.polytope import build_polytope

    t = {}
    t0 = time.perf_counter()
    whole = plants.chain_problem(k)
    sm = sector_model(whole)
    t["sector_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    b = bound_sector(sm)
    t["bounds_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    poly = build_polytope(sm, b)
    t["polytope_s"] = time.perf_counter() - t0
    mu, _ = certified_mu(poly, whole.spec.tau_max)
    one = plants.chain_problem(1)
    t0 = time.perf_counter()
    sub = synthesize(polytope_of(one), replace(one.spec, mu=min(mu)))
    t["subsystem_design_s"] = time.perf_counter() - t0
    renames = [{nm: nm[:-1] + str(i + 1) for nm in (*sub.polytope.sector.inversion.state_names, "x1")}
               for i in range(k)]
    X, F = compose(poly, [(sub, r) for r in renames])
    t0 = time.perf_counter()
    d = analyze(poly, whole.spec, X, [F])
    t["analysis_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    neg = analyze(poly, whole.spec, X, [-F])
    t["negative_control_s"] = time.perf_counter() - t0
    c = d.certificate
    return {"k": k, "p": poly.sector.p, "vertices": poly.r, "nx": X.shape[0],
            "lmis": len(c.checks), "certified": c.certified, "verified": c.verified,
            "ellipsoid_in_box": c.ellipsoid_in_box, "input_limit_guaranteed": c.input_limit_guaranteed,
            "mu": list(mu), "negative_control_refused": not neg.certificate.verified,
            **t, "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--k", type=int, nargs="*", default=list(KS), help="chain lengths (p = 2k)")
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(_one(args.one)))
        return 0
    rows = []
    for k in args.k:
        t0 = time.perf_counter()
        run = subprocess.run([sys.executable, __file__, "--one", str(k)], capture_output=True, text=True, check=False)
        if run.returncode != 0:
            rows.append({"k": k, "p": 2 * k, "error": run.stderr.strip().splitlines()[-1:]})
        else:
            rows.append(json.loads(run.stdout.strip().splitlines()[-1]) | {"process_s": time.perf_counter() - t0})
        r = rows[-1]
        print(f"k = {k}: p = {r.get('p')}, {r.get('vertices', '?')} vertices, "
              + (f"certified {r['certified']}, negative control refused {r['negative_control_refused']}, "
                 f"polytope {r['polytope_s']:.1f} s, analysis {r['analysis_s']:.1f} s, "
                 f"peak {r['peak_rss_gb']:.2f} GB" if "error" not in r else f"ERROR {r['error']}"), flush=True)
    at = [r for r in rows if r.get("p") == GOAL_P and "error" not in r]
    if not at:
        verdict = "n/a (p = 12 not run)"
    else:
        ok = at[0]["certified"] and at[0]["negative_control_refused"] and at[0]["peak_rss_gb"] <= GOAL_RSS_GB
        verdict = "ok" if ok else "MISSED"
    out = {"machine": platform.platform(), "python": platform.python_version(), "rows": rows,
           "goals": {f"analysis certified at p = {GOAL_P}, negative control refused, peak <= {GOAL_RSS_GB} GB":
                     verdict}}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "analysis.json").write_text(json.dumps(out, indent=2) + "\n")
    print(f"goal: {verdict}; wrote {args.out / 'analysis.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
