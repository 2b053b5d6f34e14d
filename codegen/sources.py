"""Controller -> C sources: a pure :func:`render` of a :class:`CSpec` through one Jinja environment.

The expression kernel (``tau`` and ``status`` as functions of ``x``) is CasADi's generated C text,
renamed with the plant prefix (``casadi_f0`` -> ``<plant>_kernel``, ``casadi_fabs`` -> ``<plant>_k_fabs``,
``casadi_real`` -> ``<plant>_real``) so that any number of plants link (or even ``#include``) together.
Everything else (API, constants, documentation) comes from the templates in ``codegen/templates``.

:func:`make_spec` is the only place that touches CasADi; :func:`render` is a pure function of the spec
and :func:`write_tree` is the only one that writes files.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import jinja2
import numpy as np

from ..symbolic.designfile import design_hash
from ..symbolic.errors import CodegenError
from ..symbolic.output import OutputDir

GENERATOR_VERSION = "lmict-codegen 0.1.0"
TEMPLATE_DIR = Path(__file__).parent / "templates"
PRECISIONS = {"double": "double", "single": "float"}
#: Documented agreement of ``precision="single"`` with the double-precision law, on the box:
#: ``|tau_f - tau_d| <= SINGLE_RTOL * max(1, |tau_d|)`` (checked by tests/codegen on 10^4 states).
SINGLE_RTOL = 1e-4

C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum extern float
for goto if inline int long register restrict return short signed sizeof static struct switch typedef union
unsigned void volatile while _Bool _Complex _Imaginary""".split())


# --------------------------------------------------------------------------------------- the API table
@dataclass(frozen=True)
class Arg:
    """One C argument; ``kind`` is ``long``, ``real_in``, ``real_out``, ``int_out`` or ``int_array_out``."""

    name: str
    kind: str
    size: str | None = None  # array extent macro suffix (``NX`` -> PLANT_NX) or None for a plain pointer
    doc: str = ""


@dataclass(frozen=True)
class ApiFunction:
    """One exported function: rendered into the header and bound by the ctypes wrapper."""

    name: str  # without the plant prefix
    ret: str  # ``int``, ``void`` or ``const char *``
    args: tuple[Arg, ...]
    doc: str


API: tuple[ApiFunction, ...] = (
    ApiFunction("control", "int", (Arg("x", "real_in", "NX", "plant state [q; dq]"),
                                   Arg("tau", "real_out", "NU",
                                       "generalized forces on the actuated coordinates")),
                "One control step. Returns 0 inside the certified region (box and ellipsoid), a positive\n"
                "status bit mask outside (tau still computed, memberships clamped), and -1 when x has a\n"
                "NaN or infinite entry (then tau = 0). Reentrant: no heap, no globals, no branches on x."),
    ApiFunction("control_batch", "void", (Arg("n", "long", None, "number of states"),
                                          Arg("x", "real_in", None, "n x NX states, row-major"),
                                          Arg("tau", "real_out", None, "n x NU torques, row-major"),
                                          Arg("status", "int_out", None, "n status codes (may be NULL)")),
                "control() on n states stored row by row."),
    ApiFunction("design_sha256", "const char *", (), "sha256 of the design this code was generated from."),
    ApiFunction("real_size", "int", (), "sizeof the floating type of the API (8 double, 4 single)."),
    ApiFunction("nx", "int", (), "Number of states NX."),
    ApiFunction("nu", "int", (), "Number of inputs NU."),
)


def c_declaration(fn: ApiFunction, prefix: str, real: str) -> str:
    """``int cartpole_control(const double x[CARTPOLE_NX], double tau[CARTPOLE_NU])`` (no semicolon)."""
    macro = prefix.upper()
    parts = []
    for a in fn.args:
        if a.kind == "long":
            parts.append(f"long {a.name}")
            continue
        base = {"real_in": f"const {real}", "real_out": real, "int_out": "int"}[a.kind]
        parts.append(f"{base} {a.name}[{macro}_{a.size}]" if a.size else f"{base} *{a.name}")
    sep = "" if fn.ret.endswith("*") else " "
    return f"{fn.ret}{sep}{prefix}_{fn.name}({', '.join(parts) or 'void'})"


