"""The code hashes that make the pipeline rerun what a code change affects."""

import shutil
from pathlib import Path

from rhofit.pipeline.provenance import CODE_PARTS, source_hash

PACKAGE = Path(__file__).resolve().parents[2] / "src" / "rhofit"


def test_a_solver_change_reruns_the_jobs_that_solve_and_no_others(tmp_path):
    copy = tmp_path / "rhofit"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = {kind: source_hash(parts, copy) for kind, parts in CODE_PARTS.items()}
    assert before == {kind: source_hash(parts, PACKAGE) for kind, parts in CODE_PARTS.items()}
    exact = copy / "solvers" / "exact.py"
    exact.write_text(exact.read_text() + "\n# a change\n")
    after = {kind: source_hash(parts, copy) for kind, parts in CODE_PARTS.items()}
    changed = {kind for kind in CODE_PARTS if after[kind] != before[kind]}
    assert changed == {"fit", "compare", "figures", "verification", "twod", "network", "design"}
    compare = copy / "fit" / "compare.py"  # the rheology comparison: its jobs only
    compare.write_text(compare.read_text() + "\n# a change\n")
    again = {kind: source_hash(parts, copy) for kind, parts in CODE_PARTS.items()}
    assert {kind for kind in CODE_PARTS if again[kind] != after[kind]} == {"compare"}
    script = copy / "pipeline" / "scripting.py"  # imported by every job's script
    script.write_text(script.read_text() + "\n# a change\n")
    assert all(source_hash(p, copy) != after[k] for k, p in CODE_PARTS.items())
    after = {kind: source_hash(parts, copy) for kind, parts in CODE_PARTS.items()}
    reader = copy / "io" / "sheet.py"
    reader.write_text(reader.read_text() + "\n# a change\n")
    again = {kind: source_hash(parts, copy) for kind, parts in CODE_PARTS.items()}
    assert all(again[k] != after[k] for k in CODE_PARTS)  # every job reads through io


def test_the_rules_carry_the_code_hash_of_what_they_run():
    root = PACKAGE.parents[1]
    rules = "".join(p.read_text() for p in (root / "workflow" / "rules").glob("*.smk"))
    for kind in CODE_PARTS:
        assert f'code=CODE["{kind}"]' in rules, kind


def test_every_code_part_names_a_file_or_folder_of_the_package():
    for kind, parts in CODE_PARTS.items():
        for part in parts:
            assert (PACKAGE / part).exists(), f"CODE_PARTS[{kind!r}]: {part} does not exist"


def test_the_fit_part_holds_every_module_of_the_fit_but_the_comparison():
    fit = {p.name for p in (PACKAGE / "fit").glob("*.py")}
    listed = {Path(p).name for p in CODE_PARTS["fit"] if p.startswith("fit/")}
    assert fit - listed == {"compare.py", "rheologies.py", "model_tables.py"}
    compare = {Path(p).name for p in CODE_PARTS["compare"] if p.startswith("fit/")}
    assert compare == fit  # the comparison runs every module of the fit


def test_the_bar_solvers_part_holds_every_solver_module_they_import():
    """The exact solvers call the compiled kernels: a change to any module that the exact
    solvers, their fields or the Gram matrix import (transitively, within the package's
    solvers) reruns the jobs that solve."""
    import ast

    seen, todo = set(), ["exact", "rheology", "fields", "gram"]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        tree = ast.parse((PACKAGE / "solvers" / f"{name}.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                if node.module.startswith("rhofit.solvers."):
                    todo.append(node.module.split(".")[2])
                elif node.module == "rhofit.solvers":
                    todo += [
                        a.name
                        for a in node.names
                        if (PACKAGE / "solvers" / f"{a.name}.py").exists()
                    ]
    listed = {Path(p).stem for p in CODE_PARTS["fit"] if p.startswith("solvers/")}
    assert {"kernel", "kernel_gram", "kernel_rheology"} <= seen
    assert seen <= listed, seen - listed
