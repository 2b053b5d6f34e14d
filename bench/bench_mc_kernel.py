"""The compiled Monte-Carlo kernel against the Python path: 1,000 runs of 5 s at dt = 1 ms (issue 27).

Per plant (cart-pole, acrobot; their certified designs): the kernel's build (CasADi C + driver, compiled) and
its run separately, on every thread and on one, against :func:`lmict.symbolic.evaluate.montecarlo.monte_carlo` as it is
(the vectorized CasADi step, one call per time step) on the same starts, the two reports compared; and
``lmict verify cartpole -n 1000`` end to end (interpreter, imports, design, compile, run) in a fresh process.

Goals: the Monte Carlo (build + run) in at most 3 s, and the command in at most 3 s, reported ok / MISSED.

Usage: ``python bench/bench_mc_kernel.py --out DIR`` writes ``DIR/mc_kernel.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

GOAL_S = 3.0
PLANTS = ("cartpole", "acrobot")
REPEATS = 3


def _same(a, b) -> bool:
    """Counts equal, worst values and violations equal to 1e-9 relative."""
    def close(u, v):
        return (math.isnan(u) and math.isnan(v)) or u == v or abs(u - v) <= 1e-9 * max(abs(u), abs(v))

    return (a.counts == b.counts and all(close(a.worst[k], b.worst[k]) for k in a.worst)
            and [(v.index, v.kinds) for v in a.violations] == [(v.index, v.kinds) for v in b.violations])


def bench_plant(name: str, n: int, t_final: float, python: bool) -> dict:
    from lmict.codegen.montecarlo import MCKernel, monte_carlo_compiled
    from lmict.symbolic import controller_for, plants
    from lmict.symbolic.evaluate.montecarlo import monte_carlo

    ctrl = controller_for(plants.problem(name))
    builds, kernel = [], None
    for _ in range(REPEATS):
        kernel = MCKernel(ctrl)
        builds.append(kernel.build_time)
    runs = {}
    for label, threads in (("all threads", None), ("one thread", 1)):
        walls = []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            rep = monte_carlo_compiled(ctrl, n=n, t_final=t_final, kernel=kernel, threads=threads)
            walls.append(time.perf_counter() - t0)
        runs[label] = {"threads": kernel.threads(threads), "wall_s": walls, "median_s": statistics.median(walls)}
    n_steps = round(t_final / kernel.dt)
    best = runs["all threads"]["median_s"]
    res = {"n": n, "t_final": t_final, "dt": kernel.dt, "steps": n_steps, "build_s": builds,
           "build_median_s": statistics.median(builds), "run": runs,
           "per_step_ms_all_runs": 1e3 * best / n_steps,
           "per_run_step_ns_one_thread": 1e9 * runs["one thread"]["median_s"] / (n_steps * n),
           "build_plus_run_s": statistics.median(builds) + best, "violations": rep.n_violations,
           "engine": rep.engine}
    if python:
        ref = monte_carlo(ctrl, n=n, t_final=t_final)
        res["python_s"] = ref.wall_time
        res["speedup_run"] = ref.wall_time / best
        res["same_report"] = _same(rep, ref)
    return res


def bench_cli(n: int) -> dict:
    """``lmict verify cartpole -n N`` in a fresh process, wall time (median of REPEATS)."""
    exe = Path(sys.executable).with_name("lmict")
    cmd = [str(exe) if exe.exists() else sys.executable, *([] if exe.exists() else ["-m", "lmict"]),
           "verify", "cartpole", "-n", str(n)]
    walls, first = [], ""
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env={**os.environ})
        walls.append(time.perf_counter() - t0)
        first = first or proc.stdout
        if proc.returncode != 0:
            return {"command": " ".join(cmd[-4:]), "rc": proc.returncode, "stderr": proc.stderr[-2000:]}
    line = next((ln for ln in first.splitlines() if ln.startswith("Monte Carlo")), "")
    return {"command": "lmict " + " ".join(cmd[-4:]), "wall_s": walls, "median_s": statistics.median(walls),
            "report_line": line}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="output directory for mc_kernel.json")
    ap.add_argument("-n", type=int, default=1000, help="runs per plant")
    ap.add_argument("--t-final", type=float, default=5.0)
    ap.add_argument("--no-python", action="store_true", help="skip the Python path (about 25 s per plant here)")
    args = ap.parse_args(argv)
    from lmict.codegen.build import compiler_version, have_compiler

    if not have_compiler():
        print("no C compiler: the kernel cannot be built; nothing measured")
        return 0
    res = {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count(),
           "cc": compiler_version(), "load_average": os.getloadavg(), "goal_s": GOAL_S, "plants": {}}
    for name in PLANTS:
        r = bench_plant(name, args.n, args.t_final, not args.no_python)
        res["plants"][name] = r
        run = r["run"]
        print(f"{name}: build {r['build_median_s']:.2f} s, run {run['all threads']['median_s']:.2f} s on "
              f"{run['all threads']['threads']} threads ({run['one thread']['median_s']:.2f} s on one; "
              f"{r['per_step_ms_all_runs']:.3f} ms per step of all {r['n']} runs, "
              f"{r['per_run_step_ns_one_thread']:.0f} ns per run-step on one thread)"
              + (f"; Python path {r['python_s']:.1f} s ({r['speedup_run']:.0f}x), same report: {r['same_report']}"
                 if "python_s" in r else ""))
    res["cli"] = bench_cli(args.n)
    print(f"{res['cli'].get('command')}: {res['cli'].get('median_s', float('nan')):.2f} s wall "
          f"({res['cli'].get('report_line', res['cli'].get('stderr', ''))})")
    goals = {}
    for name, r in res["plants"].items():
        goals[f"{name}: {r['n']} runs x {r['t_final']:g} s, build + run <= {GOAL_S:g} s"] = {
            "ok": r["build_plus_run_s"] <= GOAL_S and r.get("same_report", True),
            "value_s": r["build_plus_run_s"]}
    if "median_s" in res["cli"]:
        goals[f"{res['cli']['command']} (imports, design, build, run) <= {GOAL_S:g} s"] = {
            "ok": res["cli"]["median_s"] <= GOAL_S, "value_s": res["cli"]["median_s"]}
    res["goals"] = goals
    for g, v in goals.items():
        print(f"  {'ok    ' if v['ok'] else 'MISSED'} {g} ({v['value_s']:.2f} s)")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "mc_kernel.json"
    path.write_text(json.dumps(res, indent=1))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
