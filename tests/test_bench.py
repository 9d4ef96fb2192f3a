"""The benchmark scripts cannot rot: the cheap ones run at a smoke size, every one imports.

The benchmarks (bench/) are run by hand and their numbers go into docs/; here they run with
tiny sizes so that a renamed function or a changed interface fails the suite, not the next
person who measures.
"""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"
SCRIPTS = sorted(p for p in BENCH.glob("bench_*.py"))


def _run(script: str, *args: str) -> str:
    res = subprocess.run(
        [sys.executable, str(BENCH / script), *args], capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout


@pytest.mark.parametrize("path", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_every_bench_script_imports(path, monkeypatch):
    """Its module loads (the names it imports from rhofit exist) and it has a main."""
    monkeypatch.syspath_prepend(str(BENCH))  # bench/_cohort.py
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert callable(module.main)


@pytest.mark.slow
def test_bench_engine_smoke():
    """Every row of the engine benchmark is measured (the kernel with derivatives is not
    built: its row says so), each in s and R."""
    out = _run("bench_engine.py", "--smoke")
    rows = {line.split("|")[1].strip(): line for line in out.splitlines()[2:] if "|" in line}
    assert set(rows) == {
        "R", "forward solve", "forward solve, NumPy path", "compiled kernel",
        "kernel with derivatives", "kymograph fit (3T3_k01)", "energy fit (3T3_s01)",
    }  # fmt: skip
    for name, line in rows.items():
        if name not in ("R", "kernel with derivatives"):
            assert " R |" in line, line
    assert "—" in rows["kernel with derivatives"]


@pytest.mark.slow
def test_bench_objectives_smoke():
    """The objectives' walk: an md5 of f and a time per evaluation for each objective."""
    out = _run("bench_objectives.py", "--points", "3", "--repeats", "1")
    assert out.count("|") > 10 and "kymograph" in out
