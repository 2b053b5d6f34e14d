"""Embedded benchmark: ``python bench/bench_embedded.py --out DIR`` (``make embedded``).

For the cart-pole (with the hand-written reference law) and a second 4-state library plant, on QEMU's
Cortex-M4F (mps2-an386) and Cortex-M7 (mps2-an500), in single and double precision: instructions per
call (min / median / max and distinct counts over >= 1000 states in the box, and outside it), the
painted-stack high-water mark, the code size of the law and of the library code it pulls in.  Every
result is checked against the host build.  Writes DIR/embedded.json and prints the tables and goals.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lmict.codegen import embedded
from lmict.symbolic import controller_for, plants

#: goals of issue 12 (instruction counts on the targets; None where no baseline exists)
GOALS = {"m7_double_vs_reference_max": 1.0, "m4f_single_vs_reference_max": 1.0, "cartpole_m4f_single_max": 400}


def goals(results: dict) -> dict:
    """The goals of issue 12 (True / False, None where no baseline exists) and, beside them, the other
    ratios as plain figures (software double on the M4F is no goal)."""
    cp = {(t["target"], t["precision"]): t for t in results["cartpole"]}
    m7, m4 = cp[("cortex-m7", "double")], cp[("cortex-m4f", "single")]
    out = {
        "m7_double_generated_le_1.0x_reference": m7["ratio_max_box"] <= GOALS["m7_double_vs_reference_max"],
        "m4f_single_generated_le_1.0x_reference": m4["ratio_max_box"] <= GOALS["m4f_single_vs_reference_max"],
        "cartpole_m4f_single_le_400": m4["generated"]["box"]["max"] <= GOALS["cartpole_m4f_single_max"],
        "m7_one_count_in_the_box": all(t["generated"]["box"]["distinct"] == 1
                                       for rows in results.values() for t in rows if t["target"] == "cortex-m7"),
    }
    for name in results:
        if name != "cartpole":
            out[f"{name}_vs_hand_written"] = None  # no hand-written law of that plant: n/a
    return out


def ratios(results: dict) -> dict:
    """generated / hand-written (max over the box) for every target and precision: figures, not goals."""
    return {f"{t['target']}_{t['precision']}": t["ratio_max_box"] for t in results["cartpole"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("bench/results"))
    ap.add_argument("--other", default="furuta", help="the second (4-state) library plant")
    args = ap.parse_args(argv)
    miss = embedded.missing_tools()
    if miss:
        print(f"embedded benchmark skipped: missing {', '.join(miss)} (apt-get install gcc-arm-none-eabi "
              "libnewlib-arm-none-eabi qemu-system-arm)")
        return 0
    both = ("cortex-m4f", "cortex-m7")
    results = {}
    for plant in ("cartpole", args.other):
        ctrl = controller_for(plants.problem(plant))
        rows = []
        for prec in ("single", "double"):
            res = embedded.run_embedded(ctrl, both, {t: prec for t in both}, reference=plant == "cartpole")
            print(embedded.format_embedded(res))
            rows.extend(json.loads(embedded.save_text(res))["targets"])
        results[plant] = rows
    out = {"format": "lmict-embedded-bench/1", "plants": results, "goals": goals(results), "ratios": ratios(results),
           "toolchain": {
        "compiler": res["compiler"], "qemu": res["qemu"], "cflags": res["cflags"]}, "method": res["method"]}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "embedded.json").write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    marks = {k: "n/a" if v is None else "ok" if v else "MISSED" for k, v in out["goals"].items()}
    print("goals:", ", ".join(f"{k} {v}" for k, v in marks.items()))
    print("generated / hand-written (max in the box):", ", ".join(f"{k} {v:.3f}" for k, v in out["ratios"].items()))
    print(f"wrote {args.out / 'embedded.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
