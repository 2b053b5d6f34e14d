"""The ``lmict`` command line, above both halves of the tool (:mod:`lmict.symbolic`, :mod:`lmict.codegen`).

Conventions (also in ``lmict --help`` and the README): a plant is a library name or
``path/to/file.py:function`` returning a Plant or a DesignProblem.  The error state is
:math:`\\bar e = -\\Pi x`: the commanded coordinates first, then the others, then their velocities, with the
sign flipped (:math:`\\bar e = q_d - q` with :math:`q_d = 0`).  ``--x0`` and ``--box`` speak of
:math:`\\bar e`; ``--x0-plant`` and the generated C take the plant state :math:`x = [q; \\dot q]` in the
plant's own coordinate order.

Every lmict error ends the command with one line ``lmict: error: <Name>: <what, where, what to do>`` on
stderr and exit code 2; an uncertified design in ``design`` exits 3; Monte-Carlo violations exit 4.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from ..symbolic.errors import LmictError
from .commands import cmd_bench, cmd_design, cmd_generate, cmd_model, cmd_plants, cmd_sector, cmd_simulate, cmd_verify
from .demo import cmd_demo
from .options import MAX_CALLS, MAX_GRID, MAX_T_FINAL, MAX_TRAJECTORIES, SAMPLE_RATE_RANGE, add_problem_options, checked

CONVENTIONS = """conventions:
  PLANT       a library name (see 'lmict plants') or path/to/file.py:function returning a Plant or a
              DesignProblem
  error state ebar = -Pi x: the commanded coordinates first, then the others, then the velocities in
              the same order, sign flipped (ebar = q_d - q with q_d = 0); names e_<q> and de_<q>
  --x0, --box, --output speak of ebar; --x0-plant and the generated C use x = [q; dq] in the plant's
              own coordinate order
exit codes: 0 done, 2 an lmict error (one line on stderr), 3 design not certified, 4 Monte-Carlo
  violations, 130 interrupted"""


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line and exit code 2 (as argparse), with the program's name."""

    def error(self, message: str):  # noqa: D102
        self.exit(2, f"lmict: error: CommandLineError: {message} (see '{self.prog} --help')\n")


def _plant_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("plant", metavar="PLANT", help="library name (lmict plants) or path/to/file.py:function")


