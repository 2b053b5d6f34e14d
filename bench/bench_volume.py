"""Benchmark of ``--objective volume`` (issue 27): the largest certified region per library plant.

For each plant, at its suggested alpha and at alpha = 0.05 (the suggested box, tau_max and outputs), writes
``OUT/volume.json`` with

* the suggested design (objective feasibility on the suggested box) and its volume;
* the volume search (:func:`lmict.symbolic.design.regionsearch.largest_region`, its defaults): the box found, the
  rigorous lower bound on the 2n-volume of {e'Pe <= 1}, the candidates tried and certified, the wall time;
* the Monte Carlo of the found design on the true plant, every start on the ellipsoid's boundary (compiled
  kernel, 1,000 x 5 s): its violations;
* the true basin on the plane (first coordinate, its velocity) estimated on a 41 x 41 grid over 2x the found box
  (:func:`lmict.codegen.basin.estimate_basin`, 10 s, kept: converged with |tau| <= tau_max) and the fraction of
  it certified.

The issue's goals are checked and printed: cart-pole at alpha = 0.05, tau_max = 20 N: volume >= 0.81; acrobot at
alpha = 0.05, tau_max = 50 N m: >= 9.2e-3; both boundary Monte Carlos clean.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

PLANTS = ("cartpole", "acrobot", "pendubot", "furuta", "reaction_wheel")
GOALS = {"cartpole": 0.81, "acrobot": 9.2e-3}


def _row(name: str, alpha: float | None) -> dict:
    from lmict.codegen.basin import estimate_basin
    from lmict.codegen.montecarlo import monte_carlo
    from lmict.symbolic.design.controller import Controller
    from lmict.symbolic.design.regionsearch import largest_region, region_volume
    from lmict.symbolic.errors import LmictError
    from lmict.symbolic.library import plants
    from lmict.symbolic.pipeline import solve

    pr = plants.problem(name)
    if alpha is not None:
        pr = pr.replace(spec={"alpha": alpha})
    row: dict = {"alpha": pr.spec.alpha, "tau_max": list(pr.spec.tau_max or ()), "start_box": pr.box}
    try:
        t = time.perf_counter()
        d0 = solve(pr)
        row["suggested"] = {"certified": d0.certificate.certified, "volume": region_volume(d0.P, d0.X).inner,
                            "seconds": time.perf_counter() - t}
    except LmictError as err:
        row["suggested"] = {"error": f"{type(err).__name__}: {str(err)[:200]}"}
    try:
        t = time.perf_counter()
        res = largest_region(pr)
    except LmictError as err:
        row["volume"] = {"error": f"{type(err).__name__}: {str(err)[:200]}"}
        return row
    row["volume"] = {"box": res.box, "volume": res.volume.inner, "region_volume": res.volume.region,
                     "candidates": len(res.candidates), "certified": sum(c.certified for c in res.candidates),
                     "stopped": res.stopped, "seconds": time.perf_counter() - t,
                     "certified_design": res.design.certificate.certified,
                     "torque_claim": res.design.spec.torque_claim, "claim_choice": res.claim.lstrip("; ")}
    ctrl = Controller(res.design)
    rep = monte_carlo(ctrl, n=1000, t_final=5.0, boundary_fraction=1.0)
    row["monte_carlo_boundary"] = {"n": rep.n, "on_boundary": rep.n_boundary, "violations": rep.n_violations,
                                   "engine": rep.engine, "wall_s": rep.wall_time}
    basin = estimate_basin(ctrl, (0, ctrl.nx // 2), grid=41, extent=2.0, t_final=10.0)
    row["basin"] = basin.to_dict()
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    ap.add_argument("--plants", nargs="*", default=list(PLANTS))
    args = ap.parse_args(argv)
    out: dict = {"machine": platform.platform(), "python": platform.python_version(), "plants": {}}
    ok = True
    for name in args.plants:
        out["plants"][name] = {}
        for label, alpha in (("default_alpha", None), ("alpha_0.05", 0.05)):
            row = _row(name, alpha)
            out["plants"][name][label] = row
            v = row.get("volume", {})
            mc = row.get("monte_carlo_boundary", {})
            print(f"{name:16s} alpha = {row['alpha']:<5g} suggested {row['suggested'].get('volume', float('nan')):.4g}"
                  f"  volume search {v.get('volume', float('nan')):.4g} ({v.get('candidates', 0)} candidates, "
                  f"{v.get('seconds', 0):.1f} s, {v.get('stopped', v.get('error', ''))})  boundary MC violations "
                  f"{mc.get('violations')}  basin certified {row.get('basin', {}).get('fraction_certified')}"
                  f"\n  box {v.get('box')} claim {v.get('torque_claim')} basin {row.get('basin')}", flush=True)
            if alpha == 0.05 and name in GOALS:
                met = v.get("volume", 0.0) >= GOALS[name] and mc.get("violations") == 0
                ok &= met
                print(f"  goal volume >= {GOALS[name]:g} and a clean boundary Monte Carlo: "
                      f"{'ok' if met else 'MISSED'}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "volume.json").write_text(json.dumps(out, indent=1, sort_keys=True, default=str) + "\n")
    print(f"wrote {args.out / 'volume.json'}")
    print(f"goals: {'all met' if ok else 'MISSED (see above)'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
