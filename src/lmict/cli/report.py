"""``lmict report``: one self-contained HTML page with the model, the design, its proof, the runs and the C latency."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

from ..symbolic.base.output import OutputDir
from ..symbolic.errors import CodegenError
from .options import (
    MAX_GRID,
    MAX_T_FINAL,
    MAX_TRAJECTORIES,
    add_problem_options,
    add_scenario_options,
    checked,
    run_options,
)

REPORT_DESCRIPTION = (
    "Write DIR/report.html: one self-contained page (figures embedded, no scripts, no external resources) with "
    "the model (M, N), the split, the sector model and its rigorous bounds, the design and every check of its "
    "certificate (how it was done, its margin), the simulated run, a Monte-Carlo check, the stabilized region, "
    "the LQR comparison and, where a C compiler is present, the latency of the generated C. Without --design the "
    "design is made now and saved as DIR/design.json. An uncertified design's page says so at the top.")
#: most timed calls of the C step the report asks for (the page is meant to come quickly)
MAX_REPORT_CALLS = 10_000_000


def add_report_command(p: argparse.ArgumentParser, plant_arg: Callable[[argparse.ArgumentParser], None],
                       design_arg: Callable[[argparse.ArgumentParser], None],
                       force: Callable[[argparse.ArgumentParser], None]) -> None:
    """The options of ``lmict report``: the plant, ``--design``, the problem options, the output folder, the
    figures' format, the scenario and the sizes of the runs.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``report`` subcommand's parser, filled in place.
    plant_arg : callable
        Adds the ``PLANT`` positional argument (shared with the other subcommands).
    design_arg : callable
        Adds ``--design FILE``.
    force : callable
        Adds ``--force``.
    """
    plant_arg(p)
    design_arg(p)
    add_problem_options(p)
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder (created; lmict writes report.html, and design.json when designing now)")
    p.add_argument("--format", choices=["svg", "png"], default="svg",
                   help="how the figures are embedded: svg (vector, default) or png")
    add_scenario_options(p)
    p.add_argument("-n", "--mc", dest="mc", type=checked(int, "--mc", 0, MAX_TRAJECTORIES), default=200,
                   help="Monte-Carlo trajectories (0: skip; default 200)")
    p.add_argument("--mc-t-final", dest="mc_t_final", type=checked(float, "--mc-t-final", 0.0, MAX_T_FINAL,
                                                                   lo_open=True), default=3.0,
                   help="simulated time per Monte-Carlo trajectory [s] (default 3)")
    p.add_argument("--seed", type=checked(int, "--seed", 0, 2**32 - 1), default=0,
                   help="random seed of the Monte-Carlo sample (>= 0, default 0)")
    p.add_argument("--grid", type=checked(int, "--grid", 0, MAX_GRID), default=15,
                   help="points per axis of the stabilized-region grid over 2x the box (0: skip; default 15)")
    p.add_argument("--lqr-n", dest="lqr_n", type=checked(int, "--lqr-n", 0, MAX_TRAJECTORIES), default=100,
                   help="states of the LQR comparison's box sample (0: skip the sample; default 100)")
    p.add_argument("--basin", action="append", metavar="NAME,NAME",
                   help="the true basin on this error-state plane (other coordinates 0; a 41 x 41 grid over 2x the "
                        "box, compiled kernel, kept: converged with |tau| <= tau_max in 10 s) beside the certified "
                        "slice, and the fraction certified (repeatable)")
    p.add_argument("--calls", type=checked(int, "--calls", 1000, MAX_REPORT_CALLS), default=20_000,
                   help="timed calls of the C step in the latency table (default 20000)")
    p.add_argument("--no-bench", action="store_true", dest="no_bench",
                   help="leave out the C latency table (it says n/a)")
    force(p)


def _bench(ctrl, calls: int) -> tuple[dict | None, str]:
    from ..codegen.bench import run_bench
    from ..codegen.build import have_compiler

    if not have_compiler():
        return None, "n/a: no C compiler on this machine (cc or $CC), so the generated C was not timed"
    try:
        res = run_bench(ctrl, n_calls=calls, large_batch=4096)
    except CodegenError as err:
        return None, f"n/a: the generated C could not be built or run ({err})"
    return res, f"{calls} timed calls"


def _basins(ctrl, args: argparse.Namespace) -> dict:
    """report --basin: the basin estimates and their figures (:mod:`lmict.codegen.basin`, issue 27)."""
    if not getattr(args, "basin", None):
        return {}
    from ..codegen.basin import basin_figure, estimate_basin, plane_of
    from ..symbolic.evaluate.plotting import close, rendered

    basins, figs = [], []
    for plane in [plane_of(ctrl, b) for b in args.basin]:
        b = estimate_basin(ctrl, plane)
        built = basin_figure(b, ctrl)
        try:
            figs.append(rendered(built, args.format))
        finally:
            close(built)
        basins.append(b)
    return {"basins": tuple(basins), "basin_figures": tuple(figs)}


def cmd_report(args: argparse.Namespace) -> int:
    """``lmict report``: design (or load) the controller, run the scenario, the Monte Carlo, the LQR
    comparison and the C benchmark, and write one self-contained ``report.html`` (and ``design.json`` when
    designing now).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``lmict report`` (``lmict report --help`` lists the options).

    Returns
    -------
    int
        0.
    """
    from .. import __version__
    from ..symbolic.files.report import gather, render_html
    from ..symbolic.files.savefile import canonical_json, design_to_dict
    from .commands import _scenario, controller_of, problem_of, start_report
    from .options import parse_vector

    out = OutputDir(args.out, force=args.force, what="--out")
    out.check_all(["report.html"] + ([] if args.design else ["design.json"]))
    if args.x0_plant is not None:          # the start's form is checked before the design is made
        parse_vector(args.x0_plant, problem_of(args).plant.state_names, "--x0-plant")
    t0 = time.perf_counter()
    ctrl, problem = controller_of(args)
    t_design = time.perf_counter() - t0
    if getattr(args, "basin", None):       # the planes are checked before anything runs
        from ..codegen.basin import plane_of

        for b in args.basin:
            plane_of(ctrl, b)
    scen, captions = _scenario(args, ctrl, problem)
    if args.design:
        source = f"loaded from {args.design} and re-certified"
    else:
        out.write("design.json", canonical_json(design_to_dict(ctrl.design, args.plant, problem.factorization_ref)))
        source = f"made now in {t_design:.1f} s (saved as {out.root / 'design.json'})"
    opts = run_options(args, scen.actuator)
    import numpy as np

    start, warn = start_report(ctrl, np.asarray(scen.e0, float), scen.label)
    if warn:
        print(warn, file=sys.stderr)
    data = gather(ctrl, problem, scen, plant_ref=str(args.plant), design_source=source, start=start,
                  start_warning=warn, fmt=args.format, captions=captions, mc_n=args.mc, mc_t_final=args.mc_t_final,
                  seed=args.seed, grid=args.grid, lqr_n=args.lqr_n, sim_options=opts, version=__version__)
    if args.no_bench:
        bench, note = None, "n/a: left out (--no-bench)"
    else:
        t0 = time.perf_counter()
        bench, note = _bench(ctrl, args.calls)
        data.timings["C latency"] = time.perf_counter() - t0
    from dataclasses import replace

    data = replace(data, bench=bench, bench_note=note, **_basins(ctrl, args))
    page = render_html(data)
    path = out.write("report.html", page)
    verdict = "CERTIFIED" if ctrl.design.certificate.certified else "NOT CERTIFIED"
    n_figs = len(data.figures) + bool(data.region_figure) + len(data.basin_figures)
    print(f"wrote {path} ({len(page.encode('utf-8')) / 1024:.0f} KiB, {n_figs} "
          f"figures embedded; design {verdict})")
    return 0
