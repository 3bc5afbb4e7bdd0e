"""The layers of docs/architecture.md, checked on the source: every import of the
package points to its own layer or a lower one, and the integration layer imports
nothing of the pendulum (numpy, numba, the standard library and itself)."""

import ast
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "spatial_pendulum"
ARCHITECTURE = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"

#: Lowest first; a module may import its own layer and those before it. The same
#: table is in docs/architecture.md (checked below).
LAYERS = (
    ("base", ("_version", "_generated_files", "_cache")),
    ("integrate", ("integrate",)),
    ("errors", ("errors",)),
    ("symbolic", ("symbolic",)),
    ("model", ("model",)),
    ("simulation", ("simulation",)),
    ("io", ("io",)),
    ("analysis", ("analysis",)),
    ("chaos", ("chaos",)),
    ("orbits", ("orbits",)),
    ("validate", ("validate",)),
    ("viz", ("viz",)),
    ("reports", ("reports",)),
    ("explore", ("explore",)),
    ("cli", ("cli", "__main__")),  # __main__: python -m spatial_pendulum
    ("api", ("__init__",)),
)
RANK = {part: i for i, (_, parts) in enumerate(LAYERS) for part in parts}


def _layer(module: str) -> int:
    """Rank of ``spatial_pendulum.<part>...``."""
    part = module.split(".")[1] if "." in module else "__init__"
    return RANK[part]


def _modules():
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC.parent).with_suffix("")
        name = ".".join(rel.parts)
        yield name.removesuffix(".__init__") if name.endswith(".__init__") and \
            name != "spatial_pendulum.__init__" else name, path


def _imports(path: Path):
    """Every module named by an import statement (top level or inside functions)."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module
            if node.module == "spatial_pendulum":
                for a in node.names:
                    yield f"spatial_pendulum.{a.name}"


def test_every_module_has_a_layer():
    for name, _ in _modules():
        assert name == "spatial_pendulum" or name.split(".")[1] in RANK or \
            name == "spatial_pendulum.__init__", name


@pytest.mark.parametrize(("name", "path"), list(_modules()), ids=lambda v: str(v))
def test_imports_run_downwards(name, path):
    if name in ("spatial_pendulum", "spatial_pendulum.__init__"):
        return  # the facade re-exports from every layer, lazily
    own = _layer(name)
    for target in _imports(path):
        if target.startswith("spatial_pendulum.") or target == "spatial_pendulum":
            if target == "spatial_pendulum":
                continue
            assert _layer(target) <= own, f"{name} imports {target}, a higher layer"


def test_integrate_imports_nothing_of_the_pendulum():
    allowed_third_party = {"numpy", "numba"}
    stdlib = set(sys.stdlib_module_names) | {"__future__"}
    for name, path in _modules():
        if not name.startswith("spatial_pendulum.integrate"):
            continue
        for target in _imports(path):
            root = target.split(".")[0]
            if root == "spatial_pendulum":
                # the generator of its committed stage sums shares the generators'
                # command line (a development tool that knows no pendulum)
                ok = target.startswith("spatial_pendulum.integrate") or (
                    name.endswith(("dop853_codegen", "verner_codegen"))
                    and target == "spatial_pendulum._generated_files")
                assert ok, f"{name} imports {target}"
            else:
                assert root in allowed_third_party | stdlib, f"{name} imports {target}"


def test_the_map_in_the_docs_lists_the_layers_in_this_order():
    text = ARCHITECTURE.read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and "`" in line]
    listed = [r.split("|")[1].strip() for r in rows if r.split("|")[1].strip().isdigit()]
    names = [r.split("|")[2].strip().strip("`") for r in rows
             if r.split("|")[1].strip().isdigit()]
    assert listed == [str(i) for i in range(len(LAYERS))]
    assert names == [name for name, _ in LAYERS]


#: Where names of methods may stand together: the registry's own layer (solvers.py
#: is the registry; its backends name their kernels' modules) and the inlined
#: kernels compiled per generated right-hand side (model/kernels.py: kernel
#: families and their sources, not a choice among methods).
_METHOD_NAMES_ALLOWED = ("integrate/", "model/kernels.py")


def _method_name_lists(tree: ast.AST, names: frozenset[str]) -> list[tuple[int, str]]:
    """Literals (tuple, list, set, dict keys) holding two or more method names, and
    comparisons of anything with a method name (``== "rk4"``, ``!= "midpoint"``)."""
    found = []
    for node in ast.walk(tree):
        items: list[ast.AST] = []
        if isinstance(node, ast.Tuple | ast.List | ast.Set):
            items = list(node.elts)
        elif isinstance(node, ast.Dict):
            items = [k for k in node.keys if k is not None]
        hits = [i.value for i in items if isinstance(i, ast.Constant) and i.value in names]
        if len(hits) >= 2:
            found.append((node.lineno, f"a literal of method names {hits}"))
        if isinstance(node, ast.Compare) and any(isinstance(op, ast.Eq | ast.NotEq)
                                                 for op in node.ops):
            for side in (node.left, *node.comparators):
                if isinstance(side, ast.Constant) and side.value in names:
                    found.append((node.lineno, f"a comparison with {side.value!r}"))
    return found


def test_no_closed_list_of_method_names_outside_the_registry():
    """What is known about a method is declared on its solver class (issue 23):
    outside integrate/, no module lists method names or tests for one by name
    (defaults such as method="dop853" are single names and allowed)."""
    from spatial_pendulum.integrate import SOLVERS

    names = frozenset(SOLVERS)
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel.startswith(_METHOD_NAMES_ALLOWED) or rel.startswith("model/_"):
            continue  # the registry's layer, kernels, generated files
        for line, what in _method_name_lists(ast.parse(path.read_text()), names):
            offenders.append(f"{rel}:{line}: {what}")
    assert offenders == []


def test_the_closed_list_check_finds_them():
    """The check above on the code it replaced: the tables and tests by name."""
    names = frozenset(("rk4", "dop853", "midpoint", "gauss4"))
    code = ('SWEEP_METHODS = ("rk4", "dop853", "midpoint")\n'
            'STYLE = {"rk4": ("C0", "o"), "gauss4": ("C8", "h")}\n'
            'if solver.name == "midpoint":\n    pass\n'
            'x = method != "rk4"\n'
            'def f(method="dop853"):\n    return [method, "other"]\n')
    found = _method_name_lists(ast.parse(code), names)
    assert sorted(line for line, _ in found) == [1, 2, 3, 5]  # not the default, line 6
