"""The house's rules (issue 23), checked on the source: layers, no import cycle, sizes, numpydoc, one version.

The package is read as text (``ast``), not imported, so that a function-level import counts as much as one at
the top of a module: ``import`` inside a function is still a dependency, only a later one. Imports under
``if TYPE_CHECKING:`` are left out: they are annotations, never executed.

The layers, from the ground up, are :data:`SYMBOLIC_LAYERS` (sub-packages of ``symbolic/``, and the modules at
its root), then :data:`CODEGEN_LAYERS` (modules of ``codegen/``), then the command line (``src/lmict``). A
module may import from its own sub-package (without a cycle) and from any layer below its own, never above. A
new module goes in the sub-package whose job it does; a new sub-package or codegen module must be placed in
these lists, which is the point: its place is decided, not discovered.
"""

from __future__ import annotations

import ast
import re
import tomllib
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = {"lmict.symbolic": ROOT / "symbolic", "lmict.codegen": ROOT / "codegen", "lmict": ROOT / "src" / "lmict"}

# bottom first; "errors", "pipeline" and "__init__" are modules at symbolic/'s root, the others sub-packages
SYMBOLIC_LAYERS = ["errors", "base", "expr", "text", "intervals", "model", "machine", "problem", "sector", "design",
                   "evaluate", "sampled", "robust", "tracking", "files", "library", "pipeline", "__init__"]
CODEGEN_LAYERS = ["ctext", "states", "api", "sources", "handwritten", "build", "bench", "linkmap", "embedded",
                  "montecarlo", "basin", "tracking", "trackrun", "tree", "__init__"]
MAX_MODULES_PER_FOLDER = 15
MAX_FUNCTION_LINES = 100


def _modules() -> dict[str, tuple[Path, bool]]:
    """Every module of the package: dotted name -> (file, is a package ``__init__``)."""
    out: dict[str, tuple[Path, bool]] = {}
    for pkg, folder in SOURCES.items():
        for f in sorted(folder.rglob("*.py")):
            parts = list(f.relative_to(folder).with_suffix("").parts)
            if pkg == "lmict" and parts[0] in ("symbolic", "codegen"):
                continue
            ispkg = parts[-1] == "__init__"
            if ispkg:
                parts = parts[:-1]
            out[".".join([pkg, *parts])] = (f, ispkg)
    return out


def _type_checking_nodes(tree: ast.Module) -> set[int]:
    """ids of the import nodes under ``if TYPE_CHECKING:``."""
    skip: set[int] = set()
    for node in ast.walk(tree):      # exactly `if TYPE_CHECKING:` (or typing.TYPE_CHECKING), its body only
        if isinstance(node, ast.If) and ast.unparse(node.test) in ("TYPE_CHECKING", "typing.TYPE_CHECKING"):
            for sub in node.body:
                skip.update(id(n) for n in ast.walk(sub))
    return skip


def _dynamic_import(node: ast.AST) -> str | None:
    """The module a call ``importlib.import_module("...")`` / ``__import__("...")`` names by a constant, if any."""
    if isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
            and isinstance(node.args[0].value, str):
        fn = ast.unparse(node.func)
        if fn in ("import_module", "importlib.import_module", "__import__"):
            return node.args[0].value
    return None


def _imports(name: str, path: Path, ispkg: bool, modules: dict) -> dict[str, int]:
    """The package modules one module imports (anywhere in it) -> the line of the first such import."""
    tree = ast.parse(path.read_text())
    skip = _type_checking_nodes(tree)
    found: dict[str, int] = {}
    here = name.split(".") if ispkg else name.split(".")[:-1]
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        targets: list[str] = []
        dynamic = _dynamic_import(node)
        if dynamic is not None:
            targets = [dynamic]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(here[: len(here) - node.level + 1] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in modules]
            targets = subs if len(subs) == len(node.names) else [base, *subs]
        for t in targets:
            while t and t not in modules:         # `import lmict.symbolic.x.y` names the module x.y or x
                t = t.rpartition(".")[0]
            if t and t != name and t.startswith("lmict"):
                found.setdefault(t, node.lineno)
    return found


