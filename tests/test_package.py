"""One import name, the model apart from the design problem, and the layout rules of the package."""

from __future__ import annotations

import ast
import importlib.metadata
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted([*ROOT.glob("src/lmict/**/*.py"), *ROOT.glob("symbolic/**/*.py"), *ROOT.glob("codegen/**/*.py")])


def test_the_distribution_installs_one_top_level_name():
    dist = importlib.metadata.distribution("lmict")
    top = (dist.read_text("top_level.txt") or "").split()
    assert top == ["lmict"]
    # and nothing else is importable from a neutral folder: no `symbolic`, no `codegen` on sys.path
    probe = ("import importlib.util as u, lmict, lmict.symbolic, lmict.codegen, lmict.cli;"
             "print(u.find_spec('symbolic'), u.find_spec('codegen'), lmict.codegen.__name__)")
    out = subprocess.run([sys.executable, "-c", probe], cwd="/", capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["None", "None", "lmict.codegen"]


def test_every_package_folder_is_listed_for_the_wheel():
    """pyproject's ``packages`` are exactly the package folders (``__init__.py``) and the template folder: an
    editable install imports an unlisted sub-package, a wheel would leave it out (``lmict.cli`` once was)."""
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    folders = {"lmict": ROOT / "src" / "lmict", "lmict.symbolic": ROOT / "symbolic", "lmict.codegen": ROOT / "codegen"}
    found = {"lmict.codegen.templates"}
    for pkg, folder in folders.items():
        for init in folder.rglob("__init__.py"):
            rel = init.parent.relative_to(folder).parts
            if pkg == "lmict" and rel[:1] in (("symbolic",), ("codegen",)):
                continue
            found.add(".".join([pkg, *rel]))
    assert set(meta["tool"]["setuptools"]["packages"]) == found
    assert meta["tool"]["setuptools"]["package-dir"] == {k: str(v.relative_to(ROOT)) for k, v in folders.items()}


def test_python_dash_m_lmict_runs_the_cli():
    out = subprocess.run([sys.executable, "-m", "lmict", "plants"], cwd="/", capture_output=True, text=True)
    assert out.returncode == 0 and "cartpole" in out.stdout and "double_cartpole" in out.stdout


def test_symbolic_never_imports_codegen_or_the_cli():
    for f in ROOT.glob("symbolic/**/*.py"):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                mod = ("." * node.level) + (node.module or "")
                assert "codegen" not in mod and "cli" not in mod.split("."), (f.name, mod)
            if isinstance(node, ast.Import):
                assert not any("codegen" in a.name for a in node.names), f.name


def test_no_code_outside_the_library_and_the_paper_compares_a_plant_name():
    allowed = set((ROOT / "symbolic" / "library").glob("*.py"))
    library = "|".join(["cartpole", "acrobot", "pendubot", "furuta", "double_cartpole", "reaction_wheel"])
    patterns = [re.compile(r"\b(plant|p|\w+\.plant)\.name\s*(==|!=|\bin\b)"),
                re.compile(r"(==|!=)\s*\w*\.?plant\.name\b"), re.compile(r"\bspec\.plant\s*(==|!=)"),
                re.compile(rf"(==|!=|\bin)\s*[\"'({{\[]*({library})[\"']"),
                re.compile(rf"[\"']({library})[\"']\s*(==|!=)")]
    for f in SOURCES:
        if f in allowed:
            continue
        for k, line in enumerate(f.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            if any(pt.search(code) for pt in patterns):
                pytest.fail(f"{f.relative_to(ROOT)}:{k} compares a plant name: {line.strip()}")


def test_the_rules_below_see_every_module():
    """The sources walked are every module of the sub-packages (a flat glob once missed them all)."""
    names = {f.relative_to(ROOT).as_posix() for f in SOURCES}
    assert {"symbolic/design/synthesis.py", "symbolic/library/plants.py", "codegen/sources.py",
            "src/lmict/cli/commands.py"} <= names


def test_modules_stay_small():
    for f in SOURCES:
        n = len(f.read_text().splitlines())
        assert n <= 650, f"{f.relative_to(ROOT)} has {n} lines"


def test_no_runtime_assert_and_no_bare_except():
    for f in SOURCES:
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            assert not isinstance(node, ast.Assert), f"{f.name}:{node.lineno} uses assert at run time"
            if isinstance(node, ast.ExceptHandler):
                assert node.type is not None, f"{f.name}:{node.lineno} has a bare except"


def test_no_cache_written_into_frozen_objects():
    for f in SOURCES:
        text = f.read_text()
        assert "__dict__.setdefault" not in text and "__dict__[" not in text, f.name


def test_every_raised_error_belongs_to_the_hierarchy():
    """Library code raises only lmict errors (which subclass built-ins), never a bare built-in."""
    builtin = {"ValueError", "TypeError", "RuntimeError", "ArithmeticError", "KeyError", "Exception",
               "AssertionError", "OSError", "IndexError", "NotImplementedError"}
    for f in SOURCES:
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
                fn = node.exc.func
                name = fn.id if isinstance(fn, ast.Name) else getattr(fn, "attr", "")
                if name in builtin:
                    # the one exception: argparse's type callables must raise ArgumentTypeError / ValueError
                    assert f.name == "options.py" and name in ("ValueError",), f"{f.name}:{node.lineno} raises {name}"


def test_the_library_plant_with_a_user_name_cartpole_designs_generically():
    """A user plant called 'cartpole' gets the generic problem, not the paper's (no special case)."""
    from lmict import Plant, plants, resolve

    lib = plants.cartpole()
    mine = Plant.from_equations(lib.q, lib.dq, lib.M_expr, lib.N_expr, actuated=["x"], params=dict(lib.params),
                                names=list(lib.names), name="cartpole")
    generic = resolve(mine)
    paper = resolve("cartpole", "paper")
    assert generic.spec.mu is None and generic.factorization == "auto" and not generic.spec.outputs
    assert paper.spec.mu == pytest.approx(21.6009) and paper.factorization == "paper"


def test_no_function_shadows_a_module_of_its_package():
    """``lmict.symbolic.evaluate.simulation`` is the module, never a function of the same name (and so on)."""
    import importlib
    import pkgutil
    import types

    for pkg_name in ("lmict.symbolic", "lmict.codegen", "lmict.cli"):
        pkg = importlib.import_module(pkg_name)
        for info in pkgutil.iter_modules(pkg.__path__):
            importlib.import_module(f"{pkg_name}.{info.name}")
            assert isinstance(getattr(pkg, info.name), types.ModuleType), f"{pkg_name}.{info.name} is shadowed"


def test_sources_compile_without_warnings():
    import warnings

    for f in SOURCES:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            compile(f.read_text(), str(f), "exec")


def test_one_version_and_every_error_class_exported():
    """pyproject's version is lmict.__version__; every error class of symbolic/errors.py (and so every error lmict
    raises) is importable from lmict, under LmictError."""
    import inspect
    import tomllib

    import lmict
    from lmict.symbolic import errors

    meta = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    assert meta["project"]["version"] == lmict.__version__
    classes = {n for n, c in inspect.getmembers(errors, inspect.isclass) if c.__module__ == errors.__name__}
    assert classes == set(errors.__all__)
    for name in classes:
        assert getattr(lmict, name) is getattr(errors, name) and issubclass(getattr(lmict, name), lmict.LmictError)
