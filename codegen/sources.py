"""Controller -> the generated folder: a pure :func:`render` of a :class:`CSpec` through one Jinja environment.

:func:`make_spec` is the only step that touches CasADi: it reads the law ``x -> (tau, V, w)`` into a
straight-line program (:mod:`lmict.symbolic.machine.program`), checks the program's non-finite contract and
emits its C statements.  :func:`render` is a pure function of the spec (templates in
``codegen/templates``, named after the files they make) and :func:`write_tree` is the only one that
writes files.

The files, for a plant ``<name>``:

* ``<name>.c``, ``<name>.h`` - the law and its API (the API table :data:`~lmict.codegen.api.API`);
* ``<name>.py`` - a ctypes wrapper needing only numpy and a C compiler, bound from the same table;
* ``Makefile`` - static and shared library with strict warnings;
* ``README.md`` - index tables in the user's names and units, the certified region, what is claimed.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field
from importlib.metadata import version
from pathlib import Path
from typing import Any

import casadi as ca
import jinja2
import numpy as np

from ..symbolic.base.output import OutputDir
from ..symbolic.design.certificate import Certificate
from ..symbolic.design.controller import Controller
from ..symbolic.errors import CodegenError
from ..symbolic.files.savefile import design_hash
from ..symbolic.machine.errorrules import trig_error
from ..symbolic.machine.floating import law_program
from ..symbolic.machine.libtrig import CONSTANTS, horner_c
from ..symbolic.machine.program import Program, single_program
from ..symbolic.machine.rounding import measured_difference, single_precision_bound
from ..symbolic.model.equilibrium import shifted_threshold
from .api import API, api_table, c_declaration
from .ctext import CText, c_comment, c_float, c_identifier, c_real, emit_c
from .states import box_states

#: quoted in every generated file: lmict's version (pyproject.toml's, through the installed metadata)
GENERATOR_VERSION = f"lmict-codegen {version('lmict')}"
TEMPLATE_DIR = Path(__file__).parent / "templates"
PRECISIONS = {"double": "double", "single": "float"}
#: harness files carry a '-', which no plant prefix (a C identifier) contains: no name collides with them
BENCH_FILE = "lmict-bench.c"
#: the status type by the highest status bit it must hold (2 * NX): int up to bit 30, long long up to 62
STATUS_TYPES = ((30, "int", 4), (62, "long long", 8))
#: the warnings the generated Makefile and lmict's own builds use
STRICT_WARNINGS = ("-Wall", "-Wextra", "-Werror", "-pedantic", "-Wshadow", "-Wstrict-prototypes",
                   "-Wmissing-prototypes", "-Wundef", "-Wdouble-promotion", "-Wfloat-conversion")


def _round_dir(v: float, up: bool) -> float:
    """The float32 nearest to v on the side ``up`` (v itself when it is a float)."""
    f = np.float32(v)
    if float(f) == v or math.isinf(v):
        return float(f)
    if (float(f) < v) == up:
        f = np.nextafter(f, np.float32(np.inf if up else -np.inf))
    return float(f)


# ------------------------------------------------------------------------------------------- the spec
@dataclass(frozen=True)
class StatusBit:
    """One status bit and the branch-free C test of it on the plant state."""

    bit: int
    what: str  # for the documentation
    c: str  # C expression of 0 or 1 (a *_bits value)


@dataclass(frozen=True)
class CSpec:
    """Everything the templates need, as plain data (the input of :func:`render`)."""

    name: str
    plant: str
    precision: str
    real: str
    nq: int
    nx: int
    nu: int
    r: int
    x_names: tuple[str, ...]
    x_units: tuple[str, ...]
    tau_names: tuple[str, ...]
    tau_units: tuple[str, ...]
    ebar_names: tuple[str, ...]
    ebar_units: tuple[str, ...]
    perm: tuple[int, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    P: tuple[tuple[float, ...], ...]
    F: tuple[tuple[tuple[float, ...], ...], ...]
    z: tuple[dict, ...]  # name, expression, lower, upper
    tau_max: tuple[float, ...] | None
    tau_limit_guaranteed: bool
    mode: str
    certified: bool
    notes: tuple[str, ...]
    ellipsoid_bit: int
    status_type: str
    status_size: int
    status_bits: tuple[StatusBit, ...]
    sha256: str
    generator: str
    casadi_version: str
    body: CText
    watched: tuple[str, ...]
    op_counts: dict
    trig: dict
    params: tuple[tuple[str, float], ...] = ()
    precision_bound: dict | None = None
    timing: dict | None = None
    #: the sampled-data certificate of the design (h_star [s], sample_period, gamma, certified), if any
    sampled: dict | None = None
    #: x* per state as the user wrote it ("pi", "0", ...) when the design is about an equilibrium (else ()):
    #: the C takes the state as the robot reports it, ebar = Pi (x* - x)
    x_star: tuple[str, ...] = ()
    #: the torque box |tau| <= tau_max is proved over (the design's text of it; "" when it is the whole box)
    torque_box: str = ""
    #: the parameter intervals of a robust certificate ("" for an exact-model design: lmict.symbolic.robust.synthesis)
    uncertain: str = ""
    extra: dict = field(default_factory=dict)
    #: what the law does: "regulation" (``<plant>_control(x)``, :func:`make_spec`) or "tracking"
    #: (``<plant>_track(x, xd, ddqd)``, :func:`lmict.codegen.tracking.make_track_spec`, its reference data in
    #: ``extra``); :func:`render` renders either
    kind: str = "regulation"

    @property
    def macro(self) -> str:
        """The upper-case prefix of the header's macros (``CARTPOLE_NX``, ``CARTPOLE_STATUS_ELLIPSOID_BIT``)."""
        return self.name.upper()


