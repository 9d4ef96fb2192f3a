"""The layers of the package (docs/architecture.md), checked on the imports of its modules."""

import ast
from dataclasses import replace
from pathlib import Path

import numpy as np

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


#: the largest module of rhofit (lines); docs/architecture.md
MAX_MODULE_LINES = 600


def test_the_modules_are_small():
    big = {
        str(p.relative_to(PACKAGE)): n
        for p in sorted(PACKAGE.rglob("*.py"))
        if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    }
    assert not big, f"modules of rhofit over {MAX_MODULE_LINES} lines: {big}"


def test_the_fit_never_asks_an_objective_what_it_is():
    """The objective interface is written down (rhofit.fit.objective): no getattr/hasattr
    probes in rhofit.fit, and no __getattr__ that forwards whatever is asked."""
    bad = []
    for path in sorted((PACKAGE / "fit").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id in ("getattr", "hasattr")
            ):
                bad.append(f"{path.name}:{node.lineno} calls {node.func.id}")
            if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
                bad.append(f"{path.name}:{node.lineno} defines __getattr__")
    assert not bad, "\n".join(bad)


def _objective_classes() -> set[type]:
    """Every class of rhofit.fit with an ``evaluate`` (what an objective is), by import."""
    import importlib
    import inspect

    found = set()
    for path in sorted((PACKAGE / "fit").glob("*.py")):
        module = importlib.import_module(f"rhofit.fit.{path.stem}".removesuffix(".__init__"))
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ == module.__name__ and "evaluate" in dir(cls):
                found.add(cls)
    return found


def test_every_objective_implements_the_interface():
    import inspect

    from rhofit.fit.budget import Budgeted
    from rhofit.fit.energy import EnergyObjective
    from rhofit.fit.kymograph import KymographObjective
    from rhofit.fit.objective import Objective
    from rhofit.fit.rheologies import _Energy, _Kymograph

    expected = {KymographObjective, EnergyObjective, _Kymograph, _Energy, Budgeted}
    classes = _objective_classes() - {Objective}
    assert expected <= classes
    for cls in classes:
        assert issubclass(cls, Objective), f"{cls.__name__} is no rhofit.fit.objective.Objective"
        assert not inspect.isabstract(cls), f"{cls.__name__} leaves {cls.__abstractmethods__}"
    assert KymographObjective.has_jacobian and not EnergyObjective.has_jacobian


def test_objectives_set_every_declared_member():
    """Objectives of a shipped kymograph and strain-energy cell, the comparison's and the
    budget's wrapper: every attribute the interface declares is set, and the optional terms
    are a registry whose reduced objectives are objectives too."""
    import math

    from rhofit.fit.budget import Budget, Budgeted
    from rhofit.fit.cell import _objective, cell_history
    from rhofit.fit.objective import Objective
    from rhofit.fit.optimize import FitOptions
    from rhofit.fit.rheologies import _Coords, _Kymograph
    from rhofit.io.cells import read_cell_data
    from rhofit.io.parameter_table import read_parameter_table
    from rhofit.io.sheet import read_cell_sheet

    root = PACKAGE.parents[1]
    table = read_parameter_table(root / "config" / "parameters.tsv")
    se = table["strain_energy"]
    lag = replace(se["lag_s"], scale="log10", lower=1.0, upper=300.0, nominal=20.0, estimate=True)
    drift = replace(se["drift_pJ_per_h"], estimate=True)
    table = table | {"strain_energy": se | {"lag_s": lag, "drift_pJ_per_h": drift}}
    cells = {c.cell_id: c for c in read_cell_sheet(root / "data/synthetic/cells.tsv", root=root)}
    kym = read_cell_data(cells["3T3_k01"]).record
    energy = read_cell_data(cells["3T3_s01"]).record
    options = FitOptions()
    specs = table["kymograph"]
    kv = _Coords("kelvin_voigt", "kymograph", specs, 1, specs["gamma_Pa_s_per_um2"].nominal)
    objectives = [
        _objective(kym, table, options),
        _objective(energy, table, options),
        _Kymograph(kym, "kelvin_voigt", kv, 1e-5, cell_history(kym, options)),
    ]
    objectives.append(Budgeted(objectives[1], Budget()))
    declared = [name for cls in Objective.__mro__ for name in getattr(cls, "__annotations__", {})]
    for obj in objectives:
        assert isinstance(obj, Objective)
        for name in declared:
            getattr(obj, name)  # raises if an objective leaves a declared member unset
        lo, hi, nom = obj.bounds()
        assert lo.size == len(obj.coords.names) and np.all(lo <= nom) and np.all(nom <= hi)
    assert list(objectives[1].terms) == ["drift_pJ_per_h", "lag_s"]  # the order of the tests
    reduced = objectives[3].without("drift_pJ_per_h")
    assert isinstance(reduced, Budgeted) and list(reduced.terms) == ["lag_s"]
    assert reduced.state is objectives[1].state  # one count of evaluations, one warm start
    assert objectives[1].terms["drift_pJ_per_h"].nuisance and objectives[1].drift
    assert not reduced.unwrapped.drift and reduced.n_nuisance == 0
    no_lag = objectives[1].without("lag_s")
    assert no_lag.coords.lag_value({"lag_s": 20.0}) == 0.0
    assert objectives[1].coords.lag_value({"lag_s": 20.0}) == 20.0  # the fit's is untouched
    assert math.isfinite(objectives[1].terms["drift_pJ_per_h"].unit)
