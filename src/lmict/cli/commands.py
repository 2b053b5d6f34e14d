"""The subcommands of ``lmict``: each validates its outputs first, then does the work."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..symbolic.base.output import OutputDir, check_output_file, write_file
from ..symbolic.design.controller import Controller
from ..symbolic.errors import CommandLineError, UncertifiedDesignError
from ..symbolic.files.designfile import load_controller, read_design_text
from ..symbolic.files.savefile import canonical_json, design_to_dict, jsonable, sector_to_dict
from ..symbolic.pipeline import controller_for, load_factorization, polytope_of, resolve
from ..symbolic.problem.definition import DesignProblem
from ..symbolic.sector.inversion import partial_inversion
from .options import apply_problem_options, parse_vector, run_options

if TYPE_CHECKING:                       # an annotation; the simulation module loads when a command needs it
    from ..symbolic.evaluate.simulation import Trajectory

log = logging.getLogger(__name__)


def problem_of(args: argparse.Namespace) -> DesignProblem:
    """The design problem named on the command line, with its options applied.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``plant`` (a library name, ``file.py:function`` or a URDF), and where the
        subcommand has them ``mode``, ``actuated``, ``gravity`` and the problem options
        (:func:`~lmict.cli.options.apply_problem_options`).

    Returns
    -------
    DesignProblem
        The problem to design (:func:`lmict.symbolic.pipeline.resolve`), in ``certified`` mode unless
        ``--mode`` says otherwise.
    """
    problem = resolve(args.plant, getattr(args, "mode", "certified") or "certified",
                      actuated=getattr(args, "actuated", None), gravity=getattr(args, "gravity", None))
    return apply_problem_options(problem, args)


def controller_of(args: argparse.Namespace) -> tuple[Controller, DesignProblem]:
    """Load ``--design FILE`` for the named plant, or design now.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (:func:`problem_of`), with ``design`` (a saved design file or None) and
        ``factorization`` (a ``file.py:function`` to load, or ``auto`` / ``paper`` / None for the plant's own).

    Returns
    -------
    tuple of (Controller, DesignProblem)
        The controller (re-certified from the file, or designed now) and the problem it is for.
    """
    problem = problem_of(args)
    if getattr(args, "design", None):
        fact = None
        if getattr(args, "factorization", None) not in (None, "auto", "paper"):
            fact = load_factorization(args.factorization)
        return load_controller(args.design, problem.plant, fact), problem
    return controller_for(problem), problem


def _json_target(args: argparse.Namespace, attr: str = "json") -> Path | None:
    v = getattr(args, attr, None)
    return None if v is None else check_output_file(v, force=getattr(args, "force", False), what=f"--{attr}")


def _write_json(path: Path | None, data: dict, fmt: str, force: bool) -> None:
    if path is not None:
        write_file(path, json.dumps({"format": fmt, **jsonable(data)}, indent=1, sort_keys=True) + "\n",
                   force=force, what="--json")
        print(f"wrote {path}")


def _plot_dir(args: argparse.Namespace) -> OutputDir | None:
    v = getattr(args, "plot", None)
    return None if v is None else OutputDir(v, force=getattr(args, "force", False), what="--plot")


# ------------------------------------------------------------------------------------------ commands
def cmd_plants(args: argparse.Namespace) -> int:
    """``lmict plants``: one line per library plant (n, m, actuated and commanded coordinates, source).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``lmict plants`` (``lmict plants --help`` lists the options).

    Returns
    -------
    int
        0.
    """
    from ..symbolic.library import plants

    print(f"{'name':16s} {'n':>2s} {'m':>2s}  {'actuated':18s} {'commanded (suggested)':22s} source")
    for name in sorted(plants.LIBRARY):
        pr = plants.problem(name)
        p = pr.plant
        print(f"{name:16s} {p.n:2d} {p.m:2d}  {','.join(p.names[i] for i in p.actuated):18s} "
              f"{','.join(pr.split.commanded):22s} {p.source}")
    return 0


def cmd_model(args: argparse.Namespace) -> int:
    """``lmict model``: the plant (M, N) and its partial inversion, the blocks of (8) and the maps (9)-(10).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``lmict model`` (``lmict model --help`` lists the options).

    Returns
    -------
    int
        0.
    """
    problem = problem_of(args)
    print(problem.plant)
    print()
    print(partial_inversion(problem.plant, problem.split))
    return 0


def cmd_sector(args: argparse.Namespace) -> int:
    """``lmict sector``: the sector model, its bounds and the polytope's vertices; ``--json`` saves them.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``lmict sector`` (``lmict sector --help`` lists the options).

    Returns
    -------
    int
        0.
    """
    target = _json_target(args)
    problem = problem_of(args)
    poly = polytope_of(problem)
    print(poly.sector)
    print(poly)
    _write_json(target, sector_to_dict(poly, args.plant), "lmict-design/2", args.force)
    return 0


def _sampled_of(ctrl: Controller, h: float | None) -> tuple[Controller, str]:
    """The controller with its sampled-data certificate (h*, and the claim at ``h`` if given), and why there is
    none when it could not be formed (:func:`~lmict.symbolic.sampled.emulation.sampled_or_reason`)."""
    from dataclasses import replace

    from ..symbolic.sampled.emulation import sampled_or_reason
    from .robust import is_robust, refuse_sampled

    if is_robust(ctrl):        # --uncertain: the sampled-data claim is not robust (lmict.symbolic.robust.synthesis)
        return ctrl, refuse_sampled(ctrl, h)
    cert, why = sampled_or_reason(ctrl, h)
    return (ctrl if cert is None else Controller(replace(ctrl.design, sampled=cert))), why


def cmd_design(args: argparse.Namespace) -> int:
    """Design, print the short verdict (region, gains, rounding, h*), the details only with -v.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``lmict design`` (``lmict design --help`` lists the options).

    Returns
    -------
    int
        0 when certified (and, with ``--sample-period``, its sampled loop too); :data:`EXIT_NOT_CERTIFIED`
        otherwise, after the files asked for are written.
    """
    from ..symbolic.files.verdict import verdict

    target = _json_target(args)
    problem = problem_of(args)
    if problem.uncertain and args.sample_period is not None:     # refused before the design (robust.py)
        from .robust import refuse_sampled

        refuse_sampled(None, args.sample_period)
    ctrl = controller_for(problem)
    ctrl, why = _sampled_of(ctrl, args.sample_period)
    if args.sample_period is not None:          # issue 25: gains designed for the period (sampled_design)
        from ..symbolic.sampled.period import design_for_period

        ctrl, why = design_for_period(problem, ctrl, args.sample_period, getattr(args, "sampled_method", "auto"), why,
                                      max_period=bool(getattr(args, "max_sample_period", False)))
    print(verdict(ctrl.design, ctrl.design.sampled, sampled_note=why))
    if ctrl.design.region_search is not None:            # --objective volume: how the box was found (issue 27)
        print(f"  {ctrl.design.region_search.note()}")
    from ..symbolic.robust.synthesis import describe as describe_robust

    if describe_robust(ctrl.design):
        print(describe_robust(ctrl.design))
    if getattr(args, "details", False) or getattr(args, "verbose", False):
        print()
        print(ctrl.polytope)
        print()
        print(ctrl.design)
    else:
        print("  (-v: the sector model, the polytope's vertices A_i, B_i, P, the gains F_i and every check; "
              "--json FILE saves them)")
    if target is not None:
        write_file(target, canonical_json(design_to_dict(ctrl.design, args.plant, problem.factorization_ref)),
                   force=args.force, what="--json")
        print(f"wrote {target}")
    if not ctrl.design.certificate.certified:           # in every mode: exit 3 is "made, written, NOT certified"
        if problem.spec.mode == "paper":
            print(f"lmict: paper mode: the paper's LMI problem and bounds, not a certificate: the design is NOT "
                  f"certified (exit {EXIT_NOT_CERTIFIED}, as for any uncertified design; --mode certified derives mu "
                  "from tau_max and keeps the ellipsoid in the box)", file=sys.stderr)
        else:
            print("lmict: the design is NOT certified (see the verdict above)"
                  + ("; so its sampled loop is not either" if args.sample_period is not None else ""), file=sys.stderr)
        return EXIT_NOT_CERTIFIED
    s = ctrl.design.sampled
    if args.sample_period is not None and (s is None or not s.certified):
        print(f"lmict: the sampled loop at h = {args.sample_period:g} s is NOT certified ("
              + (f"h* = {s.h_star:.4g} s" if s is not None else why) + "; see the verdict above for what to change)",
              file=sys.stderr)
        return EXIT_NOT_CERTIFIED
    return 0


#: exit code of ``design`` when its verdict is NOT CERTIFIED, in every mode (paper mode included), or the sampled
#: loop at --sample-period is not certified; the files asked for are written first (documented in lmict --help)
EXIT_NOT_CERTIFIED = 3


def _scenario(args: argparse.Namespace, ctrl: Controller, problem: DesignProblem):
    """--x0 / --x0-plant, else the library's suggested scenario (the paper's for the cart-pole), else the
    default one (the design's x0 or 90 % of the ellipsoid along the first coordinate).

    Returns (scenario, captions): the paper's figure wording when the run is the paper's own scenario (the
    library entry's suggestion is the :class:`~lmict.symbolic.library.paper.PaperCase`), else None."""
    from dataclasses import replace

    from ..symbolic.evaluate.simulation import default_scenario
    from ..symbolic.library import plants
    from ..symbolic.library.paper import PaperCase

    suggested = plants.SUGGESTED.get(args.plant) if isinstance(args.plant, str) else None
    scen = suggested.scenario() if suggested is not None and hasattr(suggested, "scenario") else None
    if args.scenario == "default" or scen is None:
        scen = default_scenario(ctrl, t_final=args.t_final or 10.0)
        suggested = None
    if args.x0 not in (None, "none") and args.x0_plant is not None:
        raise CommandLineError("give --x0 (error state) or --x0-plant (plant state), not both")
    if args.x0 is not None and args.x0 != "none":
        e0 = parse_vector(args.x0, ctrl.inversion.state_names, "--x0")
        scen = replace(scen, e0=e0, label="from --x0")
        suggested = None
    elif args.x0_plant is not None:
        x0 = np.array(parse_vector(args.x0_plant, ctrl.plant.state_names, "--x0-plant"))
        eq = ctrl.plant.equilibrium
        if eq:    # the robot's state (as the C takes it), the model's deviations from x*
            x0 = x0 - np.array([*eq, *([0.0] * (len(x0) - len(eq)))])
        scen = replace(scen, e0=tuple(float(v) for v in ctrl.inversion.e_of_x(x0)), label="from --x0-plant")
        suggested = None
    if args.t_final is not None:
        scen = replace(scen, t_final=args.t_final)
    captions = suggested.figure_captions if isinstance(suggested, PaperCase) else None
    return scen, captions


def inside_start(ctrl: Controller, e0: np.ndarray) -> str:
    """``e.g. ... --x0 ...``: the start on the ray of ``e0`` at 90 % of the way to the certified ellipsoid's boundary,
    as a remedy to print; empty when ``e0`` is already inside (or is 0, or not finite).

    Parameters
    ----------
    ctrl : Controller
        The controller; its P defines the ellipsoid :math:`\\bar e^TP\\bar e \\le 1`.
    e0 : (nx,) ndarray
        The start in error coordinates.

    Returns
    -------
    str
        ``"e.g. ... --x0 v1,v2,..."`` with :math:`0.9\\,\\bar e_0/\\sqrt{V_0}` when :math:`V_0 > 0.81`,
        else ``""``.
    """
    e0 = np.asarray(e0, float)
    V0 = float(e0 @ ctrl.design.P @ e0)
    if not (np.all(np.isfinite(e0)) and V0 > 0.81):
        return ""
    vals = ",".join(f"{v + 0.0:.4g}" for v in e0 * (0.9 / np.sqrt(V0)))
    return f"e.g. on the same ray, 90 % of the way to the certified ellipsoid's boundary: --x0 {vals}"


def start_report(ctrl: Controller, e0: np.ndarray, label: str) -> tuple[str, str | None]:
    """The start of a run in both coordinates, and a warning when it lies outside the certified set.

    Parameters
    ----------
    ctrl : Controller
        The controller of the run.
    e0 : (nx,) ndarray
        The start in error coordinates :math:`\\bar e(0)`.
    label : str
        Where the start comes from (``from --x0``, the scenario's name), quoted in the line.

    Returns
    -------
    tuple of (str, str or None)
        The line to print (:math:`\\bar e(0)`, the plant or robot state x(0) in its units, V(0)) and a warning
        for stderr: the start is outside the ellipsoid or the box, or the design is not certified; None when
        the run is certified.
    """
    inv = ctrl.inversion
    x0 = inv.x_of_e(e0)
    V0 = float(e0 @ ctrl.design.P @ e0)
    units = ctrl.plant.units

    def show(names, vals):
        return ", ".join(f"{n} = {v + 0.0:.6g}{' ' + units.of(n) if units.of(n) else ''}"
                         for n, v in zip(names, vals, strict=True))

    eq = ctrl.plant.equilibrium
    if eq:      # about an equilibrium: the state as the robot reports it (the model runs on x - x*)
        x0 = x0 + np.array([*eq, *([0.0] * (len(x0) - len(eq)))])
    line = (f"start ({label}): error state ebar(0) = [{show(inv.state_names, e0)}]; "
            f"{'robot' if eq else 'plant'} state x(0) = [{show(ctrl.plant.state_names, x0)}]; V(0) = e'Pe = {V0:.4g}")
    box = ctrl.sector.box
    faces = [f"{n} = {v:.4g} outside [{lo:g}, {hi:g}]" for n, v, lo, hi in
             zip(box.names, e0, box.lower, box.upper, strict=True) if not lo <= v <= hi]
    cert = ctrl.design.certificate
    problems = []
    if V0 > 1.0:
        problems.append(f"outside the certified ellipsoid (V(0) = e'Pe = {V0:.4g} > 1)")
    if faces:
        problems.append("outside the box where the sector model holds (" + "; ".join(faces) + ")")
    if problems:
        warn = ("lmict: warning: the start lies " + " and ".join(problems) + ": the certificate says nothing "
                "about this run (no guaranteed decay, torque bound or output bound); start inside for a certified "
                "run" + (f", {start}" if (start := inside_start(ctrl, e0)) else ""))
    elif not cert.certified:
        warn = "lmict: warning: the design is NOT certified: nothing is guaranteed about this run"
    else:
        warn = None
    return line, warn


def cmd_simulate(args: argparse.Namespace) -> int:
    """``lmict simulate``: one run of the scenario on the true plant, its figures and its JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``lmict simulate`` (``lmict simulate --help`` lists the options).

    Returns
    -------
    int
        0, or :data:`EXIT_LEFT_BOX` when the run leaves the box where the sector model holds.
    """
    from ..symbolic.evaluate.simulation import run_scenario

    target = _json_target(args)
    plots = _plot_dir(args)
    ctrl, problem = controller_of(args)
    scen, captions = _scenario(args, ctrl, problem)
    opts = run_options(args, scen.actuator)
    if plots is not None:
        from ..symbolic.evaluate.figures import figure_names

        plots.check_all(figure_names(ctrl, args.format, captions=captions,
                                     voltage=(args.actuator or scen.actuator) != "ideal"))
    line, warn = start_report(ctrl, np.asarray(scen.e0, float), scen.label)
    print(line)
    if warn:
        print(warn, file=sys.stderr)
    traj = run_scenario(ctrl, scen, **opts)
    print(traj)
    if plots is not None:
        from ..symbolic.evaluate.figures import paper_figures

        paths = paper_figures(traj, ctrl, plots, fmt=args.format, captions=captions)
        for p in paths:
            print(f"wrote {p}")
        print(f"{len(paths)} figures in {plots.root}")
    _write_json(target, traj.to_dict(), "lmict-trajectory/1", args.force)
    left = left_box(traj, ctrl)
    if left:
        print(left, file=sys.stderr)
        return EXIT_LEFT_BOX
    return 0


#: exit code of ``simulate`` when the run leaves the box where the sector model holds (documented in
#: ``lmict --help`` and the README)
EXIT_LEFT_BOX = 5


def left_box(traj: Trajectory, ctrl: Controller) -> str:
    """Where a simulated run first lies outside the box (or its law is not finite), with the largest torque and a
    start to try instead (inside the certified ellipsoid, on the same ray); empty when the run stays in the box.

    The status word of the law has bit 2k (2k+1) set when :math:`\\bar e_k` is below (above) the box, k < n;
    a negative status is a non-finite state or law.

    Parameters
    ----------
    traj : Trajectory
        The simulated run (:func:`lmict.symbolic.evaluate.simulation.run_scenario`): its times, states,
        torques and law statuses.
    ctrl : Controller
        The controller of the run (its box and P).

    Returns
    -------
    str
        The message for stderr (time, faces crossed, samples outside, max |tau|, V(0), a start to try), or
        ``""``.
    """
    st = np.asarray(traj.status, dtype=np.int64)
    nbox = 2 * ctrl.nx
    out = np.flatnonzero((st < 0) | ((st & ((1 << nbox) - 1)) != 0))
    if out.size == 0:
        return ""
    k = int(out[0])
    inv, box = ctrl.inversion, ctrl.sector.box
    e = np.asarray(inv.e_of_x(traj.x[k]), float)
    faces = [f"{n} = {v:.4g} outside [{lo:g}, {hi:g}]" for n, v, lo, hi in
             zip(box.names, e, box.lower, box.upper, strict=False) if not lo <= v <= hi]
    where = "; ".join(faces) if faces else "the state or the law is not finite"
    e0 = np.asarray(inv.e_of_x(traj.x[0]), float)
    V0 = float(e0 @ ctrl.design.P @ e0)
    start = inside_start(ctrl, e0)
    hint = f"; start inside the ellipsoid, {start}" if start else ""
    return (f"lmict: the run left the box where the sector model holds at t = {traj.t[k]:g} s ({where}; "
            f"{out.size} of {len(traj.t)} samples outside, max|tau| = {float(np.nanmax(np.abs(traj.tau))):.3g}): "
            f"the certificate says nothing about it (V(0) = {V0:.4g}{' > 1' if V0 > 1 else ''}){hint}; "
            f"exit code {EXIT_LEFT_BOX}")


def cmd_generate(args: argparse.Namespace) -> int:
    """Design (or load) a controller, save its JSON and write the C files (certified designs only, unless
    --allow-uncertified).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``lmict generate`` (``lmict generate --help`` lists the options).

    Returns
    -------
    int
        0.

    Raises
    ------
    UncertifiedDesignError
        When the design is not certified and ``--allow-uncertified`` is not given.
    """
    from ..codegen.tree import generate_tree

    out = OutputDir(args.out, force=args.force, what="--out")
    ctrl, problem = controller_of(args)
    if not ctrl.design.certificate.certified:
        if not args.allow_uncertified:
            raise UncertifiedDesignError(
                f"the design of {ctrl.plant.name!r} is NOT certified ({'; '.join(ctrl.design.certificate.notes)}); "
                "generate refuses it. Fix the design, or pass --allow-uncertified to generate code that claims "
                "no guarantee")
        print(f"lmict: warning: generating the UNCERTIFIED design of {ctrl.plant.name!r}; the files claim no "
              "guarantee", file=sys.stderr)
    from ..codegen.tree import with_sample_period
    from ..symbolic.files.verdict import sampled_warning

    ctrl = with_sample_period(ctrl)        # h* once: generate_tree then writes this same claim
    warn = sampled_warning(ctrl.design, ctrl.design.sampled)
    if warn:
        print(warn, file=sys.stderr)
    fact = problem.factorization if callable(problem.factorization) else None
    saved = read_design_text(args.design)[1] if getattr(args, "design", None) else None
    for p in generate_tree(ctrl, out, args.plant, precision=args.precision, factorization=fact,
                           factorization_ref=problem.factorization_ref, embedded=args.embedded, design_json=saved):
        print(f"wrote {p}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """``lmict bench``: the host benchmark of the generated C, or with ``--target`` the embedded one (QEMU).

    The hand-written cart-pole law is timed beside it when the plant is the paper's cart-pole.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``lmict bench`` (``lmict bench --help`` lists the options).

    Returns
    -------
    int
        0.

    Raises
    ------
    CommandLineError
        When ``--precision`` is given without ``--target`` (the host benchmark runs the double law).
    """
    from ..codegen.bench import format_bench, run_bench
    from ..symbolic.library import plants

    target = _json_target(args)
    if args.target is None and args.precision is not None:
        raise CommandLineError("--precision applies to --target (the host benchmark runs the double law)")
    if args.target is not None:
        from ..codegen.embedded import TARGETS, require_tools

        require_tools()  # before the design: a missing tool is known at once
    ctrl, _ = controller_of(args)
    # the hand-written reference is the paper's cart-pole law; the harness checks it matches
    reference = isinstance(args.plant, str) and plants.SUGGESTED.get(args.plant) is plants.PAPER
    if args.target is not None:
        from ..codegen.embedded import format_embedded, run_embedded

        targets = tuple(TARGETS) if args.target == "all" else (args.target,)
        prec = {t: args.precision for t in targets} if args.precision else None
        res = run_embedded(ctrl, targets, prec, reference=reference)
        print(format_embedded(res))
        _write_json(target, res, "lmict-embedded/1", args.force)
        return 0
    res = run_bench(ctrl, n_calls=args.calls, reference=reference)
    print(format_bench(res))
    _write_json(target, res, "lmict-bench/1", args.force)
    return 0