# ------------------------------------------------------------------------------------------ identifiers
def c_identifier(name: str) -> str:
    """The plant name as a C identifier prefix: ``-``, ``.`` and spaces become ``_``; anything else
    that is not a valid, unreserved C identifier is a :class:`CodegenError`."""
    if not isinstance(name, str) or not name:
        raise CodegenError(f"plant name {name!r} cannot be a C identifier: it is empty")
    s = re.sub(r"[-. ]", "_", name)
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", s):
        hint = re.sub(r"[^A-Za-z0-9_]", "_", s).lstrip("0123456789_") or "plant"
        raise CodegenError(f"plant name {name!r} cannot be a C identifier prefix: use letters, digits and _ "
                           f"only, not starting with a digit (e.g. {hint!r})")
    if s in C_KEYWORDS or s.upper() in C_KEYWORDS:
        raise CodegenError(f"plant name {name!r} is a C keyword; rename the plant")
    if s.startswith("_") or s.lower().startswith("casadi"):
        raise CodegenError(f"plant name {name!r}: identifiers starting with '_' or 'casadi' are reserved; "
                           "rename the plant")
    if len(s) > 40:
        raise CodegenError(f"plant name {name!r} is longer than 40 characters; use a shorter name")
    return s


def c_float(v: float) -> str:
    """A C literal that round-trips exactly (``repr``, 17 significant digits at most)."""
    v = float(v)
    if math.isnan(v):
        raise CodegenError("NaN constant in the design; refusing to generate C")
    if math.isinf(v):
        return "HUGE_VAL" if v > 0 else "(-HUGE_VAL)"
    r = repr(v)
    if "e" not in r and "." not in r:
        r += ".0"
    return r


def c_comment(text: str) -> str:
    """Text safe inside a C block comment."""
    return str(text).replace("*/", "* /").replace("/*", "/ *")


# ----------------------------------------------------------------------------------------- the kernel
@dataclass(frozen=True)
class Kernel:
    """CasADi's generated kernel, split into pieces the template places."""

    items: tuple[tuple[str, str], ...]  # (CasADi helper name, prefixed text); the template makes them static
    body: str  # body of the kernel function (between the braces)
    sz_w: int
    sz_iw: int
    n_instructions: int


_FUNC_START = re.compile(r"^(static )?(const )?[A-Za-z_][\w ]*[ *]+(\w+)\(.*\)\s*\{")


def _top_level_items(src: str) -> list[tuple[str, str]]:
    """Split C text into (kind, text) top-level items: ``func:<name>`` or ``line``."""
    lines = src.splitlines()
    out: list[tuple[str, str]] = []
    i = 0
    while i < len(lines):
        m = _FUNC_START.match(lines[i])
        if m:
            depth, j, buf = 0, i, []
            while True:
                buf.append(lines[j])
                depth += lines[j].count("{") - lines[j].count("}")
                j += 1
                if depth == 0 or j >= len(lines):
                    break
            out.append((f"func:{m.group(3)}", "\n".join(buf)))
            i = j
        else:
            out.append(("line", lines[i]))
            i += 1
    return out


