"""Fuzzing the compiled law under ASan + UBSan (issue 10): 10^5 random and extreme states per plant and
precision, every extreme value in every slot.  Never a finite-input status >= 0 with a non-finite tau,
never a non-zero tau with a negative status, -1 exactly for a non-finite input."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from lmict import codegen
from lmict.codegen.build import build_executable
from lmict.symbolic.library import plants

pytestmark = pytest.mark.needs_cc

DRIVER = r"""
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "@NAME@.h"

typedef @NAME@_real real;
static unsigned long long state = 0x9E3779B97F4A7C15ULL;
static unsigned long long next(void) {
  state ^= state << 13; state ^= state >> 7; state ^= state << 17;
  return state;
}
static double uniform(void) { return (double)(next() >> 11) * (1.0 / 9007199254740992.0); }

int main(int argc, char **argv) {
  const long n = argc > 1 ? atol(argv[1]) : 100000;
  const double huge = @HUGE@, tiny = @TINY@;
  const double special[] = {huge, -huge, 1e308, -1e308, 1e300, -1e300, 1e38, -1e38, 1e20, -1e20, 1e3, -1e3,
                            tiny, -tiny, 1e-300, -1e-300, 0.0, -0.0, NAN, -NAN, INFINITY, -INFINITY};
  const int nspecial = (int)(sizeof special / sizeof special[0]);
  long bad_tau = 0, bad_zero = 0, bad_code = 0, counts[4] = {0, 0, 0, 0}, i;
  for (i = 0; i < n; ++i) {
    real x[@MACRO@_NX], tau[@MACRO@_NU];
    int k, j, finite = 1;
    @NAME@_status st;
    const int mode = (int)(next() % 4);  /* 0: in the box, 1: one special slot, 2: several, 3: anything */
    for (k = 0; k < @MACRO@_NX; ++k) {
      const int p = @NAME@_perm[k];
      const double lo = (double)@NAME@_ebar_lower[k], hi = (double)@NAME@_ebar_upper[k];
      x[p] = (real)(-(lo + (hi - lo) * uniform()));
    }
    if (mode == 1) x[next() % @MACRO@_NX] = (real)special[next() % (unsigned)nspecial];
    if (mode == 2)
      for (k = 0; k < @MACRO@_NX; ++k)
        if (next() % 3 == 0) x[k] = (real)special[next() % (unsigned)nspecial];
    if (mode == 3)
      for (k = 0; k < @MACRO@_NX; ++k)
        x[k] = (real)((next() % 2 ? 1 : -1) * pow(10.0, 640.0 * uniform() - 330.0));
    for (k = 0; k < @MACRO@_NX; ++k) finite &= isfinite(x[k]) ? 1 : 0;
    st = @NAME@_control(x, tau);
    for (j = 0; j < @MACRO@_NU; ++j) {
      if (st >= 0 && !isfinite(tau[j])) ++bad_tau;
      if (st < 0 && tau[j] != 0) ++bad_zero;
    }
    if ((st == @MACRO@_STATUS_NONFINITE_INPUT) == (finite != 0)) ++bad_code;
    if (st < -2 || (st >= 0 && st >> (@MACRO@_STATUS_ELLIPSOID_BIT + 1))) ++bad_code;
    counts[st == -1 ? 0 : st == -2 ? 1 : st == 0 ? 2 : 3]++;
  }
  printf("%ld %ld %ld %ld %ld %ld %ld\n", bad_tau, bad_zero, bad_code, counts[0], counts[1], counts[2], counts[3]);
  return bad_tau || bad_zero || bad_code;
}
"""

PLANTS = [*sorted(plants.LIBRARY), "chain8"]  # every library plant and the 8-DOF chain of tests/plant8.py


@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("plant", [pytest.param(p, marks=pytest.mark.xdist_group(p)) for p in PLANTS])
def test_fuzzed_law_keeps_its_contract(library_controllers, tmp_path, plant, precision):
    ctrl = library_controllers[plant]
    spec = codegen.make_spec(ctrl, precision)
    codegen.write_tree(codegen.render(spec), tmp_path)
    huge, tiny = ("DBL_MAX", "4.9406564584124654e-324") if precision == "double" else ("FLT_MAX", "1.40129846e-45")
    (tmp_path / "fuzz.c").write_text(DRIVER.replace("@NAME@", spec.name).replace("@MACRO@", spec.macro)
                                     .replace("@HUGE@", huge).replace("@TINY@", tiny))
    exe = build_executable([tmp_path / "fuzz.c", tmp_path / f"{spec.name}.c"], tmp_path / "fuzz",
                           flags=("-std=c99", "-O1", "-g", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror"),
                           extra=("-fsanitize=address,undefined,float-cast-overflow", "-fno-sanitize-recover=all"))
    proc = subprocess.run([str(exe), "100000"], capture_output=True, text=True, check=False, timeout=600)
    assert proc.returncode == 0 and "runtime error" not in proc.stderr, (proc.stdout, proc.stderr[-3000:])
    bad_tau, bad_zero, bad_code, n_input, n_law, n_inside, n_outside = map(int, proc.stdout.split())
    assert (bad_tau, bad_zero, bad_code) == (0, 0, 0)
    # every branch of the contract was exercised
    assert n_input > 1000 and n_law > 100 and n_outside > 1000, proc.stdout
    if ctrl.nx <= 6:  # in more dimensions the ellipsoid is a sliver of the box: random box states miss it
        assert n_inside > 0, proc.stdout


@pytest.mark.needs_cc
@pytest.mark.parametrize("plant", [pytest.param(p, marks=pytest.mark.xdist_group(p)) for p in sorted(plants.LIBRARY)])
def test_every_library_plant_compiled_matches_the_python_law(library_controllers, tmp_path, plant):
    """Each library plant's certified design, compiled at -O2, equals the Python law to 1e-12 max(1, |tau|)
    at box states (issue 11: every new design's C checked against the Python reference)."""
    from lmict.codegen.states import box_states

    ctrl = library_controllers[plant]
    codegen.generate(ctrl, tmp_path / "src")
    lib = codegen.load(codegen.build_shared(tmp_path / "src", tmp_path / "build"))
    X = box_states(ctrl, 2000, seed=3)
    tau, status = lib.control_batch(np.ascontiguousarray(X))[:2]
    ref = ctrl.evaluate(X)
    assert np.all(np.abs(tau - ref["tau"]) <= 1e-12 * np.maximum(1.0, np.abs(ref["tau"])))
    assert np.array_equal(np.asarray(status).ravel(), ref["status"])
