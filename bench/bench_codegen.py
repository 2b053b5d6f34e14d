"""Benchmark of the generated C controller: ``python bench/bench_codegen.py --out DIR``.

Writes DIR/codegen.json (see :func:`codegen.run_bench`) and prints a table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from lmict.codegen.bench import format_bench, run_bench
from lmict.symbolic import controller_for, plants


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("bench/results"))
    ap.add_argument("--plant", default="cartpole")
    ap.add_argument("--calls", type=int, default=1_000_000)
    args = ap.parse_args(argv)
    ctrl = controller_for(plants.problem(args.plant))
    # the hand-written reference is the paper's cart-pole law (the harness checks that it matches)
    res = run_bench(ctrl, n_calls=args.calls, json_path=args.out / "codegen.json",
                    reference=plants.SUGGESTED[args.plant] is plants.PAPER)
    print(format_bench(res))
    print(f"wrote {args.out / 'codegen.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
