"""``lmict verify``: the Monte Carlo of the certificate's claims, on the design's law or (``--c``) on the
generated C compiled and closed in the loop, with the stabilized region and the basin estimates beside it."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..symbolic.base.output import OutputDir
from ..symbolic.design.controller import Controller
from ..symbolic.files.designfile import read_design_text
from ..symbolic.problem.definition import DesignProblem
from .commands import _json_target, _plot_dir, _write_json, controller_of


def _c_law(ctrl: Controller, tmp: Path, args: argparse.Namespace, problem: DesignProblem):
    """The C law generated exactly as ``lmict generate`` would (same design text, same sha256) into
    ``tmp/src``, compiled: a batched numpy law through ctypes."""
    from ..codegen import build_shared, load, write_tree
    from ..codegen.tree import design_text, load_saved, render_saved, saved_design_text

    if getattr(args, "design", None):
        text = saved_design_text(read_design_text(args.design)[1], ctrl)
    else:
        text = design_text(ctrl, args.plant, problem.factorization_ref)
    fact = problem.factorization if callable(problem.factorization) else None
    write_tree(render_saved(load_saved(text, ctrl.plant, factorization=fact)), tmp / "src")
    lib = load(build_shared(tmp / "src", tmp / "build"))
    print(f"Monte Carlo on the compiled C controller ({lib.name}, design sha256 {lib.sha256})")
    eq = ctrl.plant.equilibrium
    if eq:   # the simulation runs on the deviations; the C takes the state as the robot reports it
        star = np.array([*eq, *([0.0] * (ctrl.nx - len(eq)))])
        return lambda X: lib.control_batch(np.ascontiguousarray(np.asarray(X, float) + star))[0]
    return lambda X: lib.control_batch(np.ascontiguousarray(X))[0]


def cmd_verify(args: argparse.Namespace) -> int:
    """``lmict verify``: the Monte Carlo of the certificate's claims (with ``--c`` on the generated C).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``lmict verify`` (``lmict verify --help`` lists the options).

    Returns
    -------
    int
        0 when no run violates a claim, 4 otherwise.
    """
    from ..codegen.montecarlo import choose_engine, monte_carlo_compiled
    from ..symbolic.evaluate.montecarlo import monte_carlo
    from ..symbolic.evaluate.region import plot_region, region_file_name, stabilized_region

    target = _json_target(args)
    plots = _plot_dir(args)
    engine = choose_engine(args.engine)
    ctrl, problem = controller_of(args)
    if plots is not None:
        plots.check(region_file_name(ctrl, fmt=args.format))
    planes = _basin_planes(ctrl, args)
    gamma = None
    if args.sample_period is not None:
        if not ctrl.design.certificate.certified:
            print("lmict: warning: the design is not certified; the sampled loop is checked against the "
                  "invariance of its ellipsoid only", file=sys.stderr)
        else:
            from dataclasses import replace

            from ..symbolic.sampled.emulation import certify_sampled

            own = ctrl.design.sampled          # a design made for its period (issue 25) keeps its claim up to h*
            if not (hasattr(own, "verdict_lines") and own.certified and args.sample_period <= own.h_star):
                ctrl = Controller(replace(ctrl.design, sampled=certify_sampled(ctrl, args.sample_period)))
            print(ctrl.design.sampled)
            if ctrl.design.sampled.certified:
                gamma = ctrl.design.sampled.gamma
            else:
                print(f"lmict: warning: h = {args.sample_period:g} s is above the certified h*; the run checks the "
                      "ellipsoid's invariance (what a certificate would claim)", file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="lmict_c_") as tmpdir:
        law = _c_law(ctrl, Path(tmpdir), args, problem) if args.c else None
        dt = 1e-3 if args.sample_period is None else min(1e-3, args.sample_period / 2)
        from .robust import is_robust, verify_robust

        if is_robust(ctrl):      # --uncertain: the true plant at the corners of the parameter box and inside it
            rep = verify_robust(args, ctrl, engine, law, Path(tmpdir) if args.c else None)
        elif engine == "compiled":      # the generated C (--c) or the design's law compiled with the loop
            rep = monte_carlo_compiled(ctrl, n=args.n, t_final=args.t_final, seed=args.seed, dt=dt,
                                       sample_period=args.sample_period, gamma=gamma,
                                       law_c=Path(tmpdir) / "src" if args.c else None)
        else:
            rep = monte_carlo(ctrl, n=args.n, t_final=args.t_final, seed=args.seed, law=law, dt=dt,
                              sample_period=args.sample_period, gamma=gamma)
    print(rep)
    if plots is not None:
        region = stabilized_region(ctrl, grid=args.grid, extent=2.0)
        print(region)
        print(f"wrote {plot_region(region, ctrl, plots, fmt=args.format)}")
    basins = _basins(ctrl, planes, args, plots)          # issue 27: the certified slice beside the true basin
    _write_json(target, {**rep.to_dict(), **({"basins": basins} if basins else {})}, "lmict-montecarlo/1",
                args.force)
    return 0 if rep.n_violations == 0 else 4


def _basin_planes(ctrl: Controller, args: argparse.Namespace) -> list[tuple[int, int]]:
    """verify --basin NAME,NAME: the planes, checked before anything runs."""
    from ..codegen.basin import plane_of

    return [plane_of(ctrl, b) for b in getattr(args, "basin", None) or []]


def _basins(ctrl: Controller, planes: list, args: argparse.Namespace, plots: OutputDir | None) -> list[dict]:
    """verify --basin: each plane's basin estimate (:mod:`lmict.codegen.basin`) printed, drawn with --plot."""
    from ..codegen.basin import estimate_basin, plot_basin

    out = []
    for plane in planes:
        basin = estimate_basin(ctrl, plane, grid=args.grid)
        print(basin)
        if plots is not None:
            print(f"wrote {plot_basin(basin, ctrl, plots, fmt=args.format)}")
        out.append(basin.to_dict())
    return out