def design_sha256(ctrl: Controller) -> str:
    """sha256 of the canonical JSON of the controller's design (:func:`lmict.symbolic.files.savefile.design_hash`).

    Parameters
    ----------
    ctrl : Controller
        The designed controller; its ``design`` is hashed.

    Returns
    -------
    str
        64 lower-case hexadecimal digits, the hash the generated code quotes by default.
    """
    return design_hash(ctrl.design)


def _double_claim(ctrl) -> dict | None:
    """The certificate's proved rounding of the double law (:mod:`lmict.symbolic.machine.floating`), for the header."""
    claim = ctrl.design.certificate.rounding
    if claim is None:
        return {"tau": None, "method": "not analysed for this design"}
    return {"tau": None if claim.tau is None else list(claim.tau), "V": claim.V, "ultimate": claim.ultimate,
            "ok": claim.ok, "reason": claim.reason, "method": claim.method}


def single_precision_report(ctrl: Controller, prog: Program, n: int = 100_000, seed: int = 0) -> dict:
    """The rigorous bound of :func:`lmict.symbolic.machine.rounding.single_precision_bound` and, beside it, the
    largest difference measured at ``n`` states drawn uniformly from the box (fixed seed), for the text.

    Parameters
    ----------
    ctrl : Controller
        The designed controller: its box bounds the law's inputs.
    prog : Program
        The double-precision law (:func:`lmict.symbolic.machine.floating.law_program`); the single-precision
        one is derived from it.
    n : int, optional
        Number of states of the measurement (:func:`lmict.codegen.states.box_states`).
    seed : int, optional
        Seed of those states.

    Returns
    -------
    dict
        The bound's keys (``"tau"``: bound per actuator of |tau_single - tau_double| in the actuators' force
        units, or None when not bounded; ``"V"``; ``"boxes"``; ``"method"``) and the measurement's
        (``"measured_tau"``, ``"measured_V"``, ``"measured_n"``).
    """
    return single_precision_bound(prog, ctrl) | measured_difference(prog, box_states(ctrl, n, seed=seed))


def status_type_for(ellipsoid_bit: int) -> tuple[str, int]:
    """The C status type (and its size) that holds bits up to ``ellipsoid_bit``.

    Parameters
    ----------
    ellipsoid_bit : int
        The highest status bit, 2 NX (bits 0 .. 2 NX - 1 are the box faces, 2 NX is ebar' P ebar > 1).

    Returns
    -------
    tuple of (str, int)
        ``("int", 4)`` up to bit 30, ``("long long", 8)`` up to bit 62 (:data:`STATUS_TYPES`).

    Raises
    ------
    CodegenError
        When the bit does not fit a ``long long`` (more than 31 states).
    """
    for top, ctype, size in STATUS_TYPES:
        if ellipsoid_bit <= top:
            return ctype, size
    raise CodegenError(f"the status needs bit {ellipsoid_bit} (2 x {ellipsoid_bit // 2} states); lmict's C status is "
                       f"at most a long long (bit {STATUS_TYPES[-1][0]}, 31 states)")


