"""Benchmark of the sampled-data certificate (issue 13): h* per library plant, Monte Carlo at h*, a table of
h* against alpha and tau_max for the paper's cart-pole, and how far above h* a violation is first seen.

Writes ``OUT/sampled.json``.  Monte Carlo at h* uses 1,000 starts (half on the ellipsoid's boundary) for
min(3 s, 2,000 samples) with the torque held and RK4 at h*/2; the violation search simulates 200 starts for
2 s at periods h* x 2^k until one breaks a claim (the certificate's claims at that period being the
ellipsoid's invariance).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from dataclasses import replace
from pathlib import Path

PLANTS = ("cartpole", "acrobot", "pendubot", "furuta", "reaction_wheel", "double_cartpole", "arm3_aap", "arm3_paa")


def _per_plant(name: str, n_mc: int) -> dict:
    from lmict.symbolic.design.controller import Controller
    from lmict.symbolic.design.synthesis import synthesize
    from lmict.symbolic.errors import LmictError
    from lmict.symbolic.evaluate.montecarlo import monte_carlo
    from lmict.symbolic.library import plants
    from lmict.symbolic.pipeline import polytope_of
    from lmict.symbolic.sampled.emulation import certify_sampled

    problem = plants.problem(name)
    poly = polytope_of(problem)
    row: dict = {}
    for objective in ("feasibility", "gains"):
        try:
            d = synthesize(poly, replace(problem.spec, objective=objective))
        except LmictError as err:
            row[objective] = {"error": f"{type(err).__name__}: {str(err)[:160]}"}
            continue
        ctrl = Controller(d)
        t = time.perf_counter()
        try:
            c = certify_sampled(ctrl)
        except LmictError as err:
            row[objective] = {"error": f"{type(err).__name__}: {str(err)[:160]}"}
            continue
        entry = {"h_star_s": c.h_star, "certificate_s": time.perf_counter() - t, "bounds": c.bounds.to_dict()}
        if c.h_star > 0 and objective == "feasibility":
            h = c.h_star
            at = certify_sampled(ctrl, h, c.bounds)
            t_final = min(3.0, 2000 * h)
            t = time.perf_counter()
            rep = monte_carlo(ctrl, n=n_mc, t_final=t_final, dt=h / 2, sample_period=h, gamma=at.gamma)
            entry["monte_carlo_at_h_star"] = {"n": n_mc, "t_final_s": t_final, "violations": rep.n_violations,
                                             "wall_s": time.perf_counter() - t, "worst": rep.worst}
            entry["first_violation"] = _first_violation(ctrl, h)
        row[objective] = entry
    return row


def _first_violation(ctrl, h_star: float) -> dict:
    """The smallest period h* 2^k (k = 1 .. 12, H <= 0.5 s) at which Monte Carlo finds a violation."""
    from lmict.symbolic.evaluate.montecarlo import monte_carlo

    H = h_star
    for _ in range(12):
        H *= 2
        if H > 0.5:
            break
        t_final = min(2.0, 2000 * H)
        rep = monte_carlo(ctrl, n=200, t_final=t_final, dt=min(1e-3, H / 2), sample_period=H)
        if rep.n_violations:
            return {"period_s": H, "ratio_to_h_star": H / h_star, "violations": rep.n_violations, "n": 200,
                    "t_final_s": t_final}
    return {"period_s": None, "note": f"no violation up to {H:.3g} s"}


def _table() -> list[dict]:
    """h* of the paper's cart-pole against alpha and tau_max (certified designs, feasibility objective)."""
    from lmict.symbolic.design.controller import Controller
    from lmict.symbolic.design.synthesis import synthesize
    from lmict.symbolic.errors import LmictError
    from lmict.symbolic.library import plants
    from lmict.symbolic.pipeline import polytope_of
    from lmict.symbolic.sampled.emulation import certify_sampled

    problem = plants.problem("cartpole")
    poly = polytope_of(problem)
    rows = []
    for alpha in (0.25, 0.5, 1.0, 2.0):
        for tau_max in (15.0, 20.0, 30.0):
            for objective in ("feasibility", "gains"):
                spec = replace(problem.spec, alpha=alpha, tau_max=(tau_max,), objective=objective)
                try:
                    d = synthesize(poly, spec)
                    hs = certify_sampled(Controller(d)).h_star if d.certificate.certified else None
                except LmictError as err:
                    rows.append({"alpha": alpha, "tau_max": tau_max, "objective": objective,
                                 "h_star_s": None, "why": type(err).__name__})
                    continue
                rows.append({"alpha": alpha, "tau_max": tau_max, "objective": objective, "h_star_s": hs})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--plants", nargs="*", default=list(PLANTS))
    args = ap.parse_args(argv)
    res: dict = {"plants": {}, "machine": {"python": platform.python_version(), "platform": platform.platform()}}
    print(f"{'plant':16s} {'objective':12s} {'h* ms':>10s} {'MC at h*':>14s} {'first violation':>22s}")
    for name in args.plants:
        row = _per_plant(name, args.n)
        res["plants"][name] = row
        for obj, e in row.items():
            if "error" in e:
                print(f"{name:16s} {obj:12s} {e['error'][:70]}")
                continue
            mc = e.get("monte_carlo_at_h_star")
            fv = e.get("first_violation", {})
            mc_text = f"{mc['violations']}/{mc['n']}" if mc else "-"
            if fv.get("period_s"):
                fv_text = f"{fv['period_s'] * 1e3:.4g} ms (x{fv['ratio_to_h_star']:.0f})"
            else:
                fv_text = fv.get("note", "-")
            print(f"{name:16s} {obj:12s} {e['h_star_s'] * 1e3:10.4g} {mc_text:>14s} {fv_text:>22s}", flush=True)
    res["cartpole_table"] = _table()
    print("cart-pole h* [ms] against alpha and tau_max (feasibility / gains objective):")
    for r in res["cartpole_table"]:
        hs = r["h_star_s"]
        print(f"  alpha {r['alpha']:<5g} tau_max {r['tau_max']:<5g} {r['objective']:12s} "
              f"{'n/a (' + r.get('why', 'not certified') + ')' if hs is None else f'{hs * 1e3:.4g}'}")
    cp = res["plants"].get("cartpole", {}).get("feasibility", {})
    res["goals"] = {"cartpole h* >= 1 ms": {"ok": cp.get("h_star_s", 0) >= 1e-3, "h_star_s": cp.get("h_star_s")},
                    "0 violations at h* (every plant with h* > 0)": {
                        "ok": all(e.get("monte_carlo_at_h_star", {}).get("violations", 0) == 0
                                  for r in res["plants"].values() for e in r.values())}}
    for g, v in res["goals"].items():
        print(f"  {'ok    ' if v['ok'] else 'MISSED'} {g}")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "sampled.json").write_text(json.dumps(res, indent=1, sort_keys=True, default=float) + "\n")
        print(f"wrote {args.out / 'sampled.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
