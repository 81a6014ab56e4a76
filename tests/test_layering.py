"""core/ is a layered numerical library: no web layer, every import pointing down, no cycle.

The layers are listed in docs/architecture.md; a module of a layer may import modules of lower
layers only, modules of one layer may import each other as long as no cycle forms. Imports under
``if TYPE_CHECKING:`` (annotations only) are not counted. A new module must be given a layer here
(and in the architecture document) before the test passes.
"""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "core"

#: Lowest first: the pipeline (vehicles and bridge → what a station sees → simulation →
#: identification → the field → case workflows → studies). A package's modules all sit in its
#: layer; keep in step with docs/architecture.md.
LAYERS = [
    ("foundation", {"core.errors", "core.fileio", "core._compiled"}),
    ("vehicles", {"core.vehicles"}),
    ("bridge", {"core.bridge"}),
    ("responses", {"core.responses"}),
    ("simulation", {"core.simulation"}),
    ("identification", {"core.identification"}),
    ("field", {"core.field"}),
    ("cases", {"core.cases"}),
    ("weigh-in-motion", {"core.wim"}),
    ("studies", {"core.studies"}),
    ("public API", {"core", "core.warm"}),
]


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    rel = Path(*name.split("."))
    return (ROOT / rel).with_suffix(".py").exists() or (ROOT / rel / "__init__.py").exists()


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return skip


def core_imports(annotations: bool = False) -> dict[str, set[str]]:
    """Module → the core modules it imports at run time (module level or inside functions), and
    with ``annotations`` also those imported for annotations only (``if TYPE_CHECKING:``)."""
    graph = {}
    for path in sorted(CORE.rglob("*.py")):
        name = _module_name(path)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = set() if annotations else _type_checking_nodes(tree)
        deps = set()
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name.split(".")[0] == "core")
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target.split(".")[0] != "core":
                    continue
                for alias in node.names:  # "from . import x" imports the submodule x
                    sub = f"{target}.{alias.name}"
                    deps.add(sub if _is_module(sub) else target)
        deps.discard(name)
        graph[name] = deps
    return graph


def _layer_of() -> dict[str, int]:
    """Every core module → its layer's index: a listed module, or any module of a listed package."""
    listed = {m: i for i, (_, mods) in enumerate(LAYERS) for m in mods}
    out = {}
    for module in core_imports():
        parts = module.split(".")
        owner = next((".".join(parts[:k]) for k in range(len(parts), 0, -1) if ".".join(parts[:k]) in listed
                      and (k == len(parts) or _is_package(".".join(parts[:k])))), None)
        if owner is not None:
            out[module] = listed[owner]
    return out


def _is_package(name: str) -> bool:
    return (ROOT / Path(*name.split(".")) / "__init__.py").exists()


def test_every_core_module_has_a_layer():
    missing = sorted(set(core_imports()) - set(_layer_of()))
    assert not missing, f"give these modules a layer in tests/test_layering.py and docs/architecture.md: {missing}"


def test_core_imports_point_down():
    layer = _layer_of()
    upward = [f"{a} ({LAYERS[layer[a]][0]}) imports {b} ({LAYERS[layer[b]][0]})"
              for a, deps in core_imports().items() for b in sorted(deps)
              if a in layer and b in layer and layer[b] > layer[a]]
    assert not upward, "imports going up:\n" + "\n".join(upward)


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` as a list of modules (first = last), or None."""
    state: dict[str, int] = {}  # 1 = on the current path, 2 = done
    path: list[str] = []

    def visit(node):
        state[node] = 1
        path.append(node)
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                return path[path.index(dep):] + [dep]
            if dep not in state:
                found = visit(dep)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


@pytest.mark.parametrize("annotations", [False, True], ids=["run time", "with annotation-only imports"])
def test_core_has_no_import_cycle(annotations):
    """No cycle, not even through an import made for annotations only: two modules that need each
    other's names belong in one module, or their shared part in a third."""
    cycle = find_cycle(core_imports(annotations))
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


@pytest.mark.parametrize("graph, cyclic", [({"a": {"b"}, "b": {"c"}, "c": set()}, False),
                                           ({"a": {"b"}, "b": {"c"}, "c": {"a"}}, True)])
def test_the_cycle_finder_finds_cycles(graph, cyclic):
    assert (find_cycle(graph) is not None) == cyclic


def test_core_imports_no_web_layer():
    code = ("import sys, core, core.cases.case, core.simulation.solver, core.vehicles.road, core.bridge.plate, "
            "core.bridge.modal_file, core.bridge.cache, core.identification, core.cases.measurements, "
            "core.field.model, core.studies.accuracy, core.studies.table2; "
            "bad = [m for m in ('app', 'fastapi', 'pydantic', 'starlette') if m in sys.modules]; "
            "print(','.join(bad)); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, f"core imported: {proc.stdout.strip()} {proc.stderr[-500:]}"


def test_app_uses_core_only_through_its_public_api():
    """app/ imports ``core`` (the names core/__init__ exports), never a core submodule."""
    reaching = []
    for path in sorted((ROOT / "app").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("core."):
                reaching.append(f"{path.relative_to(ROOT)}:{node.lineno} from {node.module}")
            elif isinstance(node, ast.Import):
                reaching += [f"{path.relative_to(ROOT)}:{node.lineno} import {a.name}" for a in node.names
                             if a.name.startswith("core.")]
    assert not reaching, "app/ reaches into core's modules:\n" + "\n".join(reaching)


def test_every_public_name_resolves_and_import_core_is_light():
    code = ("import sys, core; light = 'core.simulation.solver' not in sys.modules and 'scipy' not in sys.modules; "
            "[getattr(core, n) for n in core.__all__]; print(light); sys.exit(0 if light else 1)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-800:]


def test_identification_needs_no_integrator():
    """Inverting records needs the model, its influence surfaces and modal responses, not the solver."""
    graph = core_imports()
    seen, todo = set(), [m for m in graph if m.startswith("core.identification")]
    while todo:  # everything the identification package reaches
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo += [d for d in graph.get(m, ()) if d != "core"]
    assert not any(m.startswith("core.simulation") for m in seen), "core.identification reaches core.simulation"
