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