def _layer(name: str) -> tuple[int, int, str]:
    """(tier, layer, group) of a module: symbolic < codegen < command line; its group is its sub-package."""
    if name == "lmict.symbolic" or name.startswith("lmict.symbolic."):
        rest = name.removeprefix("lmict.symbolic").lstrip(".").split(".")
        top = rest[0] or "__init__"
        if top not in SYMBOLIC_LAYERS:
            pytest.fail(f"{name}: symbolic/{top} has no place in SYMBOLIC_LAYERS (tests/test_architecture.py)")
        group = f"lmict.symbolic.{top}" if len(rest) > 1 or (top not in ("errors", "pipeline", "__init__")) else name
        return 0, SYMBOLIC_LAYERS.index(top), group
    if name == "lmict.codegen" or name.startswith("lmict.codegen."):
        top = name.removeprefix("lmict.codegen").lstrip(".").split(".")[0] or "__init__"
        if top not in CODEGEN_LAYERS:
            pytest.fail(f"{name}: codegen/{top}.py has no place in CODEGEN_LAYERS (tests/test_architecture.py)")
        return 1, CODEGEN_LAYERS.index(top), name
    return 2, 0, "lmict"


@pytest.fixture(scope="module")
def graph() -> dict[str, dict[str, int]]:
    mods = _modules()
    return {name: _imports(name, path, ispkg, mods) for name, (path, ispkg) in mods.items()}