def _status_bits(prefix: str, precision: str, perm, lower, upper, ebit: int, V: str,
                 plant=None) -> tuple[StatusBit, ...]:
    """The status bits as branch-free C on x (ebar = -Pi x), exact comparisons of x with the box:

    * ebar_k < lower_k  <=>  x_p > -lower_k  <=>  the sign of (-lower_k - x_p);
    * ebar_k > upper_k  <=>  x_p < -upper_k  <=>  the sign of (x_p + upper_k).

    In single precision the bound is rounded outward to a float (the largest float <= -lower, the
    smallest >= -upper): for a float x the comparison then equals the one with the double bound.
    About an equilibrium x is the state as the robot reports it and ebar = Pi (x* - x): the bounds are
    q*_p - lower_k and q*_p - upper_k, real numbers (q* = pi is no double), replaced by the largest double
    <= the first and the smallest double >= the second (proved), for which the comparisons of a double x
    are the exact ones (:func:`lmict.symbolic.model.equilibrium.shifted_threshold`).
    """
    width = 64 if precision == "double" else 32
    shift = width - 1
    bits_of = f"{prefix}_bits_of"
    out = []
    for k, p in enumerate(perm):
        lo, hi = float(lower[k]), float(upper[k])
        moved = plant is not None and p < plant.n and bool(plant.equilibrium) and plant.equilibrium[p] != 0
        if math.isfinite(lo):
            a = shifted_threshold(plant, p, -lo, up=False) if moved else -lo
            a = _round_dir(a, up=False) if precision == "single" else a
            a = 0.0 if a == 0 else a
            out.append(StatusBit(2 * k, f"ebar[{k}] < {lo!r}",
                                 f"{bits_of}({c_real(a, precision)} - x[{p}]) >> {shift}"))
        if math.isfinite(hi):
            b = shifted_threshold(plant, p, -hi, up=True) if moved else -hi
            b = _round_dir(b, up=True) if precision == "single" else b
            b = 0.0 if b == 0 else b
            d = f"x[{p}] - {c_real(b, precision)}" if b != 0 else f"x[{p}] + {c_real(0.0, precision)}"
            out.append(StatusBit(2 * k + 1, f"ebar[{k}] > {hi!r}", f"{bits_of}({d}) >> {shift}"))
    out.append(StatusBit(ebit, "ebar' P ebar > 1", f"{bits_of}({c_real(1.0, precision)} - {V}) >> {shift}"))
    return tuple(out)


