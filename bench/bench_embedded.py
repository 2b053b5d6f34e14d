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
    out = {}
    cp = results["cartpole"]
    for t in cp:
        key = f"{t['target']}_{t['precision']}"
        g = t["generated"]["box"]
        out[f"{key}_deterministic"] = g["distinct"] == 1
        if t["reference"] is not None:
            out[f"{key}_generated_le_1.0x_reference_max"] = t["ratio_max_box"] <= 1.0
            out[f"{key}_generated_le_1.0x_reference_median"] = t["ratio_median_box"] <= 1.0
    m4 = next(t for t in cp if t["target"] == "cortex-m4f" and t["precision"] == "single")
    out["cartpole_m4f_single_le_400"] = m4["generated"]["box"]["max"] <= GOALS["cartpole_m4f_single_max"]
    for name in results:
        if name != "cartpole":
            out[f"{name}_vs_reference"] = None  # no hand-written law of that plant: n/a
    return out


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
    out = {"format": "lmict-embedded-bench/1", "plants": results, "goals": goals(results), "toolchain": {
        "compiler": res["compiler"], "qemu": res["qemu"], "cflags": res["cflags"]}, "method": res["method"]}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "embedded.json").write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    marks = {k: "n/a" if v is None else "ok" if v else "MISSED" for k, v in out["goals"].items()}
    print("goals:", ", ".join(f"{k} {v}" for k, v in marks.items()))
    print(f"wrote {args.out / 'embedded.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
