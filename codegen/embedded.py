"""Embedded benchmark: the law cross-compiled for Cortex-M4F / M7, run bare-metal on QEMU's MPS2 boards.

For one controller, precision and target, :func:`run_target` builds two firmwares (the generated law
and the hand-written reference, when the plant is the paper's cart-pole) with ``arm-none-eabi-gcc`` and
newlib, runs each on ``qemu-system-arm`` (``mps2-an386`` for the M4F, ``mps2-an500`` for the M7) with
semihosting, and counts the instructions of every call with a small TCG plugin
(``templates/insncount.c.j2``, built here with the host compiler).  The states are
:func:`~lmict.codegen.states.embedded_states`: >= 1000 in the box, the faces and just outside them, zeros,
subnormals, far outside (up to 1e308) and NaN / infinity in each slot.  Every status and tau is compared with the same
harness built for the host: bit for bit for the generated law (it is IEEE arithmetic and integer
operations only), to a tolerance for the reference (newlib's and glibc's sin/cos may differ in the last
place).  Reported per law: min / median / max instructions and the number of distinct counts (in the
box; outside the box and non-finite), the painted-stack high-water mark, and the code size of the law
and of the library code (libm, soft-float, libc) the linker pulled in for it.

QEMU counts instructions, not cycles (it has no timing model): an instruction count is the honest
figure, a division counts as one instruction like an addition.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..symbolic.design.controller import Controller
from ..symbolic.errors import CodegenError
from .build import run_cc
from .handwritten import REFERENCE_FILE, reference_context, render_reference
from .linkmap import map_sizes, symbol_address
from .sources import ENV, GENERATOR_VERSION, STRICT_WARNINGS, make_spec, render
from .states import embedded_states


@dataclass(frozen=True)
class Target:
    """A Cortex-M target: the gcc flags and the QEMU board."""

    name: str
    machine: str
    cpu: str
    flags: tuple[str, ...]
    fpu: str


TARGETS = {
    "cortex-m4f": Target("cortex-m4f", "mps2-an386", "cortex-m4",
                         ("-mthumb", "-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"),
                         "single-precision FPU; double in software"),
    "cortex-m7": Target("cortex-m7", "mps2-an500", "cortex-m7",
                        ("-mthumb", "-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard"),
                        "double-precision FPU"),
}
#: the default precision per target (the one its FPU runs in hardware)
DEFAULT_PRECISION = {"cortex-m4f": "single", "cortex-m7": "double"}
CROSS_CC = "arm-none-eabi-gcc"
QEMU = "qemu-system-arm"
#: the flags of the law and the reference on the targets (IEEE, sections for --gc-sections)
ARM_CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-ffunction-sections", "-fdata-sections")
QEMU_TIMEOUT_S = 120


def missing_tools(cc: str | None = None) -> list[str]:
    """The tools an embedded benchmark needs that are not on the PATH (empty: all there).

    Parameters
    ----------
    cc : str, optional
        The host C compiler; None means ``$CC``, else ``cc``.

    Returns
    -------
    list of str
        Among ``arm-none-eabi-gcc``, ``qemu-system-arm``, ``arm-none-eabi-nm``, the host compiler (for the
        QEMU plugin) and newlib (its ``libm.a`` for the M4F's hard-float ABI), those that are missing.
    """
    need = [CROSS_CC, QEMU, "arm-none-eabi-nm"]
    out = [t for t in need if shutil.which(t) is None]
    if shutil.which(cc or "cc") is None and shutil.which("gcc") is None:
        out.append("cc (host compiler, for the QEMU plugin)")
    if shutil.which(CROSS_CC) is not None:
        probe = subprocess.run([CROSS_CC, "-print-file-name=libm.a", "-mthumb", "-mcpu=cortex-m4",
                                "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"], capture_output=True, text=True, check=False)
        if probe.returncode != 0 or not Path(probe.stdout.strip()).is_file():
            out.append("newlib (libnewlib-arm-none-eabi)")
    return out


def require_tools() -> None:
    """Refuse to start an embedded benchmark without its tools.

    Raises
    ------
    CodegenError
        When :func:`missing_tools` names any tool, with the Debian packages that provide them.
    """
    miss = missing_tools()
    if miss:
        raise CodegenError(f"the embedded benchmark needs {', '.join(miss)}; on Debian: apt-get install "
                           "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm")


def _c_literal(v: float, precision: str) -> str:
    if math.isnan(v):
        return "NAN" if precision == "single" else "(double)NAN"
    if math.isinf(v):
        return ("INFINITY" if v > 0 else "-INFINITY") if precision == "single" else (
            "(double)INFINITY" if v > 0 else "-(double)INFINITY")
    return float(v).hex() + ("f" if precision == "single" else "")


# ---------------------------------------------------------------------------------------------- build
def build_plugin(build_dir: Path, cc: str | None = None) -> Path:
    """Compile the instruction-counting QEMU plugin (host compiler) into ``build_dir``.

    Parameters
    ----------
    build_dir : Path
        Where the plugin's source and library are written (created if missing).
    cc : str, optional
        The host C compiler; None means ``$CC``, else ``cc``.

    Returns
    -------
    Path
        ``build_dir/lmict-insncount.so``, to pass to ``qemu-system-arm -plugin``.
    """
    build_dir.mkdir(parents=True, exist_ok=True)
    src = build_dir / "lmict-insncount.c"
    src.write_text(ENV.get_template("insncount.c.j2").render(generator=GENERATOR_VERSION))
    so = build_dir / "lmict-insncount.so"
    run_cc(["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC", "-o", str(so), str(src)], cc)
    return so


def _parse_output(text: str, n: int, nu: int) -> tuple[list[str], list[list[str]], int | None]:
    statuses, taus, stack = [], [], None
    for line in text.splitlines():
        parts = line.split()
        if parts[:1] == ["s"]:
            statuses.append(parts[1])
            taus.append(parts[2:])
        elif parts[:1] == ["stack"]:
            stack = int(parts[1], 16)
    if len(statuses) != n or any(len(t) != nu for t in taus):
        raise CodegenError(f"the harness printed {len(statuses)} results for {n} states:\n{text[-2000:]}")
    return statuses, taus, stack


def _decode(statuses, taus, precision: str, status_size: int):
    sbits = 8 * status_size
    st = np.array([int(s, 16) - (1 << sbits) if int(s, 16) >> (sbits - 1) else int(s, 16) for s in statuses],
                  np.int64)
    dt, bt = (np.float64, np.uint64) if precision == "double" else (np.float32, np.uint32)
    T = np.array([[int(h, 16) for h in row] for row in taus], dtype=bt).view(dt)
    return st, T


@dataclass(frozen=True)
class LawBuild:
    """The sources of one law in a work folder."""

    folder: Path
    law_source: str
    law_symbol: str
    objects: tuple[str, ...]


def _write_sources(spec, folder: Path, states: np.ndarray, which: str) -> LawBuild:
    folder.mkdir(parents=True, exist_ok=True)
    files = render(spec) | (render_reference(spec) if which == "reference" else {})
    keep = {f"{spec.name}.c", f"{spec.name}.h"} | ({REFERENCE_FILE} if which == "reference" else set())
    for fname, text in files.items():
        if fname in keep:
            (folder / fname).write_text(text)
    law_src = REFERENCE_FILE if which == "reference" else f"{spec.name}.c"
    symbol = f"{spec.name}_reference_control" if which == "reference" else f"{spec.name}_control"
    lits = [[_c_literal(float(v), spec.precision) for v in row] for row in states]
    ctx = {"generator": GENERATOR_VERSION, "name": spec.name, "macro": spec.macro, "real": spec.real,
           "precision": spec.precision, "law": symbol, "states": lits}
    (folder / "lmict-harness.c").write_text(ENV.get_template("harness.c.j2").render(ctx))
    (folder / "lmict-startup.c").write_text(ENV.get_template("startup.c.j2").render(ctx))
    (folder / "lmict-call.S").write_text(ENV.get_template("lmict-call.S.j2").render(ctx))
    (folder / "lmict-mps2.ld").write_text(ENV.get_template("mps2.ld.j2").render(ctx))
    return LawBuild(folder, law_src, symbol, (Path(law_src).with_suffix(".o").name,))


def _run(cmd: list[str], what: str, timeout: float = 300) -> subprocess.CompletedProcess:
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise CodegenError(f"{what} did not finish within {timeout:g} s ({' '.join(cmd)})") from None
    if proc.returncode != 0:
        raise CodegenError(f"{what} failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stderr.strip()[-3000:]}")
    return proc


def _firmware(lb: LawBuild, target: Target) -> tuple[Path, dict]:
    f = lb.folder
    warn = (*STRICT_WARNINGS,)
    objs = []
    for src, flags in ((lb.law_source, (*ARM_CFLAGS, *warn)),
                       ("lmict-harness.c", (*ARM_CFLAGS, "-fno-tree-loop-distribute-patterns", "-Wall", "-Wextra",
                                            "-Werror")),
                       ("lmict-startup.c", ("-std=gnu99", "-O2", "-fno-tree-loop-distribute-patterns", "-Wall",
                                            "-Wextra", "-Werror")),
                       ("lmict-call.S", ())):
        obj = f / Path(src).with_suffix(".o").name
        _run([CROSS_CC, *target.flags, *flags, "-c", str(f / src), "-o", str(obj)], f"{CROSS_CC} {src}")
        objs.append(str(obj))
    elf = f / "firmware.elf"
    mp = f / "firmware.map"
    _run([CROSS_CC, *target.flags, "-nostartfiles", "-T", str(f / "lmict-mps2.ld"), "-Wl,--gc-sections",
          f"-Wl,-Map={mp}", *objs, "-lm", "-lc", "-lgcc", "-o", str(elf)], f"{CROSS_CC} link")
    return elf, map_sizes(mp.read_text(), lb.objects)


def _host(lb: LawBuild, cc: str | None) -> str:
    f = lb.folder
    exe = f / "host-harness"
    run_cc(["-std=c99", "-O2", "-ffp-contract=off", "-DLMICT_HOST", "-o", str(exe), str(f / "lmict-harness.c"),
            str(f / lb.law_source), "-lm"], cc)
    return _run([str(exe)], "the host harness", 120).stdout


def _qemu(elf: Path, target: Target, plugin: Path, counts: Path) -> str:
    call, ret = symbol_address(elf, "lmict_call_site"), symbol_address(elf, "lmict_call_return")
    cmd = [QEMU, "-M", target.machine, "-cpu", target.cpu, "-nographic", "-monitor", "none", "-serial", "none",
           "-semihosting-config", "enable=on,target=native",
           "-plugin", f"{plugin},call={call:#x},ret={ret:#x},out={counts}", "-kernel", str(elf)]
    proc = _run(cmd, f"QEMU {target.machine}", QEMU_TIMEOUT_S)
    return proc.stdout + proc.stderr


def _stats(counts: np.ndarray) -> dict:
    if len(counts) == 0:
        return {"n": 0, "min": None, "median": None, "max": None, "distinct": 0}
    return {"n": int(len(counts)), "min": int(counts.min()), "median": float(np.median(counts)),
            "max": int(counts.max()), "distinct": int(len(np.unique(counts)))}


def _run_counted(lb: LawBuild, target: Target, plugin: Path, n: int, nu: int, precision: str, status_size: int,
                 cc: str | None):
    """Build the firmware, run it on QEMU with the counting plugin and the harness on the host: the target's
    and the host's statuses and taus, the instruction count per call, the stack and the code sizes."""
    elf, sizes = _firmware(lb, target)
    counts_file = lb.folder / "counts.txt"
    out = _qemu(elf, target, plugin, counts_file)
    st_t, tau_t, stack = _parse_output(out, n, nu)
    st_h, tau_h, _ = _parse_output(_host(lb, cc), n, nu)
    counts = np.array([int(v) for v in counts_file.read_text().splitlines() if v.strip().isdigit()], np.int64)
    if len(counts) != n:
        raise CodegenError(f"the QEMU plugin counted {len(counts)} calls for {n} states")
    S_t, T_t = _decode(st_t, tau_t, precision, status_size)
    S_h, T_h = _decode(st_h, tau_h, precision, status_size)
    return S_t, T_t, S_h, T_h, counts, stack, sizes


def run_law(spec, which: str, target: Target, states: np.ndarray, work: Path, plugin: Path,
            cc: str | None = None, in_box: np.ndarray | None = None) -> dict:
    """Build and run one law on one target; compare with the host build; return its figures.  ``in_box``
    (default: from this law's host statuses) says which states count as in the box.

    Parameters
    ----------
    spec : CSpec
        The generated law's spec (:func:`lmict.codegen.sources.make_spec`) in the target's precision.
    which : {"generated", "reference"}
        The generated law, or the hand-written cart-pole law (:mod:`lmict.codegen.handwritten`).
    target : Target
        One of :data:`TARGETS`.
    states : (k, nx) ndarray
        The inputs (:func:`~lmict.codegen.states.embedded_states`), already float32 in single precision.
    work : Path
        The work folder; this law's sources and firmware go to ``<target>-<precision>-<which>`` in it.
    plugin : Path
        The counting plugin (:func:`build_plugin`).
    cc : str, optional
        The host C compiler; None means ``$CC``, else ``cc``.
    in_box : (k,) ndarray of bool, optional
        Which states count as in the box; None derives it from this law's host statuses (>= 0, no box bit).

    Returns
    -------
    dict
        ``law``, the instruction count per call (``counts``), their statistics over the box, outside and all
        states (``n``, ``min``, ``median``, ``max``, ``distinct``), the stack high-water mark in bytes, the code
        sizes in bytes (the law; libm, libgcc, libc and their sum ``support``; the members pulled in), how the
        host build matched and the host statuses.

    Raises
    ------
    CodegenError
        When a build or run fails, when the generated law on the target is not bit-identical to its host
        build (statuses and tau), or when the reference law's tau differs from its host build by more than
        1e-9 (double) / 1e-4 (single) relative or a status differs.
    """
    lb = _write_sources(spec, work / f"{target.name}-{spec.precision}-{which}", states, which)
    n = len(states)
    S_t, T_t, S_h, T_h, counts, stack, sizes = _run_counted(lb, target, plugin, n, spec.nu, spec.precision,
                                                            spec.status_size, cc)
    if which == "generated":
        same = np.array_equal(T_t.view(np.uint8), T_h.view(np.uint8)) and np.array_equal(S_t, S_h)
        tau_diff = 0.0 if same else float("nan")
        if not same:
            bad = np.flatnonzero((S_t != S_h) | np.any(T_t.view(np.uint8).reshape(n, -1)
                                                       != T_h.view(np.uint8).reshape(n, -1), axis=1))
            raise CodegenError(f"{target.name}: the generated law differs from the host build at {len(bad)} states "
                               f"(first: state {bad[0]}, status {S_t[bad[0]]} vs {S_h[bad[0]]}, tau {T_t[bad[0]]} vs "
                               f"{T_h[bad[0]]})")
    else:
        with np.errstate(invalid="ignore"):
            d = np.abs(T_t.astype(float) - T_h.astype(float)) / np.maximum(1.0, np.abs(T_h.astype(float)))
        d = np.where(np.isfinite(T_h) & np.isfinite(T_t), d, np.where(
            (np.isnan(T_h) & np.isnan(T_t)) | (T_h == T_t), 0.0, np.inf))
        tau_diff = float(d.max())
        tol = 1e-9 if spec.precision == "double" else 1e-4
        if tau_diff > tol or not np.array_equal(S_t, S_h):
            raise CodegenError(f"{target.name}: the reference law on the target differs from its host build "
                               f"(tau {tau_diff:.3g} > {tol:g} relative, or a status)")
    if in_box is None:
        box_mask = (1 << (2 * spec.nx)) - 1
        in_box = (S_h >= 0) & ((S_h & box_mask) == 0)
    return {"law": which, "counts": counts.tolist(), "box": _stats(counts[in_box]),
            "outside": _stats(counts[~in_box]), "all": _stats(counts), "stack_bytes": int(stack),
            "code": {"law": sizes["law"], "libm": sizes["libm"], "libgcc": sizes["libgcc"], "libc": sizes["libc"],
                     "support": sizes["libm"] + sizes["libgcc"] + sizes["libc"], "members": sizes["members"]},
            "host_match": "bit-identical" if which == "generated" else f"tau within {tau_diff:.3g} relative",
            "statuses": S_h.tolist()}


def _toolchain() -> dict:
    def first(cmd):
        p = subprocess.run(cmd, capture_output=True, text=True, check=False)
        return (p.stdout or p.stderr).splitlines()[0] if (p.stdout or p.stderr) else "unknown"
    return {"compiler": first([CROSS_CC, "--version"]), "qemu": first([QEMU, "--version"])}


def run_embedded(ctrl: Controller, targets=("cortex-m4f", "cortex-m7"), precisions: dict | None = None, *,
                 reference: bool = False, n_box: int = 1000, seed: int = 0, build_dir: str | Path | None = None,
                 sha256: str | None = None, cc: str | None = None) -> dict:
    """The embedded benchmark of ``ctrl`` on ``targets`` (precision per target: :data:`DEFAULT_PRECISION`
    unless given); ``reference`` adds the hand-written cart-pole law.  Returns the JSON-ready result.

    Parameters
    ----------
    ctrl : Controller
        The designed controller.
    targets : sequence of str, optional
        Keys of :data:`TARGETS`.
    precisions : dict, optional
        Target -> ``"double"`` or ``"single"``; a target not in it (or None) gets :data:`DEFAULT_PRECISION`.
    reference : bool, optional
        Also run the hand-written cart-pole law and report the generated / reference ratios in the box.
    n_box : int, optional
        States drawn in the box (:func:`~lmict.codegen.states.embedded_states`).
    seed : int, optional
        Seed of the states.
    build_dir : str or Path, optional
        The work folder (kept); None uses a temporary one.
    sha256 : str, optional
        The design hash quoted by the generated code (:func:`lmict.codegen.sources.make_spec`); None hashes
        ``ctrl``'s design.
    cc : str, optional
        The host C compiler; None means ``$CC``, else ``cc``.

    Returns
    -------
    dict
        ``plant``, ``design_sha256``, ``generator``, the states' counts by label and seed, the ARM flags, the
        toolchain's versions, the method, and per target its board, FPU, precision, the sha256 of the
        generated C, the :func:`run_law` figures of the generated law and of the reference (None without
        ``reference``) and the max / median ratios in the box.

    Raises
    ------
    CodegenError
        When a tool is missing, a target is unknown, the plant is not the cart-pole's shape while
        ``reference`` is asked for, or a law fails its comparison with the host (:func:`run_law`).
    """
    require_tools()
    for t in targets:
        if t not in TARGETS:
            raise CodegenError(f"unknown target {t!r}; use one of {', '.join(TARGETS)}")
    precisions = {t: (precisions or {}).get(t, DEFAULT_PRECISION[t]) for t in targets}
    X, labels = embedded_states(ctrl, n_box, seed)
    tool = _toolchain()
    results = []
    with tempfile.TemporaryDirectory(prefix="lmict-embedded-") as tmp:
        work = Path(build_dir) if build_dir is not None else Path(tmp)
        plugin = build_plugin(work / "plugin", cc)
        for t in targets:
            target, prec = TARGETS[t], precisions[t]
            spec = make_spec(ctrl, prec, sha256=sha256)
            with np.errstate(over="ignore", invalid="ignore"):
                states = X.astype(np.float32) if prec == "single" else X
            c_sha = hashlib.sha256(render(spec)[f"{spec.name}.c"].encode()).hexdigest()
            entry = {"target": t, "machine": target.machine, "fpu": target.fpu, "precision": prec,
                     "c_sha256": c_sha, "generated": run_law(spec, "generated", target, states, work, plugin, cc)}
            if reference:
                reference_context(spec)  # refuses a plant that is not the cart-pole
                g_st = np.array(entry["generated"]["statuses"])
                in_box = (g_st >= 0) & ((g_st & ((1 << (2 * spec.nx)) - 1)) == 0)
                entry["reference"] = run_law(spec, "reference", target, states, work, plugin, cc, in_box)
                g, r = entry["generated"]["box"], entry["reference"]["box"]
                entry["ratio_max_box"] = g["max"] / r["max"]
                entry["ratio_median_box"] = g["median"] / r["median"]
            else:
                entry["reference"] = None
                entry["ratio_max_box"] = entry["ratio_median_box"] = None
            results.append(entry)
    spec0 = make_spec(ctrl, "double", sha256=sha256)
    return {"plant": ctrl.plant.name, "design_sha256": spec0.sha256, "generator": GENERATOR_VERSION,
            "states": {"n": len(X), **{lab: labels.count(lab) for lab in sorted(set(labels))}, "seed": seed},
            "cflags": " ".join(ARM_CFLAGS), **tool, "targets": results,
            "method": "QEMU TCG plugin: guest instructions from the call to the return of the law (IT-block "
                      "instructions counted whether or not they execute); 'box' = states whose host status "
                      "is >= 0 with no box bit; stack = painted-stack high-water mark below the call"}


def header_timing(result: dict, precision: str) -> dict:
    """The part of an embedded result the header quotes: per target of this precision, the worst case.

    Parameters
    ----------
    result : dict
        A result of :func:`run_embedded` (or its saved JSON).
    precision : {"double", "single"}
        The precision of the header being generated; targets run in the other precision are left out.

    Returns
    -------
    dict
        The design hash, the sha256 of the C measured (None when the targets ran different code), the
        compiler, the flags and per target the generated law's box and outside statistics, stack and code
        sizes: :func:`lmict.codegen.sources.render` quotes it only when both hashes match the code.
    """
    rows = []
    for e in result["targets"]:
        if e["precision"] != precision:
            continue
        g = e["generated"]
        members = sorted({k.split(":")[0] for k in g["code"]["members"]})
        rows.append({"target": e["target"], "fpu": e["fpu"], "box": g["box"], "outside": g["outside"],
                     "stack_bytes": g["stack_bytes"],
                     "code": {"law": g["code"]["law"], "support": g["code"]["support"],
                              "support_what": ", ".join(members)}})
    shas = {e["c_sha256"] for e in result["targets"] if e["precision"] == precision}
    return {"design_sha256": result["design_sha256"], "c_sha256": shas.pop() if len(shas) == 1 else None,
            "compiler": result["compiler"], "cflags": result["cflags"], "targets": rows}


def format_embedded(res: dict) -> str:
    """The result as a table: instructions per call (box and outside), code, stack.

    Parameters
    ----------
    res : dict
        A result of :func:`run_embedded`.

    Returns
    -------
    str
        A heading line, a column line, one line per target and law (``n/a`` for a missing reference) and the
        generated / reference ratios; no trailing newline.
    """
    out = [f"{res['plant']}: {res['states']['n']} states ({res['states'].get('box', 0)} drawn in the box); "
           f"{res['compiler']}; {res['qemu']}"]
    head = (f"{'target':11s} {'prec':6s} {'law':9s} {'box min':>7s} {'median':>7s} {'max':>6s} {'distinct':>8s}  "
            f"{'out max':>7s} {'distinct':>8s}  {'stack':>6s} {'code':>6s} {'libs':>6s}  host")
    out.append(head)
    for e in res["targets"]:
        for which in ("generated", "reference"):
            r = e.get(which)
            lead = f"{e['target']:11s} {e['precision']:6s} {which:9s}"
            if r is None:
                out.append(f"{lead} n/a (no hand-written law for this plant)")
                continue
            b, o = r["box"], r["outside"]
            out.append(f"{lead} {b['min']:7d} {b['median']:7.0f} {b['max']:6d} {b['distinct']:8d}  {o['max'] or 0:7d} "
                       f"{o['distinct']:8d}  {r['stack_bytes']:6d} {r['code']['law']:6d} {r['code']['support']:6d}  "
                       f"{r['host_match']}")
        if e.get("ratio_max_box") is not None:
            out.append(f"{'':11s} {'':6s} generated / reference in the box: max {e['ratio_max_box']:.3f}, median "
                       f"{e['ratio_median_box']:.3f}")
    return "\n".join(out)


def save_text(res: dict, *, counts: bool = False) -> str:
    """The result as deterministic JSON text; without the per-state counts and statuses unless ``counts``.

    Parameters
    ----------
    res : dict
        A result of :func:`run_embedded` (not modified).
    counts : bool, optional
        Keep the instruction count of every state (the statuses are always dropped).

    Returns
    -------
    str
        JSON with ``"format": "lmict-embedded/1"``, sorted keys, one-space indent and a final newline (the
        bytes of ``generated/<plant>/embedded.json``).
    """
    slim = json.loads(json.dumps(res))
    for e in slim["targets"]:
        for which in ("generated", "reference"):
            if e.get(which):
                e[which].pop("statuses", None)
                if not counts:
                    e[which].pop("counts", None)
    return json.dumps({"format": "lmict-embedded/1", **slim}, indent=1, sort_keys=True) + "\n"


def save(res: dict, path: str | Path, *, counts: bool = True) -> Path:
    """Write the result (with the per-state instruction counts) to ``path``.

    Parameters
    ----------
    res : dict
        A result of :func:`run_embedded`.
    path : str or Path
        The file (its folder is created).
    counts : bool, optional
        Keep the per-state instruction counts (:func:`save_text`).

    Returns
    -------
    Path
        ``path``.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(save_text(res, counts=counts))
    return p


def run_tracking_law(tspec, files: dict[str, str], target: Target, states: np.ndarray, in_box: np.ndarray,
                     work: Path, plugin: Path, cc: str | None = None, reference: str | None = None) -> dict:
    """The tracking law ``<plant>_track`` on one target: called through a one-vector adapter
    (``track-adapter.c.j2``: y = [x; xd; ddqd], a few instructions more than the law itself), compared bit
    for bit with the host build, its instructions counted per call.  ``reference`` names the file of the
    hand-written law (in ``files``) to run instead; it calls the target's libm, so it is compared with its
    host build to 1e-9 (1e-4 in single precision) and equal statuses.

    Parameters
    ----------
    tspec : CSpec
        The tracking law's spec (``kind == "tracking"``, :func:`lmict.codegen.tracking.make_track_spec`): its
        name, precision, C type, number of inputs and status width.
    files : dict of str to str
        The rendered tracking files (``<plant>_track.c``, ``.h``, and the hand-written law's with ``reference``).
    target : Target
        The board (:data:`TARGETS`): its CPU flags and QEMU machine.
    states : (N, 2 x 2n + n) ndarray
        The inputs ``y = [x; x_d; ddq_d]`` of the calls, one per row (cast to float in single precision).
    in_box : (N,) bool ndarray
        Which rows are in the certified set (their counts are the ``box`` statistics).
    work : Path
        A scratch folder; the build goes in ``work/<target>-track[-reference]``.
    plugin : Path
        The QEMU instruction-counting plugin (:func:`build_plugin`).
    cc : str, optional
        The host C compiler for the host build (None: the default).
    reference : str, optional
        The file name of the hand-written law to run instead of the generated one.

    Returns
    -------
    dict
        ``law``, the instruction statistics ``box`` / ``outside`` / ``all`` (min, median, max per call),
        ``stack_bytes``, ``code_law_bytes``, ``host_match`` (``"bit-identical"`` or the relative tau gap) and
        ``statuses`` (the host build's, one per row).

    Raises
    ------
    CodegenError
        The target's results differ from the host build's (bit for bit for the generated law; beyond the
        libm tolerance or in a status for the hand-written one), or the plugin's call count is wrong.
    """
    name = "lmict_track_adapter"
    folder = work / f"{target.name}-track{'-reference' if reference else ''}"
    folder.mkdir(parents=True, exist_ok=True)
    for fname, text in files.items():
        (folder / fname).write_text(text)
    prec = tspec.precision
    if prec == "single":
        states = np.asarray(states, np.float32)
    ctx = {"generator": GENERATOR_VERSION, "name": name, "macro": name.upper(), "real": tspec.real,
           "precision": prec, "law": f"{name}_control", "law_name": tspec.name, "law_macro": tspec.macro,
           "reference": reference or "", "states": [[_c_literal(float(v), prec) for v in row] for row in states]}
    (folder / f"{name}.h").write_text(ENV.get_template("track-adapter.h.j2").render(ctx))
    (folder / f"{name}.c").write_text(ENV.get_template("track-adapter.c.j2").render(ctx))
    (folder / "lmict-harness.c").write_text(ENV.get_template("harness.c.j2").render(ctx))
    (folder / "lmict-startup.c").write_text(ENV.get_template("startup.c.j2").render(ctx))
    (folder / "lmict-call.S").write_text(ENV.get_template("lmict-call.S.j2").render(ctx))
    (folder / "lmict-mps2.ld").write_text(ENV.get_template("mps2.ld.j2").render(ctx))
    lb = LawBuild(folder, f"{name}.c", f"{name}_control", (f"{name}.o",))
    S_t, T_t, S_h, T_h, counts, stack, sizes = _run_counted(lb, target, plugin, len(states), tspec.nu, prec,
                                                            tspec.status_size, cc)
    if reference:
        with np.errstate(invalid="ignore"):
            d = np.abs(T_t.astype(float) - T_h) / np.maximum(1.0, np.abs(T_h.astype(float)))
        gap = float(np.max(np.where(np.isfinite(d), d, 0.0)))
        # its libm (newlib on the target, the host's on the host) differs by ulps: 1e-9 in double, 1e-4 in single
        if gap > (1e-9 if prec == "double" else 1e-4) or not np.array_equal(S_t, S_h):
            raise CodegenError(f"{target.name}: the hand-written tracking law differs from its host build "
                               f"(tau {gap:.3g} relative, or a status)")
        match = f"tau within {gap:.3g} relative"
    elif not (np.array_equal(T_t.view(np.uint8), T_h.view(np.uint8)) and np.array_equal(S_t, S_h)):
        raise CodegenError(f"{target.name}: the tracking law differs from its host build")
    else:
        match = "bit-identical"
    return {"law": "tracking-hand-written" if reference else "tracking", "box": _stats(counts[in_box]),
            "outside": _stats(counts[~in_box]), "all": _stats(counts), "stack_bytes": int(stack),
            "code_law_bytes": sizes["law"], "host_match": match, "statuses": S_h.tolist()}
