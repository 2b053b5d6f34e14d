"""Benchmark of the generated C against a hand-written C law, the ctypes wrapper and CasADi.

C timing (``lmict-bench.c``, rendered from ``templates/bench.c.j2``): ``clock_gettime(CLOCK_MONOTONIC)``
around groups of 16 consecutive calls on different states drawn uniformly from the box, divided by
16; percentiles are over the groups (>= 10^6 calls).  Python-side timings are medians of repeats.
"""

from __future__ import annotations

import json
import platform
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..symbolic.design.controller import Controller
from ..symbolic.errors import CodegenError
from .build import CFLAGS, build_executable, build_shared, compiler, compiler_version, load
from .handwritten import REFERENCE_FILE, render_reference
from .sources import BENCH_FILE, ENV, CSpec, make_spec, render, template_context, write_tree
from .states import box_states

GOALS = {"c_vs_reference_max": 1.0, "p999_over_median_max": 3.0, "ctypes_single_ns_max": 1000.0,
         "ctypes_batch_ns_per_state_max": 40.0}


def bench_files(spec: CSpec, *, harness: bool = True, reference: bool = False) -> dict[str, str]:
    """The benchmark's files beside the generated folder: the hand-written baseline, then the harness.

    Parameters
    ----------
    spec : CSpec
        The generated law's spec (:func:`lmict.codegen.sources.make_spec`).
    harness : bool, optional
        Add :data:`~lmict.codegen.sources.BENCH_FILE`, the host timing harness (``templates/bench.c.j2``).
    reference : bool, optional
        Add :data:`~lmict.codegen.handwritten.REFERENCE_FILE`, the hand-written cart-pole law, and make the
        harness time it beside the generated law and check that both compute the same torques.

    Returns
    -------
    dict of str to str
        File name -> text; empty when neither is asked for.

    Raises
    ------
    CodegenError
        The harness asked for a tracking spec; or, from :func:`lmict.codegen.handwritten.render_reference`,
        ``reference`` asked for a plant that is not the cart-pole's shape.
    """
    if harness and spec.kind != "regulation":
        raise CodegenError("the host timing harness times the regulation law; time a tracking law with "
                           "lmict.codegen.tracking.run_track_bench")
    out = render_reference(spec) if reference else {}
    if harness:
        out[BENCH_FILE] = ENV.get_template("bench.c.j2").render(template_context(spec, with_reference=reference))
    return out


def _repeats_ns(fn, number: int, repeat: int = 5) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        for _ in range(number):
            fn()
        out.append((time.perf_counter_ns() - t0) / number)
    return out