def make_spec(ctrl: Controller, precision: str = "double", name: str | None = None, sha256: str | None = None, *,
              timing: dict | None = None, precision_bound: dict | None = None) -> CSpec:
    """Collect the controller's data and the law's C (the only step that calls CasADi).

    ``name`` overrides the C prefix (default: the plant name); ``sha256`` the quoted design hash
    (default: :func:`design_sha256`, e.g. pass the hash of the saved design file).  ``timing`` is an
    embedded benchmark of this very code (:mod:`lmict.codegen.embedded`), quoted in the header when
    its design and source hashes match; ``precision_bound`` the single-precision error bound
    (:func:`lmict.symbolic.machine.rounding.single_precision_bound`).

    The single-precision law is certified only when its difference from the double law (which the
    certificate covers) is bounded; otherwise the spec is marked uncertified with a note saying why.

    Parameters
    ----------
    ctrl : Controller
        The designed controller (the law x -> (tau, V, w), its box, P, the vertex gains F_i, the plant).
    precision : {"double", "single"}, optional
        The floating type of the C law.
    name : str, optional
        The C prefix; None means the plant's name.  Checked by :func:`c_identifier`.
    sha256 : str, optional
        The design hash to quote; None means :func:`design_sha256` of ``ctrl``.
    timing : dict, optional
        An embedded result's header part (:func:`lmict.codegen.embedded.header_timing`); None quotes no
        timing.
    precision_bound : dict, optional
        In single precision, the bound to quote (saves recomputing it); None computes
        :func:`single_precision_report`.  In double precision None quotes the certificate's proved
        rounding of the double law.

    Returns
    -------
    CSpec
        Everything :func:`render` needs, as plain data.

    Raises
    ------
    CodegenError
        For an unknown precision, a name :func:`c_identifier` refuses, a status that needs more than a
        ``long long`` (:func:`status_type_for`) or an operation with no C form (:func:`~lmict.codegen.ctext.emit_c`).
    """
    if precision not in PRECISIONS:
        raise CodegenError(f"precision {precision!r}: use one of {sorted(PRECISIONS)}")
    real = PRECISIONS[precision]
    prefix = c_identifier(name if name is not None else ctrl.plant.name)
    inv = ctrl.inversion
    d = ctrl.design
    box = ctrl.sector.box
    plant = ctrl.plant
    units = plant.units
    x_names = tuple(plant.state_names)
    tau_names = tuple(plant.names[i] for i in inv.rows_a)
    ebar_names = tuple(inv.state_names)
    prog, precision_bound = _law_and_bound(ctrl, precision, precision_bound)
    body = emit_c(prog, prefix, precision)
    watched = tuple(dict.fromkeys(body.outputs[nm][j] for nm in ("V", "w")
                                  for j in range(len(body.outputs[nm]))))
    watched = tuple(w for w in watched if re.fullmatch(r"t\d+|sc\d+_[sc]", w))
    ebit = ctrl.ellipsoid_bit
    stype, ssize = status_type_for(ebit)
    cert = d.certificate
    certified, notes = _claims(cert, precision, precision_bound)
    tau_ok = bool(certified and d.spec.tau_max is not None and cert.input_limit_guaranteed)
    tk = CONSTANTS[precision]
    return CSpec(
        name=prefix, plant=plant.name, precision=precision, real=real, nq=plant.n, nx=ctrl.nx,
        nu=ctrl.nu, r=len(d.F), x_names=x_names, x_units=tuple(units.of(n) for n in x_names),
        tau_names=tau_names, tau_units=tuple(units.force(n) for n in tau_names),
        ebar_names=ebar_names, ebar_units=tuple(units.of(n) for n in ebar_names),
        perm=tuple(int(p) for p in inv.perm), lower=tuple(float(v) for v in box.lower),
        upper=tuple(float(v) for v in box.upper),
        P=tuple(tuple(float(v) for v in row) for row in np.asarray(d.P)),
        F=tuple(tuple(tuple(float(v) for v in row) for row in np.asarray(F)) for F in d.F),
        z=tuple({"name": b.name, "expression": t, "lower": float(b.lower), "upper": float(b.upper)}
                for b, t in zip(ctrl.polytope.bounds.z, ctrl.polytope.sector.z_texts, strict=True)),
        tau_max=None if d.spec.tau_max is None else tuple(float(t) for t in d.spec.tau_limits(ctrl.nu)),
        tau_limit_guaranteed=tau_ok, mode=d.spec.mode, certified=certified,
        notes=notes, ellipsoid_bit=ebit, status_type=stype, status_size=ssize,
        status_bits=_status_bits(prefix, precision, inv.perm, box.lower, box.upper, ebit, body.outputs["V"][0],
                                 plant),
        sha256=sha256 or design_sha256(ctrl), generator=GENERATOR_VERSION, casadi_version=ca.__version__,
        body=body, watched=watched, op_counts=prog.count(),
        trig={"range": tk.accurate_range, "sin_degree": tk.sin_degree, "cos_degree": tk.cos_degree,
              "error": float(max(trig_error(precision, tk.accurate_range)))},
        params=tuple(sorted((k, float(v)) for k, v in plant.params.items())),
        precision_bound=precision_bound, timing=timing,
        sampled=None if d.sampled is None else {k: d.sampled.to_dict()[k] for k in ("h_star", "sample_period",
                                                                                     "gamma", "certified", "method")},
        x_star=(*plant.equilibrium_text, *("0",) * plant.n) if plant.equilibrium else (),
        torque_box="" if cert.torque_box is None else cert.torque_box.describe(units),
        uncertain=_uncertain_text(d),
    )


def _law_and_bound(ctrl: Controller, precision: str, precision_bound: dict | None) -> tuple[Program, dict | None]:
    """The law's program in the C's precision, and the bound quoted beside it: in single precision the proved
    distance from the double law (computed unless given), in double the certificate's proved rounding."""
    prog = law_program(ctrl)
    if precision == "single":
        if precision_bound is None:
            precision_bound = single_precision_report(ctrl, prog)
        return single_program(prog), precision_bound
    return prog, _double_claim(ctrl) if precision_bound is None else precision_bound


def _claims(cert: Certificate, precision: str, precision_bound: dict | None) -> tuple[bool, tuple[str, ...]]:
    """Whether the C law is certified and the notes it carries: the single-precision law is covered by the
    certificate only through its proved distance from the double law, so an unbounded one is not."""
    unbounded = precision == "single" and not (precision_bound or {}).get("tau")
    certified = bool(cert.certified) and not unbounded
    notes = tuple(str(n) for n in cert.notes) + ((
        "the single-precision law's difference from the double-precision law the certificate covers is not "
        f"bounded ({(precision_bound or {}).get('method', 'no bound')}): generate in double precision "
        "(--precision double) for a certified controller",) if cert.certified and unbounded else ())
    return certified, notes


