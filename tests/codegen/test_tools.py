"""Warning flags, memcheck (valgrind, or ASan/UBSan without it) and the benchmark's JSON."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from lmict import codegen
from lmict.codegen.build import build_executable

REQUIRED_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")


@pytest.mark.needs_cc
@pytest.mark.parametrize("precision", ["double", "single"])
def test_builds_with_strict_warnings(ctrl, tmp_path, precision):
    assert codegen.CFLAGS == REQUIRED_FLAGS
    files = codegen.render(codegen.make_spec(ctrl, precision), bench=True, reference=precision == "double")
    paths = codegen.write_tree(files, tmp_path)
    extra = ("-Wshadow", "-Wstrict-prototypes", "-Wmissing-prototypes", "-Wundef")
    for p in paths:
        if p.suffix == ".c":  # every translation unit, including the harness and the reference law
            build_executable([p], tmp_path / f"{p.stem}.o", flags=(*REQUIRED_FLAGS, *extra), extra=("-c",))
    proc = subprocess.run([codegen.build.compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic",
                           "-fsyntax-only", "-x", "c", str(tmp_path / "cartpole.h")],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr  # the header stands alone


def _harness(ctrl, tmp_path, flags, extra=()):
    files = codegen.render(codegen.make_spec(ctrl), bench=True, reference=True)
    codegen.write_tree(files, tmp_path / "src")
    srcs = [tmp_path / "src" / n for n in ("bench.c", "cartpole.c", "cartpole_reference.c")]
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
    assert res["goals"]["c_within_1.1x_reference"] is not None
    bare = codegen.run_bench(ctrl, n_calls=2000, build_dir=tmp_path / "c", python_batch=100, large_batch=100)
    assert bare["goals"]["c_within_1.1x_reference"] is None       # no baseline: n/a, not a pass
