"""Warning flags, the object code (no branch, no call, no undefined symbol), memcheck, the benchmark's JSON."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from objcode import branches_and_calls, disassembly  # tests/objcode.py (on the path: tests/codegen/conftest.py)

from lmict import codegen
from lmict.codegen.build import build_executable
from lmict.codegen.handwritten import REFERENCE_FILE
from lmict.codegen.sources import BENCH_FILE, STRICT_WARNINGS
from lmict.symbolic.library import plants

BASE_FLAGS = ("-std=c99", "-O2", "-ffp-contract=off")


@pytest.mark.needs_cc
@pytest.mark.parametrize("precision", ["double", "single"])
def test_builds_with_strict_warnings(ctrl, tmp_path, precision):
    assert codegen.CFLAGS == (*BASE_FLAGS, *STRICT_WARNINGS)
    assert {"-Wdouble-promotion", "-Wfloat-conversion", "-Werror", "-pedantic"} <= set(STRICT_WARNINGS)
    files = codegen.render(codegen.make_spec(ctrl, precision), bench=True, reference=True)
    paths = codegen.write_tree(files, tmp_path)
    for p in paths:
        if p.suffix == ".c":  # every translation unit: the law, the harness and the reference law
            build_executable([p], tmp_path / f"{p.stem}.o", flags=codegen.CFLAGS, extra=("-c",))
    proc = subprocess.run([codegen.build.compiler(), *BASE_FLAGS, *STRICT_WARNINGS, "-fsyntax-only", "-x", "c",
                           str(tmp_path / "cartpole.h")], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr  # the header stands alone
    if shutil.which("nm"):  # the law's object calls nothing: no undefined symbol at all
        nm = subprocess.run(["nm", "-u", str(tmp_path / "cartpole.o")], capture_output=True, text=True, check=True)
        assert nm.stdout.strip() == "", nm.stdout


@pytest.mark.needs_cc
@pytest.mark.parametrize("plant", [pytest.param(p, marks=pytest.mark.xdist_group(p)) for p in sorted(plants.LIBRARY)])
@pytest.mark.parametrize("precision", ["double", "single"])
def test_law_object_code_has_no_conditional_branch(library_controllers, tmp_path, plant, precision):
    """'No branch on the state' is a property of the x86-64 object code (and of the Cortex-M code when the
    cross compiler is there): the disassembly of <plant>_control has no conditional branch and no call."""
    ctrl = library_controllers[plant]
    codegen.write_tree(codegen.render(codegen.make_spec(ctrl, precision)), tmp_path)
    obj = tmp_path / f"{plant}.o"
    build_executable([tmp_path / f"{plant}.c"], obj, flags=codegen.CFLAGS, extra=("-c",))
    bad, external, n = branches_and_calls(disassembly(obj), f"{plant}_control")
    assert n > 50 and bad == [] and external == set(), (bad, external)
    if shutil.which("arm-none-eabi-gcc") and shutil.which("arm-none-eabi-objdump"):
        from lmict.codegen.embedded import ARM_CFLAGS, TARGETS

        for t in TARGETS.values():
            aobj = tmp_path / f"{plant}-{t.name}.o"
            subprocess.run(["arm-none-eabi-gcc", *t.flags, *ARM_CFLAGS, "-c", str(tmp_path / f"{plant}.c"), "-o",
                            str(aobj)], check=True)
            bad, external, n = branches_and_calls(disassembly(aobj, "arm-none-eabi-objdump"), f"{plant}_control")
            assert n > 50 and bad == [], (t.name, bad)
            # double on the single-precision FPU of the M4F is software floating point (libgcc's __aeabi_d*,
            # which do branch on the data); otherwise nothing outside the object is called
            soft = t.name == "cortex-m4f" and precision == "double"
            assert all(e.startswith("__aeabi_d") for e in external) if soft else external == set(), external


def _harness(ctrl, tmp_path, flags, extra=()):
    files = codegen.render(codegen.make_spec(ctrl), bench=True, reference=True)
    codegen.write_tree(files, tmp_path / "src")
    srcs = [tmp_path / "src" / n for n in (BENCH_FILE, "cartpole.c", REFERENCE_FILE)]
    return build_executable(srcs, tmp_path / "harness", flags=flags, extra=extra)


@pytest.mark.needs_cc
@pytest.mark.valgrind
def test_memcheck_clean(ctrl, tmp_path):
    """The harness (box states, batch, NaN/inf self-test) runs clean under valgrind memcheck, or under
    ASan + UBSan when valgrind is missing."""
    if shutil.which("valgrind"):
        exe = _harness(ctrl, tmp_path, (*codegen.CFLAGS, "-g"))
        cmd = ["valgrind", "--tool=memcheck", "--error-exitcode=99", "--leak-check=full",
               "--errors-for-leak-kinds=definite,indirect", "-q", str(exe), "3000"]
    else:
        exe = _harness(ctrl, tmp_path, (*codegen.CFLAGS, "-g", "-O1"),
                       ("-fsanitize=address,undefined", "-fno-sanitize-recover=all"))
        cmd = [str(exe), "3000"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["nonfinite_selftest_ok"] is True
    assert out["reference_max_rel_diff"] < 1e-9  # the hand-written law is the same law


@pytest.mark.needs_cc
def test_run_bench_json(ctrl, tmp_path):
    res = codegen.run_bench(ctrl, n_calls=20_000, json_path=tmp_path / "codegen.json",
                            build_dir=tmp_path / "b", python_batch=2000, reference=True)
    saved = json.loads((tmp_path / "codegen.json").read_text())
    assert saved["c_step_ns"] == res["c_step_ns"]
    for key in ("c_step_ns", "reference_c_step_ns"):
        s = res[key]
        assert set(s) >= {"min", "median", "p90", "p99", "p999", "max"}
        assert 0 < s["min"] <= s["median"] <= s["p90"] <= s["p99"] <= s["p999"] <= s["max"]
    assert res["n_calls"] >= 20_000
    for key in ("c_batch_ns_per_state", "ctypes_single_ns", "ctypes_batch_ns_per_state", "casadi_call_ns",
                "casadi_map_ns_per_state"):
        assert res[key] > 0, key
    assert res["machine"]["cflags"] == list(codegen.CFLAGS) and res["machine"]["cpu"]
    assert res["nonfinite_selftest_ok"] is True and res["reference_max_rel_diff"] < 1e-9
    assert res["design_sha256"] == codegen.make_spec(ctrl).sha256
    assert res["goals"]["c_le_1.0x_reference"] is not None
    bare = codegen.run_bench(ctrl, n_calls=2000, build_dir=tmp_path / "c", python_batch=100, large_batch=100)
    assert bare["goals"]["c_le_1.0x_reference"] is None       # no baseline: n/a, not a pass
    assert np.isfinite(bare["c_step_ns"]["median"])