def _median_ns(fn, number: int, repeat: int = 5) -> float:
    return float(np.median(_repeats_ns(fn, number, repeat)))


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _run_harness(spec: CSpec, root: Path, n_calls: int, cc: str | None, with_ref: bool) -> dict:
    """The C harness's own timings: the folder and harness written to ``root/src``, built, run once, and the
    hand-written law (when timed) checked to compute the generated law's torques."""
    src = root / "src"
    files = render(spec) | bench_files(spec, harness=True, reference=with_ref)
    write_tree(files, src)
    sources = [src / BENCH_FILE, src / f"{spec.name}.c"]
    if with_ref:
        sources.append(src / REFERENCE_FILE)
    exe = build_executable(sources, root / "bench", cc)
    proc = subprocess.run([str(exe), str(int(n_calls))], check=False, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CodegenError(f"benchmark harness failed ({proc.returncode}): {proc.stderr.strip()}")
    res = json.loads(proc.stdout)
    if with_ref and not res.get("reference_max_rel_diff", 1.0) <= 1e-9:
        raise CodegenError(f"the hand-written reference law disagrees with the generated one (max relative "
                           f"difference {res.get('reference_max_rel_diff')}): it is not this plant's law")
    return res


def _ctypes_timings(lib: Any, ctrl: Controller, x: np.ndarray, X: np.ndarray, XL: np.ndarray) -> dict:
    """The ctypes wrapper's times [ns]: one call at x, a batch X (output buffers reused, then allocated) and
    the large batch XL."""
    res: dict[str, Any] = {}
    lib.control(x)
    control = lib.control
    reps = _repeats_ns(lambda: control(x), 100_000, 7)
    res["ctypes_single_ns"] = float(np.median(reps))  # includes ~40 ns of the timing lambda
    res["ctypes_single_ns_best"] = float(min(reps))
    lib.control_batch(X)
    # same batch size as the C harness's batch (apples to apples), output buffers reused
    out = (np.empty((len(X), ctrl.nu), lib.dtype), np.empty(len(X), lib.status_dtype))
    res["ctypes_batch_ns_per_state"] = _median_ns(lambda: lib.control_batch(X, out=out), 50) / len(X)
    res["ctypes_batch_alloc_ns_per_state"] = _median_ns(lambda: lib.control_batch(X), 50) / len(X)
    res["ctypes_batch_large_ns_per_state"] = _median_ns(lambda: lib.control_batch(XL), 3) / len(XL)
    res["ctypes_batch_sizes"] = {"batch": len(X), "large": len(XL)}
    return res


def _casadi_timings(ctrl: Controller, x: np.ndarray, X: np.ndarray) -> dict:
    """CasADi's times [ns] for the same law: one call at x, and its ``map`` over the batch X per state."""
    f = ctrl.function
    xd = ca.DM(x)
    f(xd)
    res = {"casadi_call_ns": _median_ns(lambda: f(xd), 2000)}
    fm = f.map(len(X))
    XT = ca.DM(X.T)
    fm(XT)
    res["casadi_map_ns_per_state"] = _median_ns(lambda: fm(XT), 1, repeat=3) / len(X)
    return res


def _ratios(res: dict) -> dict:
    """The ratios the goals are about: tail over median, CasADi over ctypes, ctypes over C, C over the
    hand-written law (when it was timed)."""
    med = res["c_step_ns"]["median"]
    ratios = {"p999_over_median": res["c_step_ns"]["p999"] / med,
              "casadi_call_over_ctypes_single": res["casadi_call_ns"] / res["ctypes_single_ns"],
              "casadi_map_over_ctypes_batch":
                  res["casadi_map_ns_per_state"] / res["ctypes_batch_ns_per_state"],
              "ctypes_batch_over_c_batch": res["ctypes_batch_ns_per_state"] / res["c_batch_ns_per_state"]}
    if res.get("reference_c_step_ns"):
        ratios["c_over_reference"] = med / res["reference_c_step_ns"]["median"]
    return ratios


def _goals(res: dict, ratios: dict) -> dict:
    """Each goal of :data:`GOALS` met (True), missed (False) or not measured (None: no hand-written law)."""
    return {
        "c_le_1.0x_reference": (ratios["c_over_reference"] <= GOALS["c_vs_reference_max"]
                                    if "c_over_reference" in ratios else None),
        "p999_le_3x_median": ratios["p999_over_median"] <= GOALS["p999_over_median_max"],
        "ctypes_single_le_1us": res["ctypes_single_ns"] <= GOALS["ctypes_single_ns_max"],
        "ctypes_batch_le_40ns": res["ctypes_batch_ns_per_state"] <= GOALS["ctypes_batch_ns_per_state_max"],
    }


def run_bench(ctrl: Controller, n_calls: int = 1_000_000, json_path: str | Path | None = None, cc: str | None = None,
              build_dir: str | Path | None = None, python_batch: int = 4096, large_batch: int = 100_000,
              reference: bool = False) -> dict:
    """Build the harness, run it once, time the Python-side paths; returns (and optionally writes) JSON.

    ``reference=True`` times the hand-written C of the paper's cart-pole law beside the generated one
    (the harness refuses the comparison when the two laws disagree).  Without it, goals that need that
    baseline report ``None`` (n/a), not a pass.

    Parameters
    ----------
    ctrl : Controller
        The designed controller; its double-precision C is generated (:func:`make_spec`) and timed.
    n_calls : int, optional
        Calls of the C harness, 1000 .. 1e9 (timed in groups of 16 on different box states).
    json_path : str or Path, optional
        Where to write the result as JSON (folders created); None writes nothing.
    cc : str, optional
        The C compiler; None means ``$CC``, else ``cc``.
    build_dir : str or Path, optional
        Where the sources and binaries are kept; None uses a temporary folder, removed afterwards.
    python_batch : int, optional
        States per ``control_batch`` call of the ctypes and CasADi-map timings (the harness's batch size).
    large_batch : int, optional
        States of the large-batch ctypes timing.
    reference : bool, optional
        Time the hand-written cart-pole law (:mod:`lmict.codegen.handwritten`) too.

    Returns
    -------
    dict
        The harness's statistics (``c_step_ns``: min, median, p90, p99, p999, max in ns per call;
        ``c_batch_ns_per_state``; ``reference_c_step_ns`` or None), the Python-side times in ns
        (``ctypes_single_ns``, ``ctypes_batch_ns_per_state``, ``casadi_call_ns``, ...), ``ratios``, ``goals``
        (True / False, None when not measured), the method, the plant, the design hash and the machine.

    Raises
    ------
    CodegenError
        When ``n_calls`` is out of range, the build or the harness fails, or the hand-written law's torques
        differ from the generated law's by more than 1e-9 relative (it is not this plant's law).
    """
    if not (isinstance(n_calls, int) and 1000 <= n_calls <= 10**9):
        raise CodegenError(f"the benchmark needs 1000 <= calls <= 1e9, got {n_calls!r}")
    spec = make_spec(ctrl)
    with tempfile.TemporaryDirectory(prefix="lmict-bench-") as tmp:
        root = Path(build_dir) if build_dir is not None else Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        res = _run_harness(spec, root, n_calls, cc, bool(reference))
        lib = load(build_shared([root / "src" / f"{spec.name}.c"], root / "lib", cc), spec.name)
        x = box_states(ctrl, 1, seed=1)[0]
        X = box_states(ctrl, python_batch, seed=2)
        res |= _ctypes_timings(lib, ctrl, x, X, box_states(ctrl, large_batch, seed=3))
        res |= _casadi_timings(ctrl, x, X)
    res["ratios"] = _ratios(res)
    res["goals"] = _goals(res, res["ratios"])
    res["timing"] = ("C: clock_gettime(CLOCK_MONOTONIC) around groups of 16 calls / 16, percentiles over "
                     "groups after warm-up; Python: median of 5-7 repeats of perf_counter_ns loops (_best: "
                     "the fastest repeat)")
    res["plant"] = spec.plant
    res["design_sha256"] = spec.sha256
    res["machine"] = {"cpu": _cpu_model(), "compiler": compiler(cc), "compiler_version": compiler_version(cc),
                      "cflags": list(CFLAGS), "python": platform.python_version(), "numpy": np.__version__,
                      "casadi": ca.__version__, "platform": platform.platform()}
    if json_path is not None:
        p = Path(json_path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    return res


def format_bench(res: dict) -> str:
    """The benchmark result as a readable table (latencies in ns, ratios, goals, machine).

    Parameters
    ----------
    res : dict
        A result of :func:`run_bench` (or its JSON read back).

    Returns
    -------
    str
        One line per latency (``n/a`` when not measured), then the ratios, the goals (ok / MISSED / n/a)
        and the machine; no trailing newline.
    """
    rows = []
    for key in ("c_step_ns", "reference_c_step_ns"):
        s = res.get(key)
        if s:
            rows.append(f"{key:28s} min {s['min']:8.1f}  median {s['median']:8.1f}  p90 {s['p90']:8.1f}  "
                        f"p99 {s['p99']:8.1f}  p99.9 {s['p999']:8.1f}  max {s['max']:10.1f}")
    for key in ("c_batch_ns_per_state", "ctypes_single_ns", "ctypes_batch_ns_per_state",
                "ctypes_batch_alloc_ns_per_state", "ctypes_batch_large_ns_per_state", "casadi_call_ns",
                "casadi_map_ns_per_state"):
        v = res.get(key)
        rows.append(f"{key:28s} {'n/a' if v is None else f'{v:10.1f} ns'}")
    rows.append("ratios: " + ", ".join(f"{k} {v:.3g}" for k, v in res["ratios"].items()))
    rows.append("goals:  " + ", ".join(f"{k} {'n/a' if v is None else 'ok' if v else 'MISSED'}"
                                        for k, v in res["goals"].items()))
    m = res["machine"]
    rows.append(f"machine: {m['cpu']}; {m['compiler_version']}; {' '.join(m['cflags'])}")
    return "\n".join(rows)