def _cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(graph[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            nxt = next(it, None)
            if nxt is not None:
                if nxt not in graph:
                    continue
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on.add(nxt)
                    work.append((nxt, iter(graph[nxt])))
                elif nxt in on:
                    low[v] = min(low[v], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_the_walker_sees_function_level_imports_and_cycles(tmp_path):
    """The checks below can fail: a cycle and an upward import hidden in a function are found."""
    f = tmp_path / "probe.py"
    f.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..library import plants\n"
                 "def f():\n    from ..design.synthesis import synthesize\n"
                 "if not TYPE_CHECKING:\n    from ..evaluate import figures\n"
                 "import importlib\nm = importlib.import_module('lmict.symbolic.files.report')\n")
    mods = {"lmict.symbolic.sector.probe": (f, False), "lmict.symbolic.design.synthesis": (f, False),
            "lmict.symbolic.library.plants": (f, False), "lmict.symbolic.evaluate.figures": (f, False),
            "lmict.symbolic.files.report": (f, False)}
    assert _imports("lmict.symbolic.sector.probe", f, False, mods) == {
        "lmict.symbolic.design.synthesis": 5, "lmict.symbolic.evaluate.figures": 7, "lmict.symbolic.files.report": 9}
    assert _cycles({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}}) == [["a", "b", "c"]]

    assert _layer("lmict.symbolic.design.synthesis")[1] > _layer("lmict.symbolic.sector.inversion")[1]
    assert _layer("lmict.codegen.sources")[0] > _layer("lmict.symbolic.pipeline")[0]


def test_no_import_cycle(graph):
    cycles = _cycles(graph)
    assert not cycles, "import cycles (a module reaches itself through its imports): " + "; ".join(
        " <-> ".join(c) for c in cycles)


def test_no_import_from_a_higher_layer(graph):
    upward = []
    for a, deps in graph.items():
        la = _layer(a)
        for b, line in deps.items():
            lb = _layer(b)
            if lb[2] != la[2] and lb[:2] >= la[:2]:
                upward.append(f"{a} (line {line}) imports {b}")
    assert not upward, "imports from a layer not below the importer's:\n" + "\n".join(sorted(upward))


def test_no_folder_holds_more_than_15_modules():
    big = {}
    for folder in SOURCES.values():
        for d in [folder, *[p for p in folder.rglob("*") if p.is_dir() and p.name != "__pycache__"]]:
            n = len([f for f in d.glob("*.py") if f.name != "__init__.py"])
            if n > MAX_MODULES_PER_FOLDER:
                big[str(d.relative_to(ROOT))] = n
    assert not big, f"folders of more than {MAX_MODULES_PER_FOLDER} modules: {big}"


def _functions(tree: ast.Module):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node


def test_no_function_exceeds_100_lines():
    long = []
    for folder in SOURCES.values():
        for f in folder.rglob("*.py"):
            for fn in _functions(ast.parse(f.read_text())):
                n = fn.end_lineno - fn.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{f.relative_to(ROOT)}:{fn.lineno} {fn.name} ({n} lines)")
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(long)


def test_one_version_and_the_exports():
    import lmict

    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert lmict.__version__ == version
    assert issubclass(lmict.LmictError, Exception)
    assert callable(lmict.design_tracking)
    from lmict.symbolic import errors

    for name in errors.__all__:        # every named error is reachable from the top
        assert getattr(lmict, name) is getattr(errors, name)


# ------------------------------------------------------------------------------------------ numpydoc
_SECTION = re.compile(r"^\s*(Parameters|Returns|Yields|Raises|Attributes|Notes|Examples|See Also)\n\s*-{3,}\s*$",
                      re.MULTILINE)


def _sections(doc: str) -> dict[str, str]:
    """The numpydoc sections of a docstring: title -> body."""
    out = {}
    marks = list(_SECTION.finditer(doc))
    for i, m in enumerate(marks):
        end = marks[i + 1].start() if i + 1 < len(marks) else len(doc)
        out[m.group(1)] = doc[m.end():end]
    return out


def _documented_names(body: str) -> set[str]:
    """Names at the head of entries (``name : type`` or ``name``) in a Parameters / Attributes section."""
    names = set()
    lines = body.splitlines()
    indent = min((len(ln) - len(ln.lstrip()) for ln in lines if ln.strip()), default=0)
    for ln in lines:
        if ln.strip() and len(ln) - len(ln.lstrip()) == indent:
            head = ln.strip().split(" : ")[0]
            for part in head.split(","):
                names.add(part.strip().lstrip("*"))
    return names


def _raises_directly(fn: ast.AST) -> bool:
    """A ``raise SomeError(...)`` in the function's own body (not in a nested function), other than a re-raise."""
    todo = list(ast.iter_child_nodes(fn))
    while todo:
        n = todo.pop()
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            continue
        if isinstance(n, ast.Raise) and n.exc is not None:
            return True
        todo.extend(ast.iter_child_nodes(n))
    return False


def _returns_value(fn: ast.AST) -> bool:
    todo = list(ast.iter_child_nodes(fn))
    while todo:
        n = todo.pop()
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            continue
        if isinstance(n, ast.Return) and n.value is not None and not (
                isinstance(n.value, ast.Constant) and n.value.value is None):
            return True
        if isinstance(n, (ast.Yield, ast.YieldFrom)):
            return True
        todo.extend(ast.iter_child_nodes(n))
    return False


def _is_property(fn: ast.AST) -> bool:
    return any(ast.unparse(d).endswith(("property", "cached_property", ".setter")) for d in fn.decorator_list)


def _doc_problems(path: Path) -> list[str]:
    """What the numpydoc rule finds missing on the public names of one module."""
    problems = []
    tree = ast.parse(path.read_text())
    rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name

    def check_function(fn, where: str, method: bool) -> None:
        doc = ast.get_docstring(fn)
        if not doc:
            problems.append(f"{where}: no docstring")
            return
        if _is_property(fn):
            return                              # a property is documented as the attribute it is
        sec = _sections(doc)
        args = [a.arg for a in [*fn.args.posonlyargs, *fn.args.args, *fn.args.kwonlyargs]]
        if method and args and args[0] in ("self", "cls"):
            args = args[1:]
        args += [a.arg for a in (fn.args.vararg, fn.args.kwarg) if a is not None]
        if args:
            missing = set(args) - _documented_names(sec.get("Parameters", ""))
            if missing:
                problems.append(f"{where}: Parameters lacks {', '.join(sorted(missing))}")
        if _returns_value(fn) and "Returns" not in sec and "Yields" not in sec:
            problems.append(f"{where}: no Returns section")
        if _raises_directly(fn) and "Raises" not in sec:
            problems.append(f"{where}: raises, but has no Raises section")

    def check_class(cls: ast.ClassDef, where: str) -> None:
        doc = ast.get_docstring(cls)
        if not doc:
            problems.append(f"{where}: no docstring")
        for n in cls.body:
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and not n.name.startswith("_"):
                check_function(n, f"{where}.{n.name}", method=True)
            elif isinstance(n, ast.ClassDef) and not n.name.startswith("_"):
                check_class(n, f"{where}.{n.name}")

    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not node.name.startswith("_"):
            check_function(node, f"{rel}:{node.name}", method=False)
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            check_class(node, f"{rel}:{node.name}")
    return problems


def test_the_docstring_rule_can_fail(tmp_path):
    f = tmp_path / "probe.py"
    text = ('def f(a, b):\n    """One line.\n\n    Parameters\n    ----------\n    a : int\n        A.\n    """\n'
            '    if a:\n        raise ValueError(a)\n    return a + b\n')
    f.write_text(text)
    found = _doc_problems(f)
    assert any("lacks b" in p for p in found) and any("Returns" in p for p in found) and any(
        "Raises" in p for p in found), found


def test_every_public_name_has_numpydoc_sections():
    """Parameters naming every argument, Returns when a value is returned, Raises when one is raised."""
    problems = []
    for folder in SOURCES.values():
        for f in sorted(folder.rglob("*.py")):
            problems += _doc_problems(f)
    assert not problems, f"{len(problems)} public names lack numpydoc sections:\n" + "\n".join(problems)


def test_modules_of_a_group_share_one_layer(graph):
    """Sanity: every module the walker found is placed (symbolic, codegen or the command line)."""
    by_group = defaultdict(list)
    for name in graph:
        by_group[_layer(name)[2]].append(name)
    assert "lmict.symbolic.design" in by_group and "lmict.codegen.sources" in by_group