def _force(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true", help="overwrite output files that lmict did not write")


def _json(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--json", metavar="FILE", help=f"write {what} as JSON to FILE")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="lmict", formatter_class=argparse.RawDescriptionHelpFormatter,
                     description="LMI computed-torque control of underactuated manipulators: model, certified "
                                 "design, simulation, C code.", epilog=CONVENTIONS)
    parser.add_argument("-v", "--verbose", action="store_true", help="log what each stage does")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
    _model_commands(sub)
    _simulation_commands(sub)
    _code_commands(sub)
    return parser


def _model_commands(sub) -> None:
    sub.add_parser("plants", help="list the plant library and the problems it suggests")

    p = sub.add_parser("model", help="print M, N, the blocks of (8) and the maps (9)-(10)")
    _plant_arg(p)
    add_problem_options(p)

    p = sub.add_parser("sector", help="sector model, rigorous bounds and polytope")
    _plant_arg(p)
    add_problem_options(p)
    _json(p, "the sector model, its bounds and vertices")
    _force(p)

    p = sub.add_parser("design", help="certified PDC design by LMIs (12)-(13)")
    _plant_arg(p)
    add_problem_options(p)
    _json(p, "the design (the file that simulate/verify/generate --design read)")
    _force(p)


def _simulation_commands(sub) -> None:

    p = sub.add_parser("simulate", help="closed-loop simulation of the true plant")
    _plant_arg(p)
    p.add_argument("--design", metavar="FILE", help="a saved design JSON for PLANT (else designed now)")
    add_problem_options(p)
    p.add_argument("--scenario", choices=["suggested", "default"], default="suggested",
                   help="suggested: the library's run (the paper's Section 4 for the cart-pole); default: from "
                        "the design's x0, or 90%% of the certified ellipsoid along the first coordinate")
    p.add_argument("--x0-plant", dest="x0_plant", metavar="Q1,...,DQ1,...",
                   help="start from this plant state x = [q; dq] (the plant's coordinate order)")
    p.add_argument("--t-final", type=checked(float, "--t-final", 0.0, MAX_T_FINAL, lo_open=True), dest="t_final",
                   help="simulated time [s] (default: the scenario's)")
    p.add_argument("--sample-rate", type=checked(float, "--sample-rate", *SAMPLE_RATE_RANGE), dest="sample_rate",
                   help="zero-order hold at this rate [Hz] (sampled-data loop); default continuous time")
    p.add_argument("--actuator", choices=["ideal", "voltage", "motor"],
                   help="ideal torque, the paper's v = -tau/9.6 interface, or the paper's DC motor")
    p.add_argument("--no-saturation", action="store_true", dest="no_saturation",
                   help="do not clip the torque at tau_max")
    p.add_argument("--plot", metavar="DIR", help="folder for the figures (Figs 2-6, V(t), ellipsoid)")
    _json(p, "the trajectory")
    _force(p)

    p = sub.add_parser("verify", help="Monte-Carlo check of the certificate on the true plant")
    _plant_arg(p)
    p.add_argument("--design", metavar="FILE", help="a saved design JSON for PLANT (else designed now)")
    add_problem_options(p)
    p.add_argument("-n", type=checked(int, "-n", 1, MAX_TRAJECTORIES), default=1000,
                   help="number of trajectories (half start on the ellipsoid's boundary)")
    p.add_argument("--t-final", type=checked(float, "--t-final", 0.0, MAX_T_FINAL, lo_open=True), default=5.0,
                   dest="t_final", help="simulated time per trajectory [s]")
    p.add_argument("--seed", type=checked(int, "--seed", 0, 2**32 - 1), default=0, help="random seed (>= 0)")
    p.add_argument("--plot", metavar="DIR", help="folder for the stabilized-region plot")
    p.add_argument("--grid", type=checked(int, "--grid", 2, MAX_GRID), default=41,
                   help="grid size of the stabilized-region estimate (with --plot)")
    p.add_argument("--c", action="store_true", help="close the loop with the generated C controller (compiled now)")
    _json(p, "the Monte-Carlo report")
    _force(p)


def _code_commands(sub) -> None:

    p = sub.add_parser("generate", help="generate the C controller and its design JSON")
    _plant_arg(p)
    p.add_argument("--design", metavar="FILE", help="a saved design JSON for PLANT (else designed now)")
    add_problem_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created; lmict writes only there)")
    p.add_argument("--precision", choices=["double", "single"], default="double", help="floating type of the C")
    p.add_argument("--allow-uncertified", action="store_true", dest="allow_uncertified",
                   help="generate an uncertified design (the files then claim no guarantee)")
    p.add_argument("--embedded", action="store_true",
                   help="measure the law on QEMU's Cortex-M4F and M7 boards and quote the worst case in the header "
                        "(needs arm-none-eabi-gcc, newlib, qemu-system-arm)")
    _force(p)

    p = sub.add_parser("bench", help="latency of the generated C against baselines")
    _plant_arg(p)
    p.add_argument("--design", metavar="FILE", help="a saved design JSON for PLANT (else designed now)")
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

    p = sub.add_parser("demo", help="the paper's cart-pole end to end (everything in --out)")
    p.add_argument("--out", default="out", metavar="DIR", help="output folder")
    p.add_argument("--mc", type=checked(int, "--mc", 1, MAX_TRAJECTORIES), default=300,
                   help="Monte-Carlo trajectories")
    p.add_argument("--calls", type=checked(int, "--calls", 1000, MAX_CALLS), default=1_000_000,
                   help="timed calls of the C benchmark")
    p.add_argument("--grid", type=checked(int, "--grid", 2, MAX_GRID), default=21,
                   help="grid size of the stabilized-region estimate")
    _force(p)


HANDLERS = {"plants": cmd_plants, "model": cmd_model, "sector": cmd_sector, "design": cmd_design,
            "simulate": cmd_simulate, "verify": cmd_verify, "generate": cmd_generate, "bench": cmd_bench,
            "demo": cmd_demo}


def main(argv: Sequence[str] | None = None) -> int:
    """Parse and dispatch; lmict errors become one readable line and exit code 2."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as done:           # --help, or a usage error already printed as one line
        return int(done.code or 0) if not isinstance(done.code, str) else 2
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return HANDLERS[args.command](args)
    except LmictError as err:
        print(f"lmict: error: {type(err).__name__}: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lmict: interrupted", file=sys.stderr)
        return 130


__all__ = ["CONVENTIONS", "build_parser", "main"]
