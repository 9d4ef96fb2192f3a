"""The layers of the package (docs/architecture.md), checked on the imports of its modules."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "rhofit"
#: what each layer must not import (fit reads no files; models and solvers are pure)
FORBIDDEN = {
    "fit": {"io", "studies", "plots", "pipeline", "verification", "cli"},
    "models": {"fit", "io", "studies", "plots", "pipeline", "verification", "solvers", "cli"},
    "solvers": {"fit", "io", "studies", "plots", "pipeline", "verification", "cli"},
    # io reads into the models' and the fit's value types (and checks a history with the
    # solvers' rule); plots draw tables (the flow windows are the studies' names)
    "io": {"studies", "plots", "pipeline", "verification", "cli"},
    "plots": {"fit", "solvers", "verification", "pipeline", "cli"},
}


def _imports(path: Path) -> set[str]:
    """The rhofit subpackages or modules a file imports (also inside functions)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        out |= {n.split(".")[1] for n in names if n.startswith("rhofit.")}
    return out


def test_each_layer_imports_only_the_layers_below_it():
    bad = []
    for layer, forbidden in FORBIDDEN.items():
        for path in sorted((PACKAGE / layer).rglob("*.py")):
            for target in _imports(path) & forbidden:
                bad.append(f"{path.relative_to(PACKAGE)} imports rhofit.{target}")
    assert not bad, "\n".join(bad)


def test_no_loose_modules_but_the_cli_and_the_package_face():
    loose = {p.name for p in PACKAGE.glob("*.py")}
    assert loose == {"__init__.py", "cli.py"}