def casadi_kernel(ctrl, prefix: str, real: str) -> Kernel:
    """CasADi C for ``x -> (tau, status)`` with CSE, renamed with ``prefix``."""
    ex = ctrl.expressions
    f = ca.Function(f"{prefix}_law", [ex["x"]], [ex["tau"], ex["status"]], ["x"], ["tau", "status"],
                    {"cse": True})
    cg = ca.CodeGenerator(f"{prefix}_law.c", {"with_header": False, "casadi_real": real, "casadi_int": "long",
                                              "with_export": False, "verbose": False})
    cg.add(f)
    src = cg.dump()  # the text only: nothing is written, no directory changes
    renames = dict(re.findall(r"^#define (casadi_\w+) CASADI_PREFIX\((\w+)\)\s*$", src, re.M))
    if "casadi_f0" not in renames:
        raise CodegenError("CasADi's generated code has no kernel casadi_f0; unsupported CasADi version "
                           f"{ca.__version__}")
    if any(re.fullmatch(r"casadi_f[1-9]\d*", k) for k in renames):
        raise CodegenError("the control law calls other CasADi functions; only a flat SX law is supported")

    def rename(text: str) -> str:
        def sub(m: re.Match) -> str:
            ident = m.group(0)
            if ident == "casadi_f0":
                return f"{prefix}_kernel"
            if ident in ("casadi_real", "casadi_int"):
                return f"{prefix}_{ident[7:]}"
            if ident in renames:
                return f"{prefix}_k_{renames[ident]}"
            raise CodegenError(f"unexpected CasADi identifier {ident!r} in the generated kernel")
        return re.sub(r"\bcasadi_\w+\b", sub, text)

    items: list[tuple[str, str]] = []
    body = None
    for kind, text in _top_level_items(src):
        if kind == "line":
            s = text.strip()
            if s.startswith("static const casadi_real casadi_"):  # numeric constant tables
                items.append(("const", rename(s[len("static "):])))
            continue
        name = kind[5:]
        if name == "casadi_f0":
            head, _, rest = text.partition("{")
            expected = "const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem"
            if expected not in head:
                raise CodegenError(f"unexpected kernel signature from CasADi {ca.__version__}: "
                                   f"{head.strip()}")
            body = rename(rest.rsplit("}", 1)[0]).strip("\n")
        elif name in renames and not re.fullmatch(r"casadi_s\d+", name):
            items.append((renames[name], rename(text)))
        # everything else: CasADi's public API for the function, version queries, sparsity tables
    if body is None:
        raise CodegenError("could not find the kernel body in CasADi's generated code")
    for t in (*(text for _, text in items), body):
        if "casadi" in t.lower():
            raise CodegenError("a CasADi identifier survived the renaming; cannot generate a prefixed kernel")
    return Kernel(tuple(items), body, int(f.sz_w()), int(f.sz_iw()), int(f.n_instructions()))


# ------------------------------------------------------------------------------------------- the spec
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
    tau_names: tuple[str, ...]
    ebar_names: tuple[str, ...]
    perm: tuple[int, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    P: tuple[tuple[float, ...], ...]
    F: tuple[tuple[tuple[float, ...], ...], ...]
    z: tuple[dict, ...]  # name, expression, lower, upper
    tau_max: tuple[float, ...] | None
    mode: str
    certified: bool
    ellipsoid_bit: int
    sha256: str
    generator: str
    casadi_version: str
    kernel: Kernel
    params: tuple[tuple[str, float], ...] = ()
    extra: dict = field(default_factory=dict)

    @property
    def macro(self) -> str:
        return self.name.upper()


def design_sha256(ctrl) -> str:
    """sha256 of the canonical JSON of the controller's design (:func:`lmict.symbolic.designfile.design_hash`)."""
    return design_hash(ctrl.design)


def make_spec(ctrl, precision: str = "double", name: str | None = None, sha256: str | None = None) -> CSpec:
    """Collect the controller's data and CasADi's kernel text (the only step that calls CasADi).

    ``name`` overrides the C prefix (default: the plant name); ``sha256`` the quoted design hash
    (default: :func:`design_sha256`, e.g. pass the hash of the saved design file).
    """
    if precision not in PRECISIONS:
        raise CodegenError(f"precision {precision!r}: use one of {sorted(PRECISIONS)}")
    real = PRECISIONS[precision]
    prefix = c_identifier(name if name is not None else ctrl.plant.name)
    inv = ctrl.inversion
    d = ctrl.design
    box = ctrl.sector.box
    x_names = tuple(str(inv.x[i]) for i in range(ctrl.nx))
    tau_names = tuple(ctrl.plant.names[i] for i in inv.rows_a)
    return CSpec(
        name=prefix, plant=ctrl.plant.name, precision=precision, real=real, nq=ctrl.plant.n, nx=ctrl.nx,
        nu=ctrl.nu, r=len(d.F), x_names=x_names, tau_names=tau_names, ebar_names=tuple(inv.state_names),
        perm=tuple(int(p) for p in inv.perm), lower=tuple(float(v) for v in box.lower),
        upper=tuple(float(v) for v in box.upper),
        P=tuple(tuple(float(v) for v in row) for row in np.asarray(d.P)),
        F=tuple(tuple(tuple(float(v) for v in row) for row in np.asarray(F)) for F in d.F),
        z=tuple({"name": b.name, "expression": str(b.expression), "lower": float(b.lower),
                 "upper": float(b.upper)} for b in ctrl.polytope.bounds.z),
        tau_max=None if d.spec.tau_max is None else tuple(float(t) for t in d.spec.tau_max),
        mode=d.spec.mode, certified=bool(d.certificate.certified), ellipsoid_bit=ctrl.ellipsoid_bit,
        sha256=sha256 or design_sha256(ctrl), generator=GENERATOR_VERSION, casadi_version=ca.__version__,
        kernel=casadi_kernel(ctrl, prefix, real),
        params=tuple(sorted((k, float(v)) for k, v in ctrl.plant.params.items())),
    )


# ------------------------------------------------------------------------------------------ rendering
def _env() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True, trim_blocks=True,
                             lstrip_blocks=True, autoescape=False)
    env.filters["c"] = c_float
    env.filters["cmt"] = c_comment
    env.filters["g"] = lambda v: f"{float(v):.6g}"
    env.globals["declaration"] = c_declaration
    return env


