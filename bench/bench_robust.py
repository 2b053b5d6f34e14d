"""Benchmark of robust certificates (issue 26): per library plant, the largest relative uncertainty
:math:`\\pm r` of each physical parameter alone, and of all masses together, that the robust certificate
(lmict.symbolic.robust.synthesis) covers at the plant's suggested problem; the design time of each attempt;
and the issue's own cart-pole intervals and acrobot masses at +-10 %.

r is searched over a fixed ladder (:data:`LADDER`) by bisection on the ladder's index (a larger r that certifies
after a smaller one failed is possible in principle: the search reports the ladder value it ends on, each
reported value certified).  Writes ``OUT/robust.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

PLANTS = ("cartpole", "reaction_wheel", "furuta", "pendubot", "acrobot")
LADDER = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5)
GRAVITY = {"g"}
#: plants whose every attempt takes a minute or more (1024 robust LMIs of size 14 in the corner form): the masses
#: (or all lumped parameters)
#: together only
QUICK = ("pendubot", "acrobot")


def _attempt(problem, unc: dict) -> dict:
    from lmict.symbolic.errors import LmictError
    from lmict.symbolic.pipeline import polytope_of
    from lmict.symbolic.robust.perturbation import ParameterBox
    from lmict.symbolic.robust.synthesis import robust_synthesize

    t0 = time.perf_counter()
    try:
        pr = problem.replace(uncertain=unc)
        poly = polytope_of(pr)
        d = robust_synthesize(poly, pr.spec, ParameterBox.of(pr.uncertain, pr.plant))
        ok = d is not None and d.certificate.certified
        why = "" if ok else ("infeasible" if d is None else "; ".join(d.certificate.notes[:1]))
    except LmictError as err:
        ok, why = False, f"{type(err).__name__}: {str(err)[:200]}"
    return {"certified": ok, "seconds": round(time.perf_counter() - t0, 2), "why": why}


def _largest(problem, names: list[str]) -> dict:
    """The largest ladder r with every parameter of ``names`` in nominal (1 -+ r) certified."""
    nom = problem.plant.params
    lo, hi, best, tries = -1, len(LADDER), None, []
    while hi - lo > 1:
        mid = (lo + hi) // 2
        r = LADDER[mid]
        unc = {k: tuple(sorted((nom[k] * (1 - r), nom[k] * (1 + r)))) for k in names}
        res = _attempt(problem, unc)
        tries.append({"r": r, **res})
        if res["certified"]:
            lo, best = mid, r
        else:
            hi = mid
    return {"largest_r": best, "tries": tries}


def _per_plant(name: str, quick: bool) -> dict:
    from lmict.symbolic.library import plants

    problem = plants.problem(name)
    params = [k for k, v in problem.plant.params.items() if k not in GRAVITY and v != 0]
    masses = [k for k in params if k.startswith("m")] or (params if quick else [])
    row = {"alone": {}, "masses": None}
    if not quick:
        for k in params:
            row["alone"][k] = _largest(problem, [k])
            print(f"  {name} {k}: +-{row['alone'][k]['largest_r']}", flush=True)
    if masses:
        row["masses"] = {"names": masses, **_largest(problem, masses)}
        print(f"  {name} masses {masses}: +-{row['masses']['largest_r']}", flush=True)
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    ap.add_argument("--plants", nargs="*", default=list(PLANTS))
    ap.add_argument("--quick", action="store_true", help="masses together only")
    args = ap.parse_args(argv)
    from lmict.symbolic.library import plants

    out = {"machine": platform.platform(), "python": platform.python_version(), "ladder": list(LADDER),
           "issue": {}, "plants": {}}
    cp = plants.problem("cartpole")
    out["issue"]["cartpole"] = _attempt(cp, {"m_p": (0.16, 0.24), "m_c": (2.07, 2.53), "l": (0.34, 0.38),
                                             "d": (0.0, 0.01)})
    print("issue:", out["issue"], flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.plants:        # written after every plant (a long run keeps what it measured)
        t0 = time.perf_counter()
        out["plants"][name] = _per_plant(name, args.quick or name in QUICK)
        out["plants"][name]["seconds"] = round(time.perf_counter() - t0, 1)
        (args.out / "robust.json").write_text(json.dumps(out, indent=1) + "\n")
    ac = plants.problem("acrobot")
    nom = ac.plant.params
    out["issue"]["acrobot_masses_10pct"] = _attempt(ac, {k: (0.9 * nom[k], 1.1 * nom[k]) for k in ("m_1", "m_2")})
    print("issue:", out["issue"], flush=True)
    (args.out / "robust.json").write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out / 'robust.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
