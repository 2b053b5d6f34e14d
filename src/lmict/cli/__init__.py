"""The ``lmict`` command line, above both halves of the tool (:mod:`lmict.symbolic`, :mod:`lmict.codegen`).

Conventions (also in ``lmict --help`` and the README): a plant is a library name or
``path/to/file.py:function`` returning a Plant or a DesignProblem.  The error state is
:math:`\\bar e = -\\Pi x`: the commanded coordinates first, then the others, then their velocities, with the
sign flipped (:math:`\\bar e = q_d - q` with :math:`q_d = 0`).  ``--x0`` and ``--box`` speak of
:math:`\\bar e`; ``--x0-plant`` and the generated C take the plant state :math:`x = [q; \\dot q]` in the
plant's own coordinate order.

Every lmict error ends the command with one line ``lmict: error: <Name>: <what, where, what to do>`` on
stderr and exit code 2; an uncertified design in ``design`` exits 3 (paper mode too); Monte-Carlo violations exit 4; a
``simulate`` run that leaves the box exits 5.
"""

from __future__ import annotations

import argparse
import logging
import sys
import warnings
from collections.abc import Sequence

from ..symbolic.base import progress
from ..symbolic.errors import LmictError, UncertainCertificateError
from ..symbolic.evaluate.plotting import FORMATS
from .commands import cmd_bench, cmd_design, cmd_generate, cmd_model, cmd_plants, cmd_sector, cmd_simulate
from .demo import cmd_demo
from .options import (
    MAX_CALLS,
    MAX_GRID,
    MAX_T_FINAL,
    MAX_TRAJECTORIES,
    add_problem_options,
    add_scenario_options,
    checked,
)
from .report import REPORT_DESCRIPTION, add_report_command, cmd_report
from .track import TRACK_DESCRIPTION, add_track_command, cmd_track
from .verify import cmd_verify

log = logging.getLogger("lmict.cli")

CONVENTIONS = """conventions:
  PLANT        a library name (see 'lmict plants') or path/to/file.py:function returning a Plant or a
               DesignProblem
  plant state  x = [q; dq] in the plant's own coordinate order (names <q> and d<q>): --x0-plant, the
               trajectory JSON and the generated C use it
  error state  ebar = -Pi x: the commanded coordinates first, then the others, then the velocities in
               the same order, sign flipped (ebar = q_d - q with the target q_d = 0); names e_<q> and
               de_<q>: --x0, --box and --output use it (e.g. --box e_theta:0.2 --x0=-0.1,0.1,0,0)
  units        the plant's own (Plant(..., units={"x": "m", "theta": "rad"})); velocities per second;
               generalized forces N on a coordinate in m, N·m on one in rad; times in s
  CERTIFIED    printed only when every check of the certificate passed after the solver returned (exact
               rational arithmetic, rigorous enclosures); a sample (verify, report) only finds
               counterexamples
exit codes: 0 done, 2 an lmict error (one line on stderr), 3 design not certified (in every mode:
  --mode paper is the paper's problem, not a certificate), also --uncertain intervals that the robust
  certificate does not cover (with the largest that it does), 4 Monte-Carlo violations, 5 a simulated run
  left the box (simulate), 130 interrupted"""


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line and exit code 2 (as argparse), with the program's name.

    Abbreviated options are refused: ``--out`` would otherwise be taken silently for ``--output``."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # noqa: D102
        self.exit(2, f"lmict: error: CommandLineError: {message} (see '{self.prog} --help')\n")


def _plant_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("plant", metavar="PLANT",
                   help="library name (lmict plants), path/to/file.py:function, or robot.urdf with --actuated JOINT")


