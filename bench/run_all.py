"""`make bench`: every benchmark in one run on this machine; JSON files in the output folder."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCHES = [
    ("model", ["bench_model.py"]),          # derivation of M, N: lmict vs sympy LagrangesMethod
    ("design", ["bench_design.py"]),        # factorize, bound, design per library plant
    ("analysis", ["bench_analysis.py"]),    # certificate check of given gains up to p = 12 (4,096 vertices)
    ("verify", ["bench_verify.py"]),        # Monte Carlo, 1000 trajectories x 5 s
    ("mc_kernel", ["bench_mc_kernel.py"]),  # the compiled Monte-Carlo kernel vs the Python path, 1000 x 5 s (goal 3 s)
    ("sampled", ["bench_sampled.py"]),      # h* per plant, Monte Carlo at h*, h* against alpha and tau_max
    ("volume", ["bench_volume.py"]),        # --objective volume per plant: the box searched, volume, basin
    ("sampled_design", ["bench_sampled_design.py"]),  # gains designed at 1 ms: certified?, <= 60 s?, ZOH MC of the C
    ("tracking", ["bench_tracking.py"]),    # certified tracking: moves, Monte Carlo, C vs Python, C latency
    ("codegen", ["bench_codegen.py"]),      # C latency vs baselines
    ("embedded", ["bench_embedded.py"]),    # instructions per call on QEMU's Cortex-M4F / M7 (skips without the tools)
    ("robust", ["bench_robust.py"]),        # robust certificates: largest certified parameter intervals per plant
]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=HERE / "results")
    ap.add_argument("--only", nargs="*", help="subset of " + ", ".join(n for n, _ in BENCHES))
    args = ap.parse_args(argv)
    failed = []
    for name, cmd in BENCHES:
        if args.only and name not in args.only:
            continue
        print(f"\n===== bench {name}", flush=True)
        rc = subprocess.run([sys.executable, str(HERE / cmd[0]), "--out", str(args.out), *cmd[1:]], check=False)
        if rc.returncode != 0:
            failed.append(name)
    print(f"\nresults in {args.out}" + (f"; FAILED: {', '.join(failed)}" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