def _uncertain_text(design) -> str:
    """The parameter intervals a robust certificate covers (:mod:`lmict.symbolic.robust.synthesis`), "" for an
    exact-model design."""
    from ..symbolic.robust.synthesis import robust_of

    rd = robust_of(design)
    return "" if rd is None else rd.params.describe()


# ------------------------------------------------------------------------------------------ rendering
def _py_tuple(values) -> str:
    """A tuple as Python source, one item per line when it would not fit in 100 characters."""
    if values is None:
        return "None"
    text = repr(tuple(values))
    if len(text) <= 100:
        return text
    return "(\n" + "".join(f"    {v!r},\n" for v in values) + ")"


@jinja2.pass_context
def _real_literal_filter(ctx, v: float) -> str:
    """A literal of the spec's floating type (rounded to float in single precision)."""
    return ctx["rl"](v)


def _env() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True, trim_blocks=True,
                             lstrip_blocks=True, autoescape=False)
    env.filters["c"] = c_float
    env.filters["cmt"] = c_comment
    env.filters["g"] = lambda v: f"{float(v):.6g}"
    env.filters["g3"] = lambda v: f"{float(v):.3g}"
    env.filters["unit"] = lambda u: f" [{u}]" if u else ""
    env.filters["py"] = repr
    env.filters["pytuple"] = _py_tuple
    env.filters["rl"] = _real_literal_filter
    env.globals["declaration"] = c_declaration
    env.globals["real_literal"] = c_real
    return env


ENV = _env()


def template_context(spec: CSpec, **extra: Any) -> dict[str, Any]:
    """The jinja2 context of a spec: its fields, the API table, the type helpers, and ``extra``.

    Parameters
    ----------
    spec : CSpec
        The spec whose fields become the template variables.
    **extra : Any
        More variables (``timing``, ``with_reference``, ...), overriding any of the same name.

    Returns
    -------
    dict of str to Any
        The spec's fields and ``macro``, ``api``, ``api_table``, ``fn`` (API by name), ``nz``, the harness file
        name, the strict warnings, the mask type and its sign shift (63 in double, 31 in single), whether
        ``<math.h>`` is needed, ``rl`` (literal of the spec's type) and the sin/cos polynomials.
    """
    ctx = {k: getattr(spec, k) for k in spec.__dataclass_fields__}
    ctx.update(macro=spec.macro, api=API, api_table=api_table(), fn={f.name: f for f in API}, nz=len(spec.z),
               bench_file=BENCH_FILE, strict_warnings=" ".join(STRICT_WARNINGS),
               bits_type="uint64_t" if spec.precision == "double" else "uint32_t",
               sign_shift=63 if spec.precision == "double" else 31,
               uses_math_h=bool(spec.body.libm)
               or any(f in s for s in spec.body.statements for f in ("fabs", "sqrt", "HUGE_VAL")),
               rl=lambda v: c_real(float(v) if spec.precision == "double" else float(np.float32(v)), spec.precision),
               trig_c=CONSTANTS[spec.precision], trig_text=_trig_text(spec.precision), **extra)
    return ctx


def _trig_text(precision: str) -> dict:
    """The two polynomials of :func:`lmict.symbolic.machine.libtrig.sincos` as C text."""
    k = CONSTANTS[precision]
    def lit(c: float) -> str:
        return c_real(c, precision)

    return {"sin": horner_c(k.sin_coeffs, lit), "cos": horner_c(k.cos_coeffs, lit)}


def file_names(spec: CSpec) -> dict[str, str]:
    """Template -> output file name.

    Parameters
    ----------
    spec : CSpec
        The spec; its ``name`` is the C prefix.

    Returns
    -------
    dict of str to str
        ``controller.c.j2`` -> ``<name>.c``, ``controller.h.j2`` -> ``<name>.h``, ``wrapper.py.j2`` ->
        ``<name>.py``, ``Makefile.j2`` -> ``Makefile``, ``README.md.j2`` -> ``README.md``.
    """
    return {"controller.c.j2": f"{spec.name}.c", "controller.h.j2": f"{spec.name}.h",
            "wrapper.py.j2": f"{spec.name}.py", "Makefile.j2": "Makefile", "README.md.j2": "README.md"}