def _force(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true", help="overwrite output files that lmict did not write")


def _json(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--json", metavar="FILE", help=f"write {what} as JSON to FILE")


def _format(p: argparse.ArgumentParser) -> None:
    p.add_argument("--format", choices=FORMATS, default="png", help="file format of the figures (default png)")


def _command(sub, name: str, help: str, description: str | None = None) -> argparse.ArgumentParser:
    """A subcommand whose --help states its purpose and the conventions."""
    return sub.add_parser(name, help=help, description=description or help, epilog=CONVENTIONS,
                          formatter_class=argparse.RawDescriptionHelpFormatter)


def build_parser() -> argparse.ArgumentParser:
    """The ``lmict`` parser: the global options and one subcommand per entry of :data:`HANDLERS`.

    Returns
    -------
    argparse.ArgumentParser
        A parser whose usage errors are one line and exit code 2 and which refuses abbreviated options;
        ``args.command`` names the subcommand.
    """
    parser = _Parser(prog="lmict", formatter_class=argparse.RawDescriptionHelpFormatter,
                     description="LMI computed-torque control of underactuated manipulators: model, certified "
                                 "design, simulation, C code.", epilog=CONVENTIONS)
    parser.add_argument("-v", "--verbose", action="store_true", help="log what each stage does")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress bars (drawn on stderr, and only when stderr is a terminal)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
    _model_commands(sub)
    _simulation_commands(sub)
    _code_commands(sub)
    return parser


def _design_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", metavar="FILE",
                   help="a saved design JSON for PLANT (from 'lmict design --json'); without it, designed now")


def _model_commands(sub) -> None:
    _command(sub, "plants", "list the plant library and the problems it suggests")

    p = _command(sub, "model", "print M, N, the blocks of (8) and the maps (9)-(10)",
                 "Print the plant (coordinates with units, actuated rows, parameters, M(q), N(q, dq)) and its "
                 "partial inversion for the chosen split: the blocks M11 .. N2 of (8), tau = gain u + offset "
                 "(9) and the error dynamics (10).")
    _plant_arg(p)
    add_problem_options(p)

    p = _command(sub, "sector", "sector model, rigorous bounds and polytope",
                 "Factor the error dynamics exactly as A(z(e)) e + B(z(e)) u, enclose every z_j and the input map "
                 "of (9) rigorously over the box, and print the polytope's vertices A_i, B_i.")
    _plant_arg(p)
    add_problem_options(p)
    _json(p, "the sector model, its bounds and vertices")
    _force(p)

    p = _command(sub, "design", "certified PDC design by LMIs (12)-(13)",
                 "Solve the LMIs (12)-(13) for P and the gains F_i, then re-check every claim independently of the "
                 "solver; exits 3 when the design is not certified, in every mode (--mode paper solves the paper's "
                 "problem with its bounds: not a certificate, so exit 3 too), after writing --json.")
    _plant_arg(p)
    p.add_argument("-v", "--verbose", action="store_true", dest="details",
                   help="after the verdict, print the sector model, the polytope's vertices A_i, B_i, P, the gains "
                        "F_i and every check (lmict -v design ... also logs each stage)")
    add_problem_options(p)
    g = p.add_argument_group("sampled-data loop (zero-order hold of tau, as the generated C runs)")
    g.add_argument("--sample-period", type=checked(float, "--sample-period", 0.0, 10.0, lo_open=True),
                   dest="sample_period", metavar="H",
                   help="also certify the sampled loop at period H [s]; exits 3 when it is not certified")
    g.add_argument("--sampled-method", choices=("auto", "emulation", "design"), default="auto",
                   dest="sampled_method",
                   help="with --sample-period: 'emulation' checks the continuous design at H; 'design' designs the "
                        "gains for the loop sampled at H (input-delay LK LMIs, re-checked exactly); 'auto' (default) "
                        "the emulation, and the design at H when the emulation does not certify H")
    g.add_argument("--max-sample-period", action="store_true", dest="max_sample_period",
                   help="h* (bisection on the certificate) is always computed and printed for a continuous design; "
                        "for gains designed at --sample-period H, search the design's own h* above H")
    _json(p, "the design (the file that simulate/verify/generate/report --design read)")
    _force(p)


def _simulation_commands(sub) -> None:
    p = _command(sub, "simulate", "closed-loop simulation of the true plant",
                 "Simulate the true nonlinear plant under the controller. The start is, in this order: --x0 "
                 "(error state) or --x0-plant (plant state); else, with --scenario suggested, the library's run "
                 "(the paper's Section 4 for the cart-pole); else the design's x0; else 90%% of the way to the "
                 "certified ellipsoid's boundary along the first error coordinate. The start is printed in both "
                 "coordinates, with a warning when it lies outside the certified set. Exits 5 when the run leaves the "
                 "box where the sector model holds (the files are written first).")
    _plant_arg(p)
    _design_arg(p)
    add_problem_options(p)
    add_scenario_options(p)
    p.add_argument("--plot", metavar="DIR", help="folder for the figures (each state, the input, V(t), the "
                                                 "ellipsoid's projections)")
    _format(p)
    _json(p, "the trajectory")
    _force(p)

    p = _command(sub, "verify", "Monte-Carlo check of the certificate on the true plant",
                 "Sample initial states in the certified ellipsoid (half on its boundary), integrate all of them "
                 "on the true plant and check every claim at every step; exits 4 on a violation. A sample can "
                 "only find a counterexample: the proof is the certificate.")
    _plant_arg(p)
    _design_arg(p)
    add_problem_options(p)
    p.add_argument("-n", type=checked(int, "-n", 1, MAX_TRAJECTORIES), default=1000,
                   help="number of trajectories (half start on the ellipsoid's boundary; default 1000)")
    p.add_argument("--t-final", type=checked(float, "--t-final", 0.0, MAX_T_FINAL, lo_open=True), default=5.0,
                   dest="t_final", help="simulated time per trajectory [s] (default 5)")
    p.add_argument("--seed", type=checked(int, "--seed", 0, 2**32 - 1), default=0,
                   help="random seed of the sample (>= 0, default 0)")
    p.add_argument("--plot", metavar="DIR", help="folder for the stabilized-region plot (a grid over 2x the box)")
    p.add_argument("--grid", type=checked(int, "--grid", 2, MAX_GRID), default=41,
                   help="points per axis of the stabilized-region grid (with --plot; default 41)")
    p.add_argument("--basin", action="append", metavar="NAME,NAME",
                   help="the true basin on this plane of the error state (other coordinates 0), estimated on a "
                        "--grid over 2x the box by the compiled kernel (kept: converged with |tau| <= tau_max, 10 s), "
                        "beside the certified slice; prints the fraction certified, draws it with --plot "
                        "(repeatable)")
    _format(p)
    p.add_argument("--c", action="store_true", help="close the loop with the generated C controller (compiled now)")
    p.add_argument("--engine", choices=["auto", "compiled", "python"], default="auto",
                   help="what integrates the runs: 'compiled' one C kernel (the law and the checks compiled with "
                        "the loop, OpenMP threads), 'python' the vectorized CasADi/numpy loop (the reference); "
                        "'auto' (default) the kernel when a C compiler exists; the report's first line names it")
    p.add_argument("--sample-period", type=checked(float, "--sample-period", 0.0, 10.0, lo_open=True),
                   dest="sample_period", metavar="H",
                   help="sampled loop: the torque held for H [s] (RK4 between samples), checked against the "
                        "sampled-data certificate at H")
    p.add_argument("--param-draws", type=checked(int, "--param-draws", 0, 1000), default=4, dest="param_draws",
                   help="with --uncertain: parameter vectors drawn inside the intervals, besides every corner "
                        "(default 4); -n is split over them")
    _json(p, "the Monte-Carlo report")
    _force(p)


def _code_commands(sub) -> None:
    p = _command(sub, "generate", "generate the C controller and its design JSON",
                 "Write the C controller (static memory, reentrant; x = [q; dq] in the plant's order) with its "
                 "header, README and design JSON into --out. Refuses an uncertified design unless "
                 "--allow-uncertified.")
    _plant_arg(p)
    _design_arg(p)
    add_problem_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created; lmict writes only there)")
    p.add_argument("--precision", choices=["double", "single"], default="double",
                   help="floating type of the C (default double)")
    p.add_argument("--allow-uncertified", action="store_true", dest="allow_uncertified",
                   help="generate an uncertified design (the files then claim no guarantee)")
    p.add_argument("--embedded", action="store_true",
                   help="measure the law on QEMU's Cortex-M4F and M7 boards and quote the worst case in the header "
                        "(needs arm-none-eabi-gcc, newlib, qemu-system-arm)")
    _force(p)

    p = _command(sub, "bench", "latency of the generated C against baselines")
    _plant_arg(p)
    _design_arg(p)
    add_problem_options(p)
    p.add_argument("--calls", type=checked(int, "--calls", 1000, MAX_CALLS), default=1_000_000,
                   help="number of timed calls (host benchmark)")
    p.add_argument("--target", choices=["cortex-m4f", "cortex-m7", "all"],
                   help="instead of the host: instructions per call on QEMU's MPS2 board for this Cortex-M "
                        "(needs arm-none-eabi-gcc, newlib, qemu-system-arm)")
    p.add_argument("--precision", choices=["double", "single"],
                   help="with --target: the floating type (default: single on the M4F, double on the M7)")
    _json(p, "the benchmark result")
    _force(p)

    p = _command(sub, "demo", "the paper's cart-pole end to end (everything in --out)")
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default ./out)")
    p.add_argument("--mc", type=checked(int, "--mc", 1, MAX_TRAJECTORIES), default=300,
                   help="Monte-Carlo trajectories per design (default 300)")
    p.add_argument("--calls", type=checked(int, "--calls", 1000, MAX_CALLS), default=1_000_000,
                   help="timed calls of the C benchmark (default 1e6)")
    p.add_argument("--grid", type=checked(int, "--grid", 2, MAX_GRID), default=21,
                   help="points per axis of the stabilized-region grid (default 21)")
    p.add_argument("--lqr-n", dest="lqr_n", type=checked(int, "--lqr-n", 0, MAX_TRAJECTORIES), default=300,
                   help="states of the LQR comparison's box sample (0: skip the sample; default 300)")
    _format(p)
    _force(p)

    add_track_command(_command(sub, "track", "certified tracking of a feasible reference (moves, Monte Carlo)",
                               TRACK_DESCRIPTION), _plant_arg, _force)
    add_report_command(_command(sub, "report", "one self-contained HTML page: model, design, proof, runs, C latency",
                                REPORT_DESCRIPTION), _plant_arg, _design_arg, _force)


