"""``lmict demo``: the paper's cart-pole end to end."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..symbolic.base.output import OutputDir
from ..symbolic.design.controller import Controller
from ..symbolic.files.savefile import canonical_json, design_to_dict, jsonable
from ..symbolic.library import plants
from ..symbolic.library.paper import PAPER
from ..symbolic.pipeline import controller_for
from ..symbolic.sector.inversion import partial_inversion

if TYPE_CHECKING:                       # annotations; the simulation module loads when the demo runs
    from ..symbolic.evaluate.simulation import Scenario, Trajectory


def _section(title: str) -> None:
    print("\n" + "=" * 100 + f"\n{title}\n" + "=" * 100)


def cmd_demo(args: argparse.Namespace) -> int:
    """Model, sector model, the paper's problem vs the certified one, simulation and figures, Monte-Carlo
    check, LQR baseline, C code generated, compiled and closed in the loop, latency.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``lmict demo``: ``out`` (the folder, everything is written there),
        ``mc`` (Monte-Carlo runs per design), ``calls`` (timed C calls), ``grid``, ``lqr_n``, ``format`` and
        ``force``.

    Returns
    -------
    int
        0 (a failed step raises its named error, which :func:`lmict.cli.main` turns into exit code 2).
    """
    from ..symbolic.evaluate.baseline import compare, format_comparison
    from ..symbolic.evaluate.figures import figure_names, paper_figures
    from ..symbolic.evaluate.region import region_file_name
    from ..symbolic.evaluate.simulation import run_scenario
    from ..symbolic.sampled.emulation import certify_sampled

    out = OutputDir(args.out, force=args.force, what="--out")
    figs_dir = OutputDir(out.root / "figures", force=args.force)
    paper_dir = OutputDir(out.root / "figures_paper_mode", force=args.force)
    c_dir = OutputDir(out.root / "c", force=args.force)
    out.check_all(["design_paper.json", "design_certified.json", "trajectory_certified.json", "bench.json"])
    certified_problem = plants.problem("cartpole", "certified")
    paper_problem = plants.problem("cartpole", "paper")
    plant = certified_problem.plant

    _section("1. Model (1) and partial inversion (8)-(10)")
    print(plant)
    print(partial_inversion(plant, certified_problem.split))

    _section("2. The paper's own problem (paper mode: Table 2 nonlinearities, mu = 21.6009, no ellipsoid-in-box)")
    paper = controller_for(paper_problem)
    print(paper.polytope)
    print(paper.design)
    print()
    print(PAPER.check_printed_design(paper.polytope, paper.design.spec))
    out.write("design_paper.json", canonical_json(design_to_dict(paper.design, "cartpole")))

    _section("3. Certified design (automatic factorization, mu derived from tau_max, ellipsoid held in the box)")
    ctrl = controller_for(certified_problem)
    print(ctrl.polytope)
    # the sampled loop the C runs: the largest certified period h* and the claim at 1 kHz
    ctrl = Controller(replace(ctrl.design, sampled=certify_sampled(ctrl, 1e-3)))
    print(ctrl.design)
    out.write("design_certified.json", canonical_json(design_to_dict(ctrl.design, "cartpole")))
    scen = PAPER.scenario()
    figs_dir.check_all([*figure_names(ctrl, args.format, voltage=scen.actuator != "ideal",
                                      captions=PAPER.figure_captions), region_file_name(ctrl, fmt=args.format)])
    paper_dir.check_all(figure_names(paper, args.format, voltage=scen.actuator != "ideal",
                                     captions=PAPER.figure_captions))

    _section("4. Simulation of the true plant, the paper's scenario (Figs 2-6)")
    traj = run_scenario(ctrl, scen)
    print(traj)
    figs = paper_figures(traj, ctrl, figs_dir, fmt=args.format, captions=PAPER.figure_captions)
    out.write("trajectory_certified.json", json.dumps({"format": "lmict-trajectory/1",
                                                       **jsonable(traj.to_dict())}) + "\n")
    paper_figs = paper_figures(run_scenario(paper, scen), paper, paper_dir, fmt=args.format,
                               captions=PAPER.figure_captions)
    print(f"wrote {len(figs)} figures of the certified design to {figs_dir.root} and {len(paper_figs)} of the "
          f"paper-mode design to {paper_dir.root}")

    _section("5. Monte-Carlo check of the certificate")
    figs.append(_monte_carlo_checks(ctrl, paper, args, figs_dir))

    _section("6. Baseline: LQR on the linearization")
    print(format_comparison(compare(ctrl, scen, n_region=args.lqr_n, pdc=traj)))

    _c_code_and_latency(ctrl, scen, traj, out, c_dir, args.calls)
    print(f"\nEverything is in {out.root.resolve()}: {len(figs)} {args.format.upper()} figures of the certified "
          f"design in {figs_dir.root.resolve()}, {len(paper_figs)} of the paper-mode design in "
          f"{paper_dir.root.resolve()}")
    return 0


def _monte_carlo_checks(ctrl: Controller, paper: Controller, args: argparse.Namespace, figs_dir: OutputDir) -> Path:
    """Section 5: the Monte Carlo of both designs and of the certified one sampled at 1 kHz, and the
    stabilized region's figure (its path)."""
    from ..codegen.montecarlo import monte_carlo  # the compiled kernel where a C compiler exists (the same report)
    from ..symbolic.evaluate.region import plot_region, stabilized_region

    for name, c in (("certified", ctrl), ("paper mode", paper)):
        rep = monte_carlo(c, n=args.mc, t_final=5.0, seed=0)
        print(f"--- {name} design")
        print(rep)
    s = ctrl.design.sampled
    rep = monte_carlo(ctrl, n=args.mc, t_final=5.0, seed=0, dt=5e-4, sample_period=s.h, gamma=s.gamma)
    print(f"--- certified design, sampled at 1 kHz (torque held; certified: {s.certified})")
    print(rep)
    region = stabilized_region(ctrl, grid=args.grid, plane=(0, 1), extent=2.0)
    print(region)
    path = plot_region(region, ctrl, figs_dir, fmt=args.format)
    print(f"wrote {path} (initial states that converge, beside the certified ellipsoid)")
    return path


def _c_code_and_latency(ctrl: Controller, scen: Scenario, traj: Trajectory, out: OutputDir, c_dir: OutputDir,
                        calls: int) -> None:
    """Sections 7 and 8: the C generated, compiled and closed in the loop (its distance from the Python run),
    then its latency beside the hand-written law (``bench.json``)."""
    from ..codegen import build_shared, generate, load
    from ..codegen.bench import format_bench, run_bench
    from ..symbolic.evaluate.simulation import run_scenario

    _section("7. C code: generate, compile, close the loop with it")
    for p in generate(ctrl, c_dir):
        print(f"wrote {p}")
    lib = load(build_shared(c_dir.root, out.root / "build"))
    traj_c = run_scenario(ctrl, scen, law=lambda x: lib.control(np.asarray(x, float))[0])
    dx = float(np.abs(traj_c.x - traj.x).max())
    print(f"C controller in the loop vs Python reference, paper scenario: max |x_C - x_py| = {dx:.3e}")

    _section("8. Latency")
    res = run_bench(ctrl, n_calls=calls, reference=True)
    print(format_bench(res))
    out.write("bench.json", json.dumps({"format": "lmict-bench/1", **res}, indent=1, sort_keys=True) + "\n")
    print(f"(all numbers in {out.root / 'bench.json'})")
