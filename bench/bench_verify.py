"""Monte-Carlo certificate check benchmark: 1000 trajectories of 5 s for the certified and paper designs.

Usage: ``python bench/bench_verify.py --out DIR`` writes ``DIR/verify.json`` (reports, wall times).
"""

from __future__ import annotations

import argparse
import json
import logging
import platform
import time
from pathlib import Path

from lmict.symbolic import controller_for, plants
from lmict.symbolic.evaluate.montecarlo import monte_carlo
from lmict.symbolic.library.paper import motor_static_gain

log = logging.getLogger("bench_verify")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="output directory for verify.json")
    ap.add_argument("-n", type=int, default=1000, help="trajectories per design")
    ap.add_argument("--t-final", type=float, default=5.0)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    result = {"python": platform.python_version(), "machine": platform.machine(), "n": args.n,
              "t_final": args.t_final, "dt": args.dt, "seed": args.seed, "designs": {},
              "motor_static_gain": vars(motor_static_gain()) | {"poles": list(motor_static_gain().poles)}}
    for mode in ("certified", "paper"):
        t0 = time.perf_counter()
        ctrl = controller_for(plants.problem("cartpole", mode))
        t_build = time.perf_counter() - t0
        rep = monte_carlo(ctrl, n=args.n, t_final=args.t_final, seed=args.seed, dt=args.dt)
        log.info("%s\n", rep)
        d = rep.to_dict()
        d["build_time_s"] = t_build
        result["designs"][mode] = d
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "verify.json"
    path.write_text(json.dumps(result, indent=1))
    log.info("wrote %s", path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