ENV = _env()


def _context(spec: CSpec, **extra: Any) -> dict[str, Any]:
    ctx = {k: getattr(spec, k) for k in spec.__dataclass_fields__}
    ctx.update(macro=spec.macro, api=API, fn={f.name: f for f in API}, sz_w=max(1, spec.kernel.sz_w),
               sz_iw=max(1, spec.kernel.sz_iw),
               single_rtol=SINGLE_RTOL, nz=len(spec.z), **extra)
    return ctx


def file_names(spec: CSpec) -> dict[str, str]:
    """Template -> output file name."""
    return {"controller.c.j2": f"{spec.name}.c", "controller.h.j2": f"{spec.name}.h",
            "README.md.j2": "README.md"}


def render(spec: CSpec, *, bench: bool = False, reference: bool = False) -> dict[str, str]:
    """Render the controller files ``{"<plant>.c", "<plant>.h", "README.md"}`` (pure function of spec).

    ``bench=True`` adds ``bench.c`` (the timing harness) and ``reference=True`` the hand-written
    cart-pole law ``<plant>_reference.c`` used as the benchmark's baseline (the harness checks that it
    computes the same torques as the generated law, so a plant it does not describe is caught).
    """
    ctx = _context(spec)
    out = {fname: ENV.get_template(t).render(ctx) for t, fname in file_names(spec).items()}
    if reference:
        if spec.nx != 4 or spec.nu != 1 or spec.r != 4 or len(spec.z) != 2:
            raise CodegenError("the hand-written reference law is the paper's cart-pole law (4 states, 1 input, "
                               f"2 nonlinearities); {spec.plant!r} does not have that shape")
        out[f"{spec.name}_reference.c"] = ENV.get_template("reference.c.j2").render(ctx)
    if bench:
        out["bench.c"] = ENV.get_template("bench.c.j2").render(_context(spec, with_reference=reference))
    return out


def write_tree(files: dict[str, str], out_dir: str | Path | OutputDir, *, force: bool = False) -> list[Path]:
    """Write ``{name: text}`` under ``out_dir`` byte for byte, through :class:`~lmict.symbolic.output.OutputDir`
    (created if missing; never through a link; only over files lmict wrote, unless ``force``).  Every
    target is checked before the first byte is written."""
    out = out_dir if isinstance(out_dir, OutputDir) else OutputDir(out_dir, force=force)
    out.check_all(list(files))
    return [out.write(fname, text) for fname, text in files.items()]


def spec_summary(spec: CSpec) -> dict:
    """The spec without the kernel text (for reports)."""
    d = asdict(spec)
    d.pop("kernel")
    return d
