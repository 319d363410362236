"""Layering: no import circles among coopmj's modules, no module imports one of a layer
above its own, and the control layer stays pure.

Every import counts, also those inside functions (a lazy import hides a circle at run
time but not from a reader); only ``if TYPE_CHECKING:`` blocks are left out.
"""

from __future__ import annotations

import ast
import itertools
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "coopmj"


def _modules() -> dict[str, Path]:
    mods = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = path
    return mods


def _imports(mod: str, path: Path, mods: dict[str, Path]) -> set[str]:
    tree = ast.parse(path.read_text())
    hidden = {
        id(node)
        for branch in ast.walk(tree)
        if isinstance(branch, ast.If) and "TYPE_CHECKING" in ast.unparse(branch.test)
        for node in ast.walk(branch)
    }
    package = mod.split(".") if path.name == "__init__.py" else mod.split(".")[:-1]
    deps: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in hidden:
            continue
        if isinstance(node, ast.Import):
            deps.update(a.name for a in node.names if a.name in mods)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            name = ".".join(base + ([node.module] if node.module else []))
            submodules = {f"{name}.{a.name}" for a in node.names} & set(mods)
            deps.update(submodules)
            if name in mods and len(submodules) < len(node.names):  # names from the module
                deps.add(name)
    deps.discard(mod)
    return deps


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = itertools.count()

    def visit(v: str) -> None:
        index[v] = low[v] = next(counter)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    return {mod: _imports(mod, path, mods) for mod, path in mods.items()}


def test_no_import_circles():
    assert _cycles(_graph()) == []


def test_the_cycle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


LAYERS = (
    ("coopmj.kernels", "coopmj.fields", "coopmj.heap", "coopmj.resources", "coopmj.palette"),
    ("coopmj.control",),
    ("coopmj.aot",),
    ("coopmj.plants",),
    ("coopmj.scenario",),
    ("coopmj.sim",),
    ("coopmj.viz", "coopmj.sweep", "coopmj.figures"),
    ("coopmj.api",),
    ("coopmj.cli", "coopmj"),
)
"""coopmj's packages and top-level modules from the ground up (README.md, Layout)."""


def _unit(mod: str) -> str:
    """The package or top-level module of LAYERS that ``mod`` belongs to."""
    return ".".join(mod.split(".")[:2])


def test_every_module_has_a_layer():
    units = {u for layer in LAYERS for u in layer}
    assert {_unit(mod) for mod in _modules()} <= units


def test_no_module_imports_a_layer_above_its_own():
    """Imports run down the layers only; the packages of one layer import none of each
    other (the viewer, the sweeps and the figures each stand on the run alone)."""
    floor = {u: k for k, layer in enumerate(LAYERS) for u in layer}
    wrong = sorted(
        f"{mod} -> {dep}"
        for mod, deps in _graph().items()
        for dep in deps
        if _unit(dep) != _unit(mod) and floor[_unit(dep)] >= floor[_unit(mod)]
    )
    assert wrong == []


def test_the_kernels_are_the_ground_floor():
    """coopmj.kernels imports nothing else of the package (its digest keys numba's cache)."""
    for mod, deps in _graph().items():
        if mod.startswith("coopmj.kernels"):
            outside = {d for d in deps if not d.startswith("coopmj.kernels")}
            assert not outside, f"{mod} imports {sorted(outside)}"


def test_a_mujoco_run_imports_no_plotting_and_no_sparse_algebra(tmp_path):
    """``coopmj run`` of the main job with ``--no-figures`` never imports matplotlib (0.5 s)
    or scipy.sparse (0.2 s), nor with ``--quiet`` tqdm (0.1 s): what a run does not use, it
    does not pay for."""
    import subprocess
    import sys

    root = PACKAGE.parent
    code = (
        "import sys; from coopmj.cli import main; "
        f"main(['run', {str(root / 'scenarios' / 'mujoco_circle.yaml')!r}, '--no-figures', "
        f"'--quiet', '--out', {str(tmp_path / 'run')!r}, '--set', 'duration=0.5']); "
        "print(sorted(m for m in ('matplotlib', 'scipy.sparse', 'pandas', 'viser', 'tqdm') "
        "if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip().splitlines()[-1] == "[]", done.stdout


def test_no_function_takes_more_than_twelve_parameters():
    """Kernels take named records, not long positional lists (self and cls not counted)."""
    too_many = []
    for mod, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                a = node.args
                names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
                n = len(names) + (a.vararg is not None) + (a.kwarg is not None)
                n -= bool(names) and names[0] in ("self", "cls")
                if n > 12:
                    too_many.append(f"{mod}.{node.name}: {n}")
    assert too_many == []
