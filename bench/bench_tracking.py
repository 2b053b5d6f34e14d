"""Benchmark of certified tracking (issue 15): per plant, the tracking design (p, mu, time), a planned move,
the Monte-Carlo check on the true plant over errors in the ellipsoid and references of the class, and for
the cart-pole the generated C against the Python law and its latency against the same law written by hand
and the stabilizing controller's.

Plants: the cart-pole (its cart 0.3 m in 2 s and back) and the pendubot (a swing of the actuated shoulder
along its equilibria) with 1,000 runs; set-point changes along the family of equilibria of the Furuta
pendulum (arm angle), the reaction wheel (wheel angle), the double cart-pole (cart), the 3-link arm
with a free wrist (links 1 and 2 anywhere with link 3 upright), the 3-link arm with a free shoulder and
the acrobot (the centre of mass above their free shoulder) with 200 runs: the library's suggestions.
Each plant runs in its own process (time limit 1800 s).  Writes
``OUT/tracking.json`` (rows of plants not run this time are kept).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

#: plant -> (ranges, moves, Monte-Carlo runs[, error box]); the cart-pole's and the pendubot's are the library's
CASES: dict[str, tuple] = {
    "cartpole": (None, None, 1000),
    "pendubot": (None, None, 1000),
    "furuta": (None, None, 200),
    "reaction_wheel": (None, None, 200),
    "double_cartpole": (None, None, 200),
    "arm3_aap": (None, None, 200),
    "arm3_paa": (None, None, 200),
    "acrobot": (None, None, 200),
}


#: calls of each law in the batch timing (interleaved), the best one counts
ROUNDS = 300


def _latency(ctrl, tctrl, tmp: Path) -> dict:
    """Batch of 4,096 states through ctypes, best of :data:`ROUNDS` calls of each law, the laws interleaved
    round by round, in one harness: the generated tracking law, the same
    law written by hand (lmict-track-reference.c, libm sin/cos, the same status contract; checked to agree
    first), and the stabilizing law."""
    import ctypes

    import numpy as np

    from lmict import codegen
    from lmict.codegen import render
    from lmict.codegen.build import build_shared, load
    from lmict.codegen.sources import write_tree
    from lmict.codegen.tracking import TRACK_REFERENCE_FILE, make_track_spec
    from lmict.symbolic.tracking.simulation import ellipsoid_starts

    write_tree(codegen.render(codegen.make_spec(ctrl)), tmp / "stab")
    stab = load(build_shared(tmp / "stab", tmp / "stab" / "build"))
    name = f"{tctrl.plant.name}_track"
    write_tree(render(make_track_spec(tctrl), reference=True), tmp / "trk")
    lib = ctypes.CDLL(str(build_shared([tmp / "trk" / f"{name}.c", tmp / "trk" / TRACK_REFERENCE_FILE],
                                       tmp / "trk" / "build")))
    dp = ctypes.POINTER(ctypes.c_double)
    fn, ref_fn = getattr(lib, f"{name}_batch"), getattr(lib, f"{name}_reference_batch")
    ct_fn = getattr(lib, f"{name}_reference_ct_batch")
    fn.argtypes = ref_fn.argtypes = ct_fn.argtypes = [ctypes.c_long, dp, dp, dp, dp, ctypes.c_void_p]
    rng = np.random.default_rng(0)
    n = 4096
    inv = tctrl.inversion
    lo = np.array([r[0] if np.isfinite(r[0]) else 0.0 for r in tctrl.ranges])
    hi = np.array([r[1] if np.isfinite(r[1]) else 0.0 for r in tctrl.ranges])
    rho = rng.uniform(lo, hi, (n, lo.size))                    # references of the class, errors in the ellipsoid
    E = ellipsoid_starts(tctrl.design.P, n, rng)
    XD = np.ascontiguousarray(rho[:, :tctrl.nx])
    X = np.ascontiguousarray(XD - E @ inv.Pi)
    DDQ = np.zeros((n, inv.n))
    DDQ[:, list(inv.cols_c)] = rho[:, tctrl.nx:]
    tau, tau_ref = np.zeros((n, inv.m)), np.zeros((n, inv.m))
    st = np.zeros(n, dtype=np.int32)

    def args(t):
        return n, X.ctypes.data_as(dp), XD.ctypes.data_as(dp), DDQ.ctypes.data_as(dp), t.ctypes.data_as(dp)

    fn(*args(tau), None)
    want = tctrl.evaluate(X, rho)
    agree = 0.0
    for f in (ref_fn, ct_fn):
        f(*args(tau_ref), st.ctypes.data_as(ctypes.c_void_p))
        gap = float(np.max(np.abs(tau_ref - tau) / np.maximum(1.0, np.abs(tau))))
        if not (gap <= 1e-9 and np.array_equal(st, want["status"].astype(np.int32))):
            raise RuntimeError(f"the hand-written tracking law disagrees with the generated one ({gap:.2e})")
        agree = max(agree, gap)

    laws = {"track": lambda: fn(*args(tau), None), "ref": lambda: ref_fn(*args(tau_ref), None),
            "ct": lambda: ct_fn(*args(tau_ref), None), "stab": lambda: stab.control_batch(X)}
    best = {k: math.inf for k in laws}
    for _ in range(ROUNDS):              # the laws interleaved, so that each sees the same machine moments
        for k, f in laws.items():
            t0 = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t0)
    t_track, t_ref, t_ct, t_stab = (best[k] / n * 1e9 for k in ("track", "ref", "ct", "stab"))
    single = _wrapper_single_call(tmp / "trk", name, X, XD, DDQ)
    single_y = single["track_y"]
    single = single["track"]
    return {"tracking_batch_ns_per_state": t_track, "hand_written_batch_ns_per_state": t_ref,
            "wrapper_single_call_ns": single, "wrapper_single_call_y_ns": single_y,
            "hand_written_both_branches_batch_ns_per_state": t_ct,
            "stabilizing_batch_ns_per_state": t_stab, "ratio": t_track / t_stab,
            "over_hand_written": t_track / t_ref, "over_hand_written_both_branches": t_track / t_ct,
            "hand_written_max_rel_diff": agree, "states": n}


def _wrapper_single_call(folder: Path, name: str, X, XD, DDQ) -> dict:
    """Median ns of one call of the generated wrapper's ``track(x, xd, ddqd)`` and ``track_y(y)`` (inputs
    checked, one C call): the stabilizing law's ``ctypes_single_ns`` method (:mod:`lmict.codegen.bench`:
    one state, 7 repeats of 100,000 calls, the median; the timing lambda included)."""
    import importlib.util
    import statistics

    import numpy as np

    from lmict.codegen.bench import _repeats_ns

    spec = importlib.util.spec_from_file_location(f"{name}_bench_wrapper", folder / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    law = mod.TrackingController(build_dir=folder / "wrapper")
    x, xd, ddq = X[1].copy(), XD[1].copy(), DDQ[1].copy()
    y = np.concatenate([x, xd, ddq])
    track, track_y = law.track, law.track_y
    if not (track(x, xd, ddq)[1] == track_y(y)[1]):
        raise RuntimeError("track and track_y disagree")
    return {"track": float(statistics.median(_repeats_ns(lambda: track(x, xd, ddq), 100_000, 7))),
            "track_y": float(statistics.median(_repeats_ns(lambda: track_y(y), 100_000, 7)))}


def _one(name: str) -> dict:
    """One plant's row: :func:`lmict.codegen.trackrun.run_tracking` (what ``lmict track NAME`` does, with 8
    random references and seed 1) with its timings, and for the cart-pole its C against the Python law, its
    latencies and its instruction counts."""
    import tempfile

    import numpy as np

    from lmict.codegen import render
    from lmict.codegen.tracking import make_track_spec  # noqa: F401 (import cost outside timing)
    from lmict.codegen.trackrun import run_tracking
    from lmict.symbolic.library import plants
    from lmict.symbolic.library.tracking import SUGGESTED_TRACKING
    from lmict.symbolic.pipeline import controller_for

    ranges, moves, n, *box = CASES[name]
    sugg = SUGGESTED_TRACKING.get(name)
    ranges = ranges if ranges is not None else dict(sugg.ranges)
    if moves is None:
        moves = list(sugg.moves)
    problem = plants.problem(name)
    if box:
        problem = problem.replace(box={**problem.box, **box[0]})
    elif sugg:
        problem = sugg.with_box(problem)
    res = run_tracking(problem, ranges, moves=moves, n=n, n_refs=8, seed=1, hold=1.0, plan_tau=0.5)
    tp, d = res.problem, res.design
    row: dict = {"plant": name, "ranges": {k: list(v) for k, v in tp.ranges.items()},
                 "moves": [[g, s] for g, s in moves]}
    row.update(design_s=res.design_s, p=d.polytope.sector.p, vertices=d.polytope.r,
               certified=d.certificate.certified, mu=list(d.mu or ()), n_lmis=d.n_lmis)
    if not res.certified:
        row["notes"] = list(d.certificate.notes)
        return row
    ctrl, inv, refs = res.controller, tp.inversion, res.references
    ref, chk, claim = refs[0], res.check, res.claim
    dt = ref.dt
    row["reference_step_s"] = dt
    row["plan_s"] = res.timings["plan_s"]
    if res.skipped:
        row["skipped_references"] = list(res.skipped)
    k1 = int(round(moves[0][1] / dt))                       # the first move's end: at its goal, at rest?
    goal1 = np.zeros(2 * inv.n)
    for c, v in moves[0][0].items():
        goal1[inv.plant.names.index(c)] = v
    row["reference"] = {"feasibility": chk.feasibility, "consistency": chk.consistency, "ranges": chk.ranges,
                        "between_samples": chk.enclosure.to_dict(), "claim": claim.to_dict(),
                        "duration_s": float(ref.t[-1]), "first_goal_error": float(np.abs(
                            np.concatenate([ref.q[k1], ref.dq[k1]]) - goal1).max())}
    row["references_proved"] = {"n": len(refs), "max_W_over_alpha": float(res.ratios.max()),
                                "wall_s": res.timings["check_s"]}
    row["monte_carlo"] = {"n": n, "references": len(refs), "t_final_s": float(ref.t[-1]),
                          "violations": res.n_violations, "wall_s": res.mc_s, **res.run.worst}
    if name == "cartpole":
        from lmict.codegen.build import build_shared

        with tempfile.TemporaryDirectory() as tmp:
            tmpd = Path(tmp)
            from lmict.codegen.sources import write_tree

            write_tree(render(make_track_spec(ctrl)), tmpd / "c")
            build_shared([tmpd / "c" / "cartpole_track.c"], tmpd / "c" / "build")
            row["c"] = _c_agreement(ctrl, tmpd / "c" / "build" / "libcartpole_track.so")
            row["latency"] = _latency(controller_for(problem), ctrl, tmpd)
            from lmict.codegen.tracking import run_track_bench

            row["c_step"] = run_track_bench(ctrl)
        row["embedded"] = _embedded(controller_for(problem), ctrl)
    return row


def _embedded(ctrl, tctrl) -> dict | None:
    """Instructions per call on QEMU's Cortex-M7 (double FPU, the double law) and M4F (single FPU, the single
    law): the tracking law against the same law written by hand in the same precision and against the
    stabilizing one, in the same harness (None without the ARM tools)."""
    from lmict.codegen import embedded
    from lmict.codegen.tracking import run_track_embedded

    if embedded.missing_tools():
        return None
    trk = run_track_embedded(tctrl, targets=("cortex-m7", "cortex-m4f"), n=1000)
    stab = embedded.run_embedded(ctrl, ("cortex-m7", "cortex-m4f"), n_box=1000)
    m7 = next(t for t in trk["targets"] if t["target"] == "cortex-m7")
    m4 = next(t for t in trk["targets"] if t["target"] == "cortex-m4f")
    s7 = next(t for t in stab["targets"] if t["target"] == "cortex-m7")["generated"]["box"]
    s4 = next(t for t in stab["targets"] if t["target"] == "cortex-m4f")["generated"]["box"]
    return {"tracking": trk["targets"], "stabilizing_m7_box": s7, "ratio_m7_max": m7["box"]["max"] / s7["max"],
            "stabilizing_m4f_single_box": s4, "ratio_m4f_max": m4["box"]["max"] / s4["max"]}


def _c_agreement(ctrl, so: Path) -> dict:
    import ctypes

    import numpy as np

    from lmict.symbolic.tracking.simulation import ellipsoid_starts

    lib = ctypes.CDLL(str(so))
    fn = lib.cartpole_track_batch
    dp = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [ctypes.c_long, dp, dp, dp, dp, ctypes.c_void_p]
    rng = np.random.default_rng(2)
    n = 20_000
    box = ctrl.design.polytope.sector.box
    lo, hi = box.lo[4:], box.hi[4:]
    rho = rng.uniform(np.where(np.isfinite(lo), lo, -1), np.where(np.isfinite(hi), hi, 1), (n, lo.size))
    E = ellipsoid_starts(ctrl.design.P, n, rng)
    X = np.ascontiguousarray(rho[:, :4] - E @ ctrl.inversion.Pi)
    XD = np.ascontiguousarray(rho[:, :4])
    DDQ = np.ascontiguousarray(np.stack([rho[:, 4], np.zeros(n)], axis=1))
    tau = np.zeros((n, 1))
    fn(n, X.ctypes.data_as(dp), XD.ctypes.data_as(dp), DDQ.ctypes.data_as(dp), tau.ctypes.data_as(dp), None)
    ref = ctrl.evaluate(X, rho)["tau"]
    return {"max_rel_vs_python": float((np.abs(tau - ref) / np.maximum(1, np.abs(ref))).max()), "states": n}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--plants", nargs="*", default=list(CASES), help="subset of " + ", ".join(CASES))
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(_one(args.one), default=float))
        return 0
    rows = []
    for name in args.plants:
        t0 = time.perf_counter()
        try:
            run = subprocess.run([sys.executable, __file__, "--one", name], capture_output=True, text=True,
                                 check=False, timeout=1800)
            ok = run.returncode == 0
            row = json.loads(run.stdout.strip().splitlines()[-1]) if ok else {
                "plant": name, "error": (run.stderr.strip().splitlines() or ["?"])[-1][:300]}
        except subprocess.TimeoutExpired:
            row = {"plant": name, "error": "timed out after 1800 s"}
        row["process_s"] = time.perf_counter() - t0
        rows.append(row)
        mc = row.get("monte_carlo", {})
        print(f"{name}: " + (f"ERROR {row['error']}" if "error" in row else
                             f"p = {row['p']}, certified {row['certified']}, mu {row['mu']}, design "
                             f"{row['design_s']:.1f} s, MC {mc.get('n')} runs: {mc.get('violations')} violations"),
              flush=True)
    old = args.out / "tracking.json"
    if old.exists():                                # keep the rows of the plants not run this time
        done = {r["plant"] for r in rows}
        rows = [r for r in json.loads(old.read_text()).get("rows", []) if r.get("plant") not in done] + rows
        rows.sort(key=lambda r: list(CASES).index(r["plant"]) if r.get("plant") in CASES else len(CASES))
    cp = next((r for r in rows if r["plant"] == "cartpole" and "monte_carlo" in r), None)
    goals = {
        "cart-pole: 0.3 m in 2 s and back, certified, 1,000 runs with 0 violations":
            "n/a" if cp is None else ("ok" if cp["monte_carlo"]["violations"] == 0 and cp["monte_carlo"]["n"] >= 1000
                                      and cp["reference"].get("first_goal_error", 1.0) <= 1e-6 else "MISSED"),
        "cart-pole: C tracking law = Python to 1e-12":
            "n/a" if cp is None or "c" not in cp else ("ok" if cp["c"]["max_rel_vs_python"] <= 1e-12 else "MISSED"),
        "cart-pole: C tracking law on the Cortex-M7 runs one instruction count in the certified set":
            "n/a" if cp is None or not cp.get("embedded") else (
                "ok" if next(t for t in cp["embedded"]["tracking"] if t["target"] == "cortex-m7")["box"]["distinct"]
                == 1 else "MISSED"),
        "cart-pole: C tracking law on the Cortex-M7 no more instructions than the hand-written law (worst case)":
            "n/a" if cp is None or not cp.get("embedded") or "hand_written" not in cp["embedded"]["tracking"][0] else (
                "ok" if next(t for t in cp["embedded"]["tracking"] if t["target"] == "cortex-m7")[
                    "over_hand_written_max"] <= 1.0 else "MISSED"),
        "cart-pole: C tracking law on the Cortex-M4F (single precision) no more instructions than the hand-written "
        "single-precision law (worst case)":
            "n/a" if cp is None or not cp.get("embedded") else (
                "ok" if next(t for t in cp["embedded"]["tracking"] if t["target"] == "cortex-m4f").get(
                    "over_hand_written_max", 2.0) <= 1.0 else "MISSED"),
        "cart-pole: C tracking batch <= 40 ns/state (the stabilizing law's goal, same ctypes harness)":
            "n/a" if cp is None or "latency" not in cp else (
                "ok" if cp["latency"]["tracking_batch_ns_per_state"] <= 40.0 else "MISSED"),
        "cart-pole: ctypes single call of the tracking law, track(x, xd, ddqd) (generated wrapper) <= 1 us":
            "n/a" if cp is None or "wrapper_single_call_ns" not in cp.get("latency", {}) else (
                "ok" if cp["latency"]["wrapper_single_call_ns"] <= 1000.0 else "MISSED"),
        "cart-pole: ctypes single call of the tracking law, track_y(y) with y = [x; xd; ddqd] <= 1 us":
            "n/a" if cp is None or "wrapper_single_call_y_ns" not in cp.get("latency", {}) else (
                "ok" if cp["latency"]["wrapper_single_call_y_ns"] <= 1000.0 else "MISSED"),
        "cart-pole: generated C tracking step no slower than the same law written by hand with selects (median, "
        "one C harness; the generated law's constant-time contract, issue 12's fair baseline)":
            "n/a" if cp is None or "c_step" not in cp else (
                "ok" if cp["c_step"]["ratios"]["over_hand_written_both_branches"] <= 1.0 else "MISSED"),
        "cart-pole: generated C tracking step no slower than the same law written by hand with a branch (median, "
        "one C harness)":
            "n/a" if cp is None or "c_step" not in cp else (
                "ok" if cp["c_step"]["ratios"]["over_hand_written"] <= 1.0 else "MISSED"),
        "cart-pole: C tracking step p99.9 <= 3x its median (the stabilizing law's goal)":
            "n/a" if cp is None or "c_step" not in cp else (
                "ok" if cp["c_step"]["ratios"]["p999_over_median"] <= 3.0 else "MISSED"),
    }
    out = {"machine": platform.platform(), "python": platform.python_version(), "rows": rows, "goals": goals}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "tracking.json").write_text(json.dumps(out, indent=2, default=float) + "\n")
    for k, v in goals.items():
        print(f"goal: {k}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
