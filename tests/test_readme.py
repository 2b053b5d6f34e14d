"""The README's Python examples run as written."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _block(after: str, lang: str = "python") -> str:
    m = re.search(re.escape(after) + r".*?```" + lang + r"\n(.*?)```", README.read_text(), re.S)
    assert m, f"no {lang} block after {after!r} in README.md"
    return m.group(1)


def test_pipeline_example_runs_and_certifies(tmp_path, capsys):
    script = tmp_path / "pipeline.py"
    script.write_text(_block("## The pipeline"))
    ns = runpy.run_path(str(script))
    assert ns["design"].certificate.certified
    assert "CERTIFIED: True" in capsys.readouterr().out


def test_new_plant_example_builds_a_certified_design(tmp_path):
    from lmict import controller_for, resolve

    f = tmp_path / "myplant.py"
    f.write_text(_block("## A new plant, worked example"))
    problem = resolve(f"{f}:problem")
    assert problem.plant.name == "mypole" and problem.plant.m == 1
    assert problem.plant.units.of("de_s") == "m/s" and problem.plant.units.force("s") == "N"
    assert controller_for(problem).design.certificate.certified
