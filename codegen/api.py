"""The API table of the generated C: the exported functions and their arguments (:data:`API`), their C
declarations and the plain-data rendering the ctypes wrapper binds from.

The lowest codegen module that knows the API, below :mod:`lmict.codegen.sources` (which renders the table into
the header, the wrapper and the README) and :mod:`lmict.codegen.build` (which loads the compiled code with the
signatures of :func:`api_table`); it imports no other module of ``codegen``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["API", "ApiFunction", "Arg", "api_table", "c_declaration"]


@dataclass(frozen=True)
class Arg:
    """One C argument; ``kind`` is ``long``, ``real_in``, ``real_out`` or ``status_out``."""

    name: str
    kind: str
    size: str | None = None  # array extent macro suffix (``NX`` -> PLANT_NX) or None for a plain pointer
    doc: str = ""


@dataclass(frozen=True)
class ApiFunction:
    """One exported function: rendered into the header and bound by the ctypes wrapper."""

    name: str  # without the plant prefix
    ret: str  # ``status``, ``void``, ``int`` or ``const char *``
    args: tuple[Arg, ...]
    doc: str


API: tuple[ApiFunction, ...] = (
    ApiFunction("control", "status", (Arg("x", "real_in", "NX", "plant state [q; dq]"),
                                      Arg("tau", "real_out", "NU",
                                          "generalized forces on the actuated coordinates")),
                "One control step: the status (see the top of this file) and tau. Reentrant: no heap, no\n"
                "mutable global, no branch on x in the C."),
    ApiFunction("control_batch", "void", (Arg("n", "long", None, "number of states"),
                                          Arg("x", "real_in", None, "n x NX states, row-major"),
                                          Arg("tau", "real_out", None, "n x NU torques, row-major"),
                                          Arg("status", "status_out", None, "n statuses (may be NULL)")),
                "control() on n states stored row by row."),
    ApiFunction("design_sha256", "const char *", (), "sha256 of the design this code was generated from."),
    ApiFunction("real_size", "int", (), "sizeof the floating type of the API (8 double, 4 single)."),
    ApiFunction("status_size", "int", (), "sizeof the status type (4 int, 8 long long)."),
    ApiFunction("nx", "int", (), "Number of states NX."),
    ApiFunction("nu", "int", (), "Number of inputs NU."),
)


def c_declaration(fn: ApiFunction, prefix: str, real: str) -> str:
    """``cartpole_status cartpole_control(const double x[CARTPOLE_NX], double tau[CARTPOLE_NU])``.

    Parameters
    ----------
    fn : ApiFunction
        One entry of :data:`API`.
    prefix : str
        The plant's C prefix (:func:`~lmict.codegen.ctext.c_identifier`); the array extents are the header's macros
        ``<PREFIX>_NX``, ``<PREFIX>_NU``.
    real : {"double", "float"}
        The C floating type of the API.

    Returns
    -------
    str
        The C declaration without its ``;`` (rendered into the header, the wrapper's documentation and the
        README).
    """
    macro = prefix.upper()
    status = f"{prefix}_status"
    parts = []
    for a in fn.args:
        if a.kind == "long":
            parts.append(f"long {a.name}")
            continue
        base = {"real_in": f"const {real}", "real_out": real, "status_out": status}[a.kind]
        parts.append(f"{base} {a.name}[{macro}_{a.size}]" if a.size else f"{base} *{a.name}")
    ret = status if fn.ret == "status" else fn.ret
    sep = "" if ret.endswith("*") else " "
    return f"{ret}{sep}{prefix}_{fn.name}({', '.join(parts) or 'void'})"


def api_table() -> list[dict]:
    """The API as plain data (the ctypes wrapper binds from this rendering of :data:`API`).

    Returns
    -------
    list of dict
        Per function of :data:`API`, in order: ``{"name": name without the prefix, "ret": "status" |
        "void" | "int" | "const char *", "args": [(arg name, kind), ...]}``.
    """
    return [{"name": f.name, "ret": f.ret, "args": [(a.name, a.kind) for a in f.args]} for f in API]