HANDLERS = {"plants": cmd_plants, "model": cmd_model, "sector": cmd_sector, "design": cmd_design,
            "simulate": cmd_simulate, "verify": cmd_verify, "generate": cmd_generate, "bench": cmd_bench,
            "demo": cmd_demo, "report": cmd_report, "track": cmd_track}


def _warning_to_log(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                    file: object = None, line: str | None = None) -> None:
    """A Python warning raised under a command (numpy's floating-point warnings on extreme inputs ...) is logged
    (shown with -v), never printed between the command's output and its one-line error."""
    log.info("%s: %s (%s:%d)", category.__name__, message, filename, lineno)


def main(argv: Sequence[str] | None = None) -> int:
    """Parse and dispatch; lmict errors become one readable line and exit code 2.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name; None reads ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code: 0 done, 2 a usage or lmict error (one line on stderr), 3 a design not certified (a
        refused robust certificate too), 4
        Monte-Carlo violations, 5 a simulated run that left the box, 130 interrupted (:data:`CONVENTIONS`).
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as done:           # --help, or a usage error already printed as one line
        return int(done.code or 0) if not isinstance(done.code, str) else 2
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    was_quiet = progress.is_quiet()
    progress.set_quiet(args.quiet or was_quiet)
    try:
        with warnings.catch_warnings():     # numpy's "overflow encountered in dot" and the like: to the log (-v)
            warnings.showwarning = _warning_to_log
            return HANDLERS[args.command](args)
    except UncertainCertificateError as err:     # a robust certificate refused: not certified, as exit 3 says
        print(f"lmict: NOT CERTIFIED: {type(err).__name__}: {err}", file=sys.stderr)
        return 3
    except LmictError as err:
        print(f"lmict: error: {type(err).__name__}: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lmict: interrupted", file=sys.stderr)
        return 130
    finally:
        progress.set_quiet(was_quiet)


__all__ = ["CONVENTIONS", "build_parser", "main"]
