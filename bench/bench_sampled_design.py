"""Benchmark of gains designed for the sampled loop (issue 25): per library plant, h* of the continuous design by
the emulation check (lmict.symbolic.sampled.emulation) against the sampled-data design
(lmict.symbolic.sampled.synthesis), the design's wall time at 1 ms (goal <= 60 s), and a zero-order-hold Monte
Carlo of the generated C at 1 ms.

Writes ``OUT/sampled_design.json``.  At 1 ms it runs the commands of the issue's "Done when" in-process:
``lmict design NAME --sample-period 1e-3 --sampled-method design --json d.json`` (exit 0 = CERTIFIED) and
``lmict verify NAME --design d.json --sample-period 1e-3 -n N --c`` (the generated C in the compiled kernel,
torque held, RK4 between samples; exit 0 = no violation).  The new method's h* is the largest of the periods
PERIODS at which a design certifies (each a design at that period; stops at the first that does not).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import platform
import tempfile
import time
from pathlib import Path

PLANTS = ("cartpole", "furuta", "acrobot", "pendubot", "reaction_wheel", "double_cartpole", "arm3_aap", "arm3_paa")
PERIODS = (2e-3, 5e-3, 1e-2, 2e-2)
GOAL_S = 60.0


def _emulation_h_star(name: str) -> float | None:
    from lmict.symbolic.errors import LmictError
    from lmict.symbolic.library import plants
    from lmict.symbolic.pipeline import controller_for
    from lmict.symbolic.sampled.emulation import certify_sampled

    try:
        return certify_sampled(controller_for(plants.problem(name))).h_star
    except LmictError:
        return None


def _cli(argv: list[str]) -> tuple[int, str]:
    from lmict.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        rc = main(argv)
    return rc, buf.getvalue()


def _per_plant(name: str, n_mc: int, tmp: Path, scan: bool) -> dict:
    from lmict.symbolic.errors import LmictError
    from lmict.symbolic.library import plants
    from lmict.symbolic.sampled.synthesis import design_sampled

    row: dict = {"emulation_h_star_s": _emulation_h_star(name)}
    path = tmp / f"{name}.json"
    t = time.perf_counter()
    rc, _ = _cli(["design", name, "--sample-period", "1e-3", "--sampled-method", "design", "--json", str(path),
                  "--force"])
    row["design_1ms"] = {"exit": rc, "certified": rc == 0, "wall_s": time.perf_counter() - t}
    if path.exists():
        s = json.loads(path.read_text()).get("sampled", {})
        row["design_1ms"].update({"method": s.get("method"), "gains": s.get("gains"),
                                  "scale": s.get("variation", {}).get("scale"),
                                  "lmis": s.get("check", {}).get("count"), "sampled_certified": s.get("certified")})
    if rc == 0:
        mc = tmp / f"{name}_mc.json"
        t = time.perf_counter()
        rc_v, _ = _cli(["verify", name, "--design", str(path), "--sample-period", "1e-3", "-n", str(n_mc), "--c",
                        "--json", str(mc), "--force"])
        rep = json.loads(mc.read_text()) if mc.exists() else {}
        row["monte_carlo_1ms_c"] = {"exit": rc_v, "n": n_mc, "violations": rep.get("n_violations"),
                                    "wall_s": time.perf_counter() - t, "worst": rep.get("worst")}
    if rc == 0:                    # --max-sample-period of the 1 ms design: its own P and gains at longer periods
        from lmict.symbolic.files.designfile import load_design
        from lmict.symbolic.sampled.period import lk_h_star
        from lmict.symbolic.sampled.synthesis import LKCertificate

        d = load_design(path, plants.problem(name))
        t = time.perf_counter()
        if isinstance(d.sampled, LKCertificate):
            row["design_1ms"]["own_h_star_s"] = lk_h_star(d).sampled.h_star
            row["design_1ms"]["own_h_star_wall_s"] = time.perf_counter() - t
    best = 1e-3 if rc == 0 else None
    best_design = None
    if scan and rc == 0:
        for h in PERIODS:
            t = time.perf_counter()
            try:
                dh = design_sampled(plants.problem(name), h)
                ok = bool(dh.sampled.certified)
            except LmictError:
                ok = False
            row.setdefault("scan", []).append({"h_s": h, "certified": ok, "wall_s": time.perf_counter() - t})
            if not ok:
                break
            best, best_design = h, dh
    row["design_h_star_s"] = best
    if best_design is not None:              # the ZOH Monte Carlo of the C at that period, with its design
        from lmict.symbolic.files.savefile import save_design

        p = save_design(best_design, tmp / f"{name}_best.json", name)
        mc = tmp / f"{name}_best_mc.json"
        t = time.perf_counter()
        rc_v, _ = _cli(["verify", name, "--design", str(p), "--sample-period", repr(best), "-n", str(n_mc), "--c",
                        "--json", str(mc), "--force"])
        rep = json.loads(mc.read_text()) if mc.exists() else {}
        row["monte_carlo_at_design_h_star_c"] = {"h_s": best, "exit": rc_v, "n": n_mc,
                                                 "violations": rep.get("n_violations"),
                                                 "wall_s": time.perf_counter() - t, "worst": rep.get("worst")}
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--plants", nargs="*", default=list(PLANTS))
    ap.add_argument("--no-scan", action="store_true", help="only the design at 1 ms (no h* scan)")
    args = ap.parse_args(argv)
    res: dict = {"plants": {}, "machine": {"python": platform.python_version(), "platform": platform.platform()}}
    print(f"{'plant':16s} {'emulation h*':>13s} {'design h*':>10s} {'design 1 ms':>14s} {'MC 1 ms (C)':>14s}")
    with tempfile.TemporaryDirectory(prefix="lmict_bench_sd_") as tmp:
        for name in args.plants:
            row = _per_plant(name, args.n, Path(tmp), not args.no_scan)
            res["plants"][name] = row
            if args.out:                        # after every plant: a long run leaves what it measured
                args.out.mkdir(parents=True, exist_ok=True)
                (args.out / "sampled_design.json").write_text(json.dumps(res, indent=1) + "\n")
            em, dh = row["emulation_h_star_s"], row["design_h_star_s"]
            d1 = row["design_1ms"]
            mc = row.get("monte_carlo_1ms_c")
            d1_text = ("CERTIFIED" if d1["certified"] else "NOT") + f" {d1['wall_s']:.0f} s"
            print(f"{name:16s} {'-' if em is None else f'{em * 1e3:.4g} ms':>13s} "
                  f"{'-' if dh is None else f'>= {dh * 1e3:g} ms':>10s} "
                  f"{d1_text:>14s} "
                  f"{'-' if mc is None else str(mc['violations']) + '/' + str(mc['n']):>14s}", flush=True)
    rows = res["plants"].values()
    res["goals"] = {
        "every plant of the issue CERTIFIED at 1 ms": {"ok": all(
            res["plants"][n]["design_1ms"]["certified"] for n in PLANTS[:5] if n in res["plants"])},
        f"each design at 1 ms <= {GOAL_S:g} s": {"ok": all(r["design_1ms"]["wall_s"] <= GOAL_S for r in rows),
                                                 "max_s": max(r["design_1ms"]["wall_s"] for r in rows)},
        "0 violations in the ZOH Monte Carlo of the C at 1 ms and at the design h*": {
            "ok": all(r.get(k, {}).get("violations", 0) == 0 for r in rows
                      for k in ("monte_carlo_1ms_c", "monte_carlo_at_design_h_star_c"))}}
    for g, v in res["goals"].items():
        print(f"  {'ok    ' if v['ok'] else 'MISSED'} {g}")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "sampled_design.json").write_text(json.dumps(res, indent=1) + "\n")
        print(f"wrote {args.out / 'sampled_design.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
