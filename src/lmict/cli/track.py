"""``lmict track``: certified tracking of a feasible reference (design, reference, Monte Carlo, figure)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..symbolic.base.jsonnum import number_array, strict_loads
from ..symbolic.base.output import OutputDir, check_output_file, write_file
from ..symbolic.errors import CommandLineError, InfeasibleReferenceError
from .options import MAX_TRAJECTORIES, add_problem_options, checked

TRACK_DESCRIPTION = (
    "Design a PDC controller that tracks every reference of a declared class (a range per reference symbol: "
    "qd_<q>, dqd_<q>, ddqd_<commanded q>), certify it exactly (the error stays in its ellipsoid inside the box, "
    "decays at rate alpha, |tau| <= tau_max including the feed-forward), make or read a reference and check it "
    "(feasible: the unactuated rows hold; in the class), and run a Monte-Carlo check on the true plant over "
    "initial errors in the ellipsoid and references of the class. Exits 3 when the design is not certified, 4 on "
    "a Monte-Carlo violation.")
MAX_REFS = 64
MAX_REFERENCE_SAMPLES = 2_000_000


def add_track_command(p: argparse.ArgumentParser, plant_arg, force) -> None:
    """The ``track`` subcommand's options: the problem's, the reference class and reference, the Monte Carlo,
    the figure, the JSON, the design file and the C.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``track`` subparser, filled in place.
    plant_arg : callable
        Adds the PLANT positional argument to a parser (the command line's shared one).
    force : callable
        Adds ``--force`` (overwrite files lmict did not write) to a parser.
    """
    plant_arg(p)
    add_problem_options(p)
    g = p.add_argument_group("reference class and reference")
    g.add_argument("--range", action="append", metavar="NAME:HALF|NAME:LO:HI", dest="ranges",
                   help="range of a reference symbol, e.g. qd_theta:0.1 or ddqd_theta:-2:2 (repeatable; merged over "
                        "the library's suggestion); every range contains 0")
    g.add_argument("--move", action="append", metavar="Q=V[,Q=V...]:SECONDS", dest="moves",
                   help="plan a move of the named coordinates to the values V (plant units) in SECONDS, from rest "
                        "(repeatable: moves chain; e.g. --move x=0.3:2 --move x=0:2); the goal must be an "
                        "equilibrium")
    g.add_argument("--reference", metavar="FILE.json|FILE.py:FUNC",
                   help='a reference to check and track instead of --move: samples {"t": [...], "q": [[...]], '
                        '"dq": [[...]], "ddq": [[...]]} in the plant\'s coordinate order, uniform t (data: checked '
                        'at every instant of their quintic Hermite interpolant), or a Python function returning '
                        'an ExpressionReference (q_d(t) as CasADi expressions: checked exactly, at every t)')
    g.add_argument("--hold", type=checked(float, "--hold", 0.0, 1e3), default=1.0,
                   help="seconds at rest after the last move (default 1)")
    g.add_argument("--plan-tau", type=checked(float, "--plan-tau", 0.0, 1.0, lo_open=True), default=0.5,
                   dest="plan_tau", help="planned moves use at most this fraction of tau_max (default 0.5)")
    m = p.add_argument_group("Monte-Carlo check")
    m.add_argument("-n", type=checked(int, "-n", 0, MAX_TRAJECTORIES), default=1000,
                   help="runs (half start on the ellipsoid's boundary; default 1000; 0: skip)")
    m.add_argument("--refs", type=checked(int, "--refs", 0, MAX_REFS), default=8,
                   help="references drawn from the class besides the main one: the moves scaled by a random "
                        "factor in [-1, 1] and slowed by up to 1.5x (default 8)")
    m.add_argument("--seed", type=checked(int, "--seed", 0, 2**32 - 1), default=0,
                   help="random seed (>= 0, default 0)")
    p.add_argument("--plot", metavar="DIR", help="folder for the figure tracking.<format>")
    p.add_argument("--format", choices=["png", "svg", "pdf"], default="png", help="figure format (default png)")
    p.add_argument("--json", metavar="FILE", help="write the certificate summary, the reference check and the "
                                                  "Monte-Carlo result as JSON to FILE")
    d = p.add_argument_group("design file")
    d.add_argument("--design", metavar="FILE.json",
                   help="use the tracking design saved in FILE (re-derived for the plant and re-certified exactly; "
                        "its error box and reference class replace --box and --range) instead of designing")
    d.add_argument("--save-design", metavar="FILE.json", dest="save_design",
                   help="write the tracking design (canonical JSON; the C law quotes its sha256) to FILE")
    p.add_argument("--c-out", metavar="DIR", dest="c_out",
                   help="write the C tracking law <plant>_track.c/.h and its ctypes wrapper <plant>_track.py to DIR "
                        "(the status contract of the stabilizing controller plus a bit for a reference outside its "
                        "class)")
    p.add_argument("--c-precision", choices=["double", "single"], default="double", dest="c_precision",
                   help="precision of the C written by --c-out (default double; single computes every operation "
                        "in float, with a proved bound on its difference from the double law in the header)")
    force(p)


def parse_moves(specs: list[str], names: tuple[str, ...]) -> list[tuple[dict[str, float], float]]:
    """``Q=V[,Q=V...]:SECONDS`` -> [({coordinate: value}, seconds)], every part checked.

    Parameters
    ----------
    specs : list of str
        The ``--move`` arguments, in order.
    names : tuple of str
        The plant's coordinate names.

    Returns
    -------
    list of (dict of str to float, float)
        Per move its goals (plant units, |value| <= 1e6) and its duration in (0, 1000] s.

    Raises
    ------
    CommandLineError
        A move that is not of that form, names an unknown or repeated coordinate, or has a non-finite value.
    """
    out = []
    for s in specs:
        body, sep, secs = s.rpartition(":")
        try:
            seconds = float(secs)
        except ValueError:
            seconds = math.nan
        if not sep or not (math.isfinite(seconds) and 0 < seconds <= 1e3):
            raise CommandLineError(f"--move {s!r}: write Q=V[,Q=V...]:SECONDS with 0 < SECONDS <= 1000, e.g. x=0.3:2")
        goal: dict[str, float] = {}
        for part in body.split(","):
            k, eq, v = part.partition("=")
            k = k.strip()
            try:
                val = float(v)
            except ValueError:
                val = math.nan
            if not eq or k not in names or not (math.isfinite(val) and abs(val) <= 1e6) or k in goal:
                raise CommandLineError(f"--move {s!r}: {part!r} must be COORD=VALUE with COORD one of "
                                       f"{', '.join(names)} (once each) and a finite VALUE")
            goal[k] = val
        out.append((goal, seconds))
    return out


def read_reference(path: str):
    """A reference from JSON (data only: parsed, never executed), shapes and values checked; or, for
    ``FILE.py:FUNC`` (code the user named, as a plant file), the ExpressionReference ``FUNC()`` returns.

    Parameters
    ----------
    path : str
        ``FILE.json`` (``{"t": [...], "q": [[...]], "dq": [[...]], "ddq": [[...]]}``, plant order) or
        ``FILE.py:FUNC``.

    Returns
    -------
    Reference or ExpressionReference
        The samples (their shapes and values checked, not yet their feasibility), or the expressions.

    Raises
    ------
    InfeasibleReferenceError
        A missing, too large (> 200 MB, > 2,000,000 samples) or malformed file, entries that are not finite
        numbers, or a function that does not return an ExpressionReference.
    PlantDefinitionError
        The Python file cannot be run, or its function raised.
    """
    from ..symbolic.tracking.trajectory import Reference

    if path.rpartition(":")[0].endswith(".py"):
        from ..symbolic.pipeline import call_user_function
        from ..symbolic.tracking.trajectory import ExpressionReference

        got = call_user_function(path, "--reference")
        if not isinstance(got, ExpressionReference):
            raise InfeasibleReferenceError(f"--reference {path!r} returned {type(got).__name__}, not an "
                                           "lmict.symbolic.tracking.refcheck.ExpressionReference")
        return got
    p = Path(path)
    if not p.is_file():
        raise InfeasibleReferenceError(f"--reference {path!r} does not exist or is not a file")
    if p.stat().st_size > 200 * 2**20:
        raise InfeasibleReferenceError(f"--reference {path!r} is larger than 200 MB")
    try:        # every number a finite double, every entry a number (not a string, a boolean or null)
        d = strict_loads(p.read_text(encoding="utf-8"), f"--reference {path!r}", InfeasibleReferenceError)
        if not isinstance(d, dict):
            raise InfeasibleReferenceError(f"--reference {path!r}: a JSON object holds a reference, not "
                                           f"{type(d).__name__}")
        arrs = {k: number_array(d[k], f"--reference {path!r}: {k}", InfeasibleReferenceError)
                for k in ("t", "q", "dq", "ddq")}
    except InfeasibleReferenceError:
        raise
    except (ValueError, KeyError, TypeError, UnicodeDecodeError, RecursionError) as err:
        raise InfeasibleReferenceError(
            f"--reference {path!r}: not a reference JSON with t, q, dq, ddq ({err})") from None
    if arrs["t"].size > MAX_REFERENCE_SAMPLES:
        raise InfeasibleReferenceError(f"--reference {path!r}: more than {MAX_REFERENCE_SAMPLES} samples")
    return Reference(arrs["t"], arrs["q"], arrs["dq"], arrs["ddq"])


def cmd_track(args: argparse.Namespace) -> int:
    """``lmict track``: the arguments checked, :func:`~lmict.codegen.trackrun.run_tracking`, the result printed
    and written.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``track`` command line (:func:`add_track_command`).

    Returns
    -------
    int
        0; 3 when the design is not certified; 4 on a Monte-Carlo violation.

    Raises
    ------
    CommandLineError
        Contradictory options (``--move`` with ``--reference``, ``--design`` with ``--range`` or ``--box``,
        ``--c-precision`` without ``--c-out``), or output paths that cannot be written.
    """
    from ..codegen.trackrun import run_tracking
    from ..symbolic.library.tracking import SUGGESTED_TRACKING
    from ..symbolic.tracking.design import TrackingProblem
    from ..symbolic.tracking.trajectory import ExpressionReference
    from .commands import problem_of
    from .options import parse_box

    target = None if args.json is None else check_output_file(args.json, force=args.force, what="--json")
    plots = None if args.plot is None else OutputDir(args.plot, force=args.force, what="--plot")
    if plots is not None:
        plots.check(f"tracking.{args.format}")
    c_dir = None if args.c_out is None else OutputDir(args.c_out, force=args.force, what="--c-out")
    if c_dir is None and args.c_precision != "double":
        raise CommandLineError("--c-precision applies to the C of --c-out; add --c-out DIR")
    save = None if args.save_design is None else check_output_file(args.save_design, force=args.force,
                                                                    what="--save-design")
    if args.moves and args.reference:
        raise CommandLineError("give --move or --reference, not both")
    if args.design and (args.ranges or args.box):
        raise CommandLineError("--design brings its own error box and reference class: drop --range and --box")
    problem = problem_of(args)
    sugg = SUGGESTED_TRACKING.get(args.plant) if isinstance(args.plant, str) else None
    if sugg and not args.box:                   # the suggestion's error box, unless the user gave one
        problem = sugg.with_box(problem)
    ranges = dict(sugg.ranges) if sugg and not args.design else {}
    if args.ranges and not args.design:
        ranges |= parse_box(args.ranges, TrackingProblem(problem).inversion.ref_names, "--range", "a reference symbol")
    if c_dir is not None:
        from ..codegen.sources import c_identifier

        stem = c_identifier(f"{problem.plant.name}_track")
        c_dir.check_all([f"{stem}.c", f"{stem}.h", f"{stem}.py"])
    reference = read_reference(args.reference) if args.reference else None
    moves = None
    if reference is None:
        moves = parse_moves(args.moves, problem.plant.names) if args.moves else (list(sugg.moves) if sugg else None)
        if not moves:
            raise CommandLineError("no reference: give --move Q=V:SECONDS (repeatable) or --reference FILE.json")
    res = run_tracking(problem, ranges, moves=moves, reference=reference, design=args.design,
                       factorization=_design_factorization(args), n=args.n, n_refs=args.refs, seed=args.seed,
                       hold=args.hold, plan_tau=args.plan_tau, figure=plots is not None,
                       c_precision=None if c_dir is None else args.c_precision)
    if isinstance(reference, ExpressionReference):
        print(f"reference {args.reference}: {res.proved}")
    d = res.design
    print(d)
    print("Reference class: " + ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, (lo, hi) in res.problem.ranges.items())
          + f"  ({'loaded from ' + args.design if res.loaded else 'designed'} and certified in {res.design_s:.2f} s)")
    if not res.certified:
        print("lmict: the tracking design is NOT certified (see the notes above)", file=sys.stderr)
        return 3
    if save is not None:
        from ..symbolic.files.savefile import canonical_json, design_to_dict

        write_file(save, canonical_json(design_to_dict(d, None, res.problem.factorization_ref)), force=args.force,
                   what="--save-design")
        print(f"wrote {save}")
    _print_result(res, plots, args.format, c_dir)
    if target is not None:
        write_file(target, json.dumps(res.summary(), indent=1, sort_keys=True, default=float) + "\n",
                   force=args.force, what="--json")
        print(f"wrote {target}")
    return 0 if res.n_violations == 0 else 4


def _design_factorization(args: argparse.Namespace):
    """The user factorization a ``--design`` file is re-derived with (None: the file's own, auto or paper)."""
    if not args.design or getattr(args, "factorization", None) in (None, "auto", "paper"):
        return None
    from ..symbolic.pipeline import load_factorization

    return load_factorization(args.factorization)


def _print_result(res, plots: OutputDir | None, fmt: str, c_dir: OutputDir | None) -> None:
    """The skipped references, the main reference's check and claim, the Monte Carlo, the figure and the C."""
    for note in res.skipped:
        print(f"lmict: note: a random reference was skipped ({note})", file=sys.stderr)
    print(res.check)
    print(res.claim)
    run, refs = res.run, res.references
    if run is not None:
        print(f"Monte Carlo: {run.x.shape[0]} runs of {refs[0].t[-1]:g} s on the true plant ({len(refs)} references "
              f"of the class, errors from the ellipsoid, half on its boundary): {run.n_violations} violations "
              f"({res.mc_s:.1f} s); max V / bound {run.worst['max_V_over_bound']:.4f}, max |tau| "
              f"{', '.join(f'{v:.3g}' for v in run.worst['max_abs_tau'])}")
    if res.figure is not None and plots is not None:
        from ..symbolic.evaluate.plotting import close, render

        print(f"wrote {plots.write(f'tracking.{fmt}', render(res.figure.fig, fmt))}")
        close(res.figure)
    if c_dir is not None:
        from ..codegen.sources import write_tree

        spec = res.c_spec
        if spec.precision == "single":
            b = spec.precision_bound
            if b and b["tau"]:
                print(f"single precision: |tau_f - tau_d| <= {', '.join(f'{v:.3g}' for v in b['tau'])} (proved "
                      f"over the error box and the class; measured {', '.join(f'{v:.3g}' for v in b['measured_tau'])})")
            else:
                print(f"single precision: the difference from the double law is {b['method']}")
        for path in write_tree(res.c_files, c_dir):
            print(f"wrote {path}")
