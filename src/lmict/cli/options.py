"""Command-line options: checked value types, and the design problem they describe.

Every option is validated at parse time or before any long work starts: a value out of range is a
:class:`~lmict.symbolic.errors.CommandLineError` naming the option, its value and what to give instead.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable, Sequence

from ..symbolic.errors import BoxError, CommandLineError
from ..symbolic.library.paper import MotorModel
from ..symbolic.problem.definition import DesignProblem, Split
from ..symbolic.problem.spec import MODES, OBJECTIVES, RELAXATIONS, OutputSpec
from ..symbolic.sector.inversion import Inversion, partial_inversion

#: limits of the options (beyond them a run would not end, or nothing physical is meant)
MAX_TRAJECTORIES = 100_000
MAX_GRID = 401
MAX_T_FINAL = 1e4
SAMPLE_RATE_RANGE = (1.0, 1e6)
MAX_CALLS = 10**9


class _Checked:
    """An argparse ``type`` that checks a number's range and says so by name."""

    def __init__(self, kind: Callable, what: str, lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False) -> None:
        self.kind, self.what, self.lo, self.hi, self.lo_open = kind, what, lo, hi, lo_open
        self.__name__ = what

    def __call__(self, text: str):
        try:
            v = self.kind(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"{self.what} must be {'an integer' if self.kind is int else 'a number'}, "
                                             f"not {text!r}") from None
        if isinstance(v, float) and not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{self.what} = {text!r} must be finite")
        if self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo)):
            raise argparse.ArgumentTypeError(f"{self.what} = {text} must be {'>' if self.lo_open else '>='} "
                                             f"{self.lo:g}")
        if self.hi is not None and v > self.hi:
            raise argparse.ArgumentTypeError(f"{self.what} = {text} must be <= {self.hi:g}")
        return v