def render(spec: CSpec) -> dict[str, str]:
    """Render the generated folder ``{name: text}`` (pure function of the spec).

    The benchmark's harness and its hand-written baseline are not part of the folder: they are rendered
    by :func:`lmict.codegen.bench.bench_files` (and :func:`lmict.codegen.render` puts the three together).
    An embedded timing in the spec is quoted in the header only when it was measured on this very code:
    its ``c_sha256`` is the sha256 of the rendered ``<name>.c`` and its ``design_sha256`` the spec's.
    A tracking spec (``spec.kind == "tracking"``) renders ``<plant>_track.c``, ``.h`` and ``.py`` instead (a
    ctypes wrapper that needs only numpy and a C compiler).

    Parameters
    ----------
    spec : CSpec
        Everything the templates need, of either kind (:func:`make_spec`,
        :func:`lmict.codegen.tracking.make_track_spec`).

    Returns
    -------
    dict of str to str
        File name -> text: the five files of :func:`file_names` in that order, or the tracking law's three.

    Raises
    ------
    CodegenError
        An unknown kind.
    """
    if spec.kind == "tracking":
        return _render_tracking(spec)
    if spec.kind != "regulation":
        raise CodegenError(f"CSpec.kind {spec.kind!r}: use 'regulation' or 'tracking'")
    c_text = ENV.get_template("controller.c.j2").render(template_context(spec))
    timing = spec.timing
    if timing is not None and (timing.get("c_sha256") != hashlib.sha256(c_text.encode()).hexdigest()
                               or timing.get("design_sha256") != spec.sha256):
        timing = None  # measured on other code: not quoted
    ctx = template_context(spec, timing=timing)
    out = {}
    for t, fname in file_names(spec).items():
        out[fname] = c_text if t == "controller.c.j2" else ENV.get_template(t).render(ctx)
    return out


def status_bound(v: float, up: bool, precision: str) -> float:
    """A bound of a status test as a constant of the precision: in single precision the float on the side
    ``up`` of v, so that for a float operand r, r < v <=> r < c (up) and r > v <=> r > c (down).

    Parameters
    ----------
    v : float
        The bound in double (a box face, a class bound).
    up : bool
        Round up (the bound of a "below" test) or down (of an "above" test).
    precision : {"double", "single"}
        The precision of the C.

    Returns
    -------
    float
        v in double; in single the float next to v on the side ``up`` (v itself when it is a float).
    """
    return _round_dir(v, up) if precision == "single" else v


def track_template_context(spec: CSpec) -> dict[str, Any]:
    """The template context of a tracking spec: :func:`template_context` and the tracking templates' switches.

    Parameters
    ----------
    spec : CSpec
        A spec of kind ``"tracking"``.

    Returns
    -------
    dict
        The context, with ``np_real`` (the wrapper's numpy type), ``inline_sincos`` and ``fp_clamp``.
    """
    return template_context(spec) | {"np_real": "np.float64" if spec.precision == "double" else "np.float32",
                                     "inline_sincos": True, "fp_clamp": True}


def _render_tracking(spec: CSpec) -> dict[str, str]:
    """The tracking law's files ``{<plant>_track.c, .h, .py: text}``."""
    ctx = track_template_context(spec)
    return {f"{spec.name}.c": ENV.get_template("track.c.j2").render(ctx),
            f"{spec.name}.h": ENV.get_template("track.h.j2").render(ctx),
            f"{spec.name}.py": ENV.get_template("track-wrapper.py.j2").render(ctx)}


def write_tree(files: dict[str, str], out_dir: str | Path | OutputDir, *, force: bool = False) -> list[Path]:
    """Write ``{name: text}`` under ``out_dir`` byte for byte, through :class:`~lmict.symbolic.base.output.OutputDir`
    (created if missing; never through a link; only over files lmict wrote, unless ``force``).  Every
    target is checked before the first byte is written.

    Parameters
    ----------
    files : dict of str to str
        File name (no folder part) -> text, as :func:`render` returns.
    out_dir : str, Path or OutputDir
        The folder; a path is opened as an :class:`~lmict.symbolic.base.output.OutputDir`.
    force : bool, optional
        Overwrite files that lmict did not write (ignored when ``out_dir`` is already an ``OutputDir``).

    Returns
    -------
    list of Path
        The files written, in the order of ``files``.
    """
    out = out_dir if isinstance(out_dir, OutputDir) else OutputDir(out_dir, force=force)
    out.check_all(list(files))
    return [out.write(fname, text) for fname, text in files.items()]