def _gravity(text: str) -> tuple[float, float, float]:
    """--gravity GX,GY,GZ: three finite numbers of at most 1e3 m/s^2."""
    parts = text.split(",")
    try:
        g = tuple(float(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--gravity {text!r}: write three numbers GX,GY,GZ, e.g. 0,0,-9.81") from None
    if len(g) != 3 or not all(math.isfinite(v) and abs(v) <= 1e3 for v in g):
        raise argparse.ArgumentTypeError(f"--gravity {text!r}: write three finite numbers GX,GY,GZ (|g| <= 1e3), "
                                         "e.g. 0,0,-9.81")
    return g  # type: ignore[return-value]


def checked(kind: Callable, what: str, lo: float | None = None, hi: float | None = None,
            lo_open: bool = False) -> _Checked:
    """An argparse ``type=`` that converts with ``kind`` and refuses a value out of range, naming the option.

    Parameters
    ----------
    kind : callable
        ``int`` or ``float``: the conversion of the option's text.
    what : str
        The option's name as the user typed it (``--t-final``), quoted in the message.
    lo : float, optional
        The smallest value accepted; None: no lower bound.
    hi : float, optional
        The largest value accepted; None: no upper bound.
    lo_open : bool, optional
        Refuse ``lo`` itself (a positive quantity: ``--tau-max``, ``--t-final``).

    Returns
    -------
    _Checked
        The checker; a bad value is an :class:`argparse.ArgumentTypeError` (one line, exit code 2): not a
        number, not finite, or out of [lo, hi].
    """
    return _Checked(kind, what, lo, hi, lo_open)


# ------------------------------------------------------------------------------------------ parsing
PAPER_BLOCKS = ("e1", "e2", "de1", "de2")


def state_name(name: str, names: Sequence[str]) -> str:
    """Accept the paper's block names e1, e2, de1, de2 for a 2-DOF plant's error coordinates.

    Parameters
    ----------
    name : str
        A name the user typed.
    names : sequence of str
        The error-state names of the problem, in order (:func:`state_names_of`).

    Returns
    -------
    str
        The error-state name the paper's block name stands for (4 states only), else ``name`` unchanged
        (the caller checks that it is known).
    """
    if name not in names and len(names) == 4 and name in PAPER_BLOCKS:
        return names[PAPER_BLOCKS.index(name)]
    return name


def parse_box(specs: Sequence[str], names: Sequence[str], what: str = "box spec",
              kind: str = "an error-state coordinate") -> dict[str, tuple[float, float]]:
    """``NAME:HALF`` (half-width > 0) or ``NAME:LO:HI`` -> {name: (lo, hi)}; names checked.

    Parameters
    ----------
    specs : sequence of str
        The option's values, one entry each.
    names : sequence of str
        The names an entry may use (error-state names, or a reference's symbols for ``track --range``).
    what : str, optional
        The option, quoted in a message (``--box-limit``).
    kind : str, optional
        What a name must be, quoted in a message.

    Returns
    -------
    dict of str to (float, float)
        Name -> (lower, upper) in the coordinate's units; a later entry for the same name replaces an
        earlier one.

    Raises
    ------
    BoxError
        When an entry is not ``NAME:HALF`` or ``NAME:LO:HI`` with numbers, a half-width is not positive,
        or a name is unknown.
    """
    out: dict[str, tuple[float, float]] = {}
    for s in specs:
        parts = s.split(":")
        try:
            vals = [float(v) for v in parts[1:]]
        except ValueError:
            vals = []
        if len(parts) not in (2, 3) or len(vals) != len(parts) - 1:
            raise BoxError(f"{what} {s!r}: write NAME:HALFWIDTH or NAME:LOWER:UPPER")
        if len(vals) == 1:
            if not vals[0] > 0:
                raise BoxError(f"{what} {s!r}: the half-width must be positive (write NAME:LO:HI for an "
                               "asymmetric one)")
            pair = (-vals[0], vals[0])
        else:
            pair = (vals[0], vals[1])
        nm = state_name(parts[0], names)
        if nm not in names:
            raise BoxError(f"{what} {s!r}: {parts[0]!r} is not {kind}; use {list(names)}")
        out[nm] = pair
    return out


def parse_outputs(specs: Sequence[str], names: Sequence[str]) -> tuple[OutputSpec, ...]:
    """``--output NAME:BOUND`` -> the constrained outputs :math:`|\\bar e_{NAME}| \\le` BOUND of the design.

    Parameters
    ----------
    specs : sequence of str
        The option's values.
    names : sequence of str
        The error-state names of the problem, in order (:func:`state_names_of`).

    Returns
    -------
    tuple of OutputSpec
        One per entry: C the unit row of that coordinate, the bound in its units.

    Raises
    ------
    CommandLineError
        When an entry is not ``NAME:BOUND`` with a number, or the name is not an error-state coordinate.
    """
    outs = []
    for s in specs:
        try:
            nm, val = s.rsplit(":", 1)
            bound = float(val)
        except ValueError:
            raise CommandLineError(f"--output {s!r}: write NAME:BOUND, e.g. e_x:0.4") from None
        nm = state_name(nm, names)
        if nm not in names:
            raise CommandLineError(f"--output {s!r}: {nm!r} is not an error-state coordinate {list(names)}")
        outs.append(OutputSpec((tuple(1.0 if n == nm else 0.0 for n in names),), bound))
    return tuple(outs)


def parse_vector(text: str, names: Sequence[str], option: str) -> tuple[float, ...]:
    """``a,b,c,d`` -> finite floats, one per name.

    Parameters
    ----------
    text : str
        The option's value, comma-separated.
    names : sequence of str
        The coordinates in order (their count is the length required).
    option : str
        The option, quoted in a message (``--x0``, ``--x0-plant``).

    Returns
    -------
    tuple of float
        The numbers, in the order of ``names``.

    Raises
    ------
    CommandLineError
        When an entry is not a number, the count differs from ``len(names)``, or an entry is not finite.
    """
    try:
        v = tuple(float(s) for s in text.split(","))
    except ValueError:
        example = ",".join(["-0.1"] + ["0"] * (len(names) - 1))
        raise CommandLineError(f"{option} {text!r}: give {len(names)} comma-separated numbers in the order "
                               f"{list(names)}, e.g. {option} {example}") from None
    if len(v) != len(names):
        raise CommandLineError(f"{option} has {len(v)} entries; give {len(names)} in the order {list(names)}")
    if not all(math.isfinite(x) for x in v):
        raise CommandLineError(f"{option} {text!r} has non-finite entries")
    return v


#: a number or a comma-separated list of numbers with a leading minus (``-0.01,0,0,0``, ``-1e-3``): an option's
#: value, not an option (argparse alone takes only ``-1`` and ``-.5`` for values)
NEGATIVE_VALUES = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(,[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)*$")


def accept_negative_values(p: argparse.ArgumentParser) -> None:
    """Let ``--x0 -0.01,0,0,0`` (and any option value that is a negative number or a list starting with one) be
    read as the option's value instead of an unknown option: argparse's test for a negative number, widened to
    comma-separated lists and exponents.  No option of lmict looks like a negative number, so none is shadowed.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser, changed in place.
    """
    p._negative_number_matcher = NEGATIVE_VALUES


def add_problem_options(p: argparse.ArgumentParser) -> None:
    """Options that change the design problem (shared by every command that designs).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser, changed in place.
    """
    accept_negative_values(p)
    g = p.add_argument_group("design problem")
    g.add_argument("--mode", choices=MODES, default="certified",
                   help="certified: mu derived from tau_max and the ellipsoid held in the box (default); "
                        "paper: the paper's LMI problem as printed (for the cart-pole: Table 2 and mu = 21.6009)")
    g.add_argument("--equilibrium", action="append", metavar="JOINT=VALUE",
                   help="design about this posture instead of q = 0, e.g. --equilibrium shoulder=pi (repeatable; "
                        "values pi, -pi/2, 3*pi/4 or numbers; checked to be an equilibrium; the box is then on "
                        "e = x* - x)")
    g.add_argument("--gravity", type=_gravity, metavar="GX,GY,GZ",
                   help="gravity of a robot.urdf PLANT in its world frame, m/s^2 (default 0,0,-9.81)")
    g.add_argument("--commanded", action="append", metavar="COORD",
                   help="a commanded coordinate q1 (repeatable; default: the library's choice, or collocated)")
    g.add_argument("--actuated", action="append", metavar="COORD",
                   help="an actuated row used by the design (repeatable; default: every actuated row); for a "
                        "robot.urdf PLANT the driven joints (required)")
    g.add_argument("--box", action="append", metavar="NAME:HALF|NAME:LO:HI",
                   help="box entry on the error state, e.g. e_theta:0.2 or de_x:-5:5 (repeatable; merged over "
                        "the default box)")
    g.add_argument("--box-limit", action="append", metavar="NAME:HALF|NAME:LO:HI", dest="box_limit",
                   help="with --objective volume: a limit the searched box may not leave, e.g. e_x:0.4 (repeatable)")
    g.add_argument("--factorization", metavar="auto|paper|FILE.py:FUNC",
                   help="the sector model: automatic (default), the paper's Table 2 (its cart-pole split only), "
                        "or your function(inversion) -> UserFactorization")
    g.add_argument("--alpha", type=checked(float, "--alpha", 0.0, 1e4), help="decay rate alpha (Remark 3), 1/s")
    g.add_argument("--tau-max", type=checked(float, "--tau-max", 0.0, 1e9, lo_open=True), nargs="+", dest="tau_max",
                   metavar="TAU", help="actuator limit, one for all or one per actuator (N or N m)")
    g.add_argument("--mu", type=checked(float, "--mu", 0.0, 1e9, lo_open=True),
                   help="bound on u: used as is in paper mode; in certified mode only a smaller one than the mu "
                        "derived from --tau-max (a larger one, or one without --tau-max, is refused)")
    g.add_argument("--x0", metavar="E1,E2,...",
                   help="initial error state the certified ellipsoid must contain, in the error-state order "
                        "(commanded coordinates first; ebar = -Pi x), or 'none', e.g. --x0 -0.1,0.1,0,0 "
                        "(simulate and report also start the run there)")
    g.add_argument("--output", action="append", metavar="NAME:BOUND",
                   help="constrained output |e_NAME| <= BOUND, e.g. e_x:0.4 (repeatable)")
    g.add_argument("--objective", choices=OBJECTIVES, help="what the LMI solve optimizes (default feasibility)")
    g.add_argument("--relaxation", choices=RELAXATIONS, help="relaxation of the PDC stability condition (12)")
    g.add_argument("--uncertain", action="append", metavar="NAME:LO:HI|NAME:+-PCT%",
                   help="a parameter whose true value lies in [LO, HI] (or nominal +- PCT %%), e.g. m_p:0.16:0.24 or "
                        "m_p:+-20%% (repeatable): the law computes with the nominal value and every claim is proved "
                        "for every true value in the intervals (a robust certificate)")


def add_scenario_options(p: argparse.ArgumentParser) -> None:
    """The simulated run: its start, horizon, sampling and actuator (simulate, report).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser, changed in place.
    """
    accept_negative_values(p)
    p.add_argument("--scenario", choices=["suggested", "default"], default="suggested",
                   help="suggested: the library's run (the paper's Section 4 for the cart-pole); default: from "
                        "the design's x0, else 90%% of the way to the certified ellipsoid's boundary along the "
                        "first error coordinate (--x0 / --x0-plant override both)")
    p.add_argument("--x0-plant", dest="x0_plant", metavar="Q1,...,DQ1,...",
                   help="start from this plant state x = [q; dq] in the plant's coordinate order and units "
                        "(e.g. --x0-plant -0.1,0,0,0; about an --equilibrium, as the robot reports it, e.g. "
                        "3.0,0,0,0 for a shoulder at pi); --x0 gives the start as an error state")
    p.add_argument("--t-final", type=checked(float, "--t-final", 0.0, MAX_T_FINAL, lo_open=True), dest="t_final",
                   help="simulated time [s] (default: the scenario's; 10 s for the default scenario)")
    p.add_argument("--sample-rate", type=checked(float, "--sample-rate", *SAMPLE_RATE_RANGE), dest="sample_rate",
                   help="zero-order hold at this rate [Hz] (sampled-data loop); default continuous time")
    p.add_argument("--actuator", choices=["ideal", "voltage", "motor"],
                   help="ideal torque, the paper's v = -tau/9.6 interface, or the paper's DC motor (default: the "
                        "scenario's)")
    p.add_argument("--no-saturation", action="store_true", dest="no_saturation",
                   help="do not clip the torque at tau_max")


def parse_equilibrium(items: Sequence[str], joints: Sequence[str]) -> dict[str, str]:
    """``["shoulder=pi", ...]`` -> ``{"shoulder": "pi"}`` (each joint once, known; the values are read by
    :func:`lmict.symbolic.model.equilibrium.parse_value`, a grammar, never evaluated).

    Parameters
    ----------
    items : sequence of str
        The ``--equilibrium`` values, ``JOINT=VALUE`` each.
    joints : sequence of str
        The plant's joint (coordinate) names.

    Returns
    -------
    dict of str to str
        Joint -> the value's text (``"pi"``, ``"-pi/2"``, ``"0.3"``), unparsed.

    Raises
    ------
    CommandLineError
        When an item is not ``JOINT=VALUE``, names an unknown joint, or names a joint twice.
    """
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not value.strip():
            raise CommandLineError(f"--equilibrium {item!r}: write JOINT=VALUE, e.g. --equilibrium {joints[0]}=pi")
        if name not in joints:
            raise CommandLineError(f"--equilibrium {item!r}: unknown joint {name!r}; the joints are {list(joints)}")
        if name in out:
            raise CommandLineError(f"--equilibrium names {name!r} twice")
        out[name] = value.strip()
    return out


def state_names_of(problem: DesignProblem) -> tuple[str, ...]:
    """The error-state names of a problem, in order (commanded coordinates first).

    Parameters
    ----------
    problem : DesignProblem
        The problem; its plant and split fix the order.

    Returns
    -------
    tuple of str
        ``e_<q>`` for the commanded, then the other coordinates, then ``de_<q>`` in the same order.
    """
    return inversion_of(problem).state_names


def inversion_of(problem: DesignProblem) -> Inversion:
    """The partial inversion of the problem's plant for its split
    (:func:`lmict.symbolic.sector.inversion.partial_inversion`).

    Parameters
    ----------
    problem : DesignProblem
        The problem.

    Returns
    -------
    Inversion
        The inversion; its permutation :math:`\\Pi` orders the error state :math:`\\bar e = -\\Pi x`.
    """
    return partial_inversion(problem.plant, problem.split)


def apply_problem_options(problem: DesignProblem, args: argparse.Namespace) -> DesignProblem:
    """The problem with the command-line changes applied (split first: it fixes the state order).

    Parameters
    ----------
    problem : DesignProblem
        The problem the plant argument names (:func:`lmict.symbolic.pipeline.resolve`).
    args : argparse.Namespace
        The parsed command line; an option absent from it (another subcommand's) or None is not applied.

    Returns
    -------
    DesignProblem
        ``problem`` itself when nothing changes, else a new problem with the equilibrium (given, or that of
        the ``--design`` file), the split, the box and its limits, the factorization, the spec entries
        (mode, alpha, mu, objective, relaxation, tau_max, x0, outputs) and the parameter intervals.
    """
    from ..symbolic.pipeline import load_factorization

    if getattr(args, "equilibrium", None):
        problem = problem.replace(equilibrium=parse_equilibrium(args.equilibrium, problem.plant.names))
    elif isinstance(getattr(args, "design", None), str) and not problem.plant.equilibrium:
        # a design about an equilibrium: its plant is shifted before anything is built on it (at q = 0 the
        # inversion may not even exist); its model hash is checked on loading as always
        from ..symbolic.files.designfile import saved_equilibrium

        eq = saved_equilibrium(args.design)
        if eq:
            problem = problem.replace(equilibrium=eq)
    if getattr(args, "commanded", None) or getattr(args, "actuated", None):
        split = Split(tuple(args.commanded) if args.commanded else problem.split.commanded,
                      tuple(args.actuated) if args.actuated else problem.split.actuated)
        problem = problem.replace(split=split)
    names = state_names_of(problem)
    changes: dict = {}
    if getattr(args, "box", None):
        changes["box"] = {**problem.box, **parse_box(args.box, names)}
    if getattr(args, "box_limit", None):
        changes["box_limits"] = {**problem.box_limits, **parse_box(args.box_limit, names, "--box-limit")}
    fact = getattr(args, "factorization", None)
    if fact:
        if fact in ("auto", "paper"):
            changes.update(factorization=fact, factorization_ref="")
        else:
            changes.update(factorization=load_factorization(fact), factorization_ref=fact)
    spec: dict = {}
    if getattr(args, "mode", None) and args.mode != problem.spec.mode:
        spec["mode"] = args.mode
    for key in ("alpha", "mu", "objective", "relaxation"):
        if getattr(args, key, None) is not None:
            spec[key] = getattr(args, key)
    if getattr(args, "tau_max", None):
        spec["tau_max"] = tuple(args.tau_max)
    if getattr(args, "x0", None) is not None:
        spec["x0"] = None if args.x0 == "none" else parse_vector(args.x0, names, "--x0")
    if getattr(args, "output", None):
        spec["outputs"] = parse_outputs(args.output, names)
    if spec:
        changes["spec"] = spec
    if getattr(args, "uncertain", None):        # robust certificate (lmict.symbolic.robust.synthesis)
        from ..symbolic.problem.uncertain import normalize_uncertain

        changes["uncertain"] = {**(problem.uncertain or {}), **normalize_uncertain(args.uncertain, problem.plant)}
    return problem.replace(**changes) if changes else problem


def run_options(args: argparse.Namespace, scenario_actuator: str) -> dict:
    """The options of :func:`~lmict.symbolic.evaluate.simulation.run_scenario` that ``simulate`` and ``report``
    take from the command line: the sample rate, the actuator, saturation, and the paper's DC motor
    (:class:`~lmict.symbolic.library.paper.MotorModel`) whenever the run's actuator is the motor, the option's
    or the scenario's own.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``sample_rate``, ``actuator`` (None: the scenario's) and ``no_saturation``.
    scenario_actuator : str
        The scenario's actuator, used when ``--actuator`` is not given.

    Returns
    -------
    dict
        Keyword options for ``run_scenario``.
    """
    opts: dict = {"sample_rate": args.sample_rate}
    if args.actuator:
        opts["actuator"] = args.actuator
    if (args.actuator or scenario_actuator) == "motor":
        opts["motor"] = MotorModel()
    if args.no_saturation:
        opts["saturate"] = False
    return opts

