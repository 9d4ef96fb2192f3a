"""The stiff and extreme cases of the verification report for every rheology.

Each case of :func:`rhofit.verification.bar.stiff_cases` against the Laplace reference
(strain-energy traces subsampled to 30 times: the reference is slow); l_p << h against a
tighter exact solve only, because the Talbot inversion of the reference is not accurate there
(it misses the Maxwell solver, which has the elastic part in closed form, by 1e-1);
there tol 1e-6 is checked against the solve with the most modes allowed (2^18).
"""

import dataclasses

import numpy as np
import pytest

from laplace_reference import reference
from rhofit.models.rheology import RHEOLOGIES
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.verification.bar import as_rheology, kymograph_problem, stiff_cases

OTHERS = [r for r in RHEOLOGIES if r != "maxwell"]
CASES = [(r, c) for r in OTHERS for c in stiff_cases(r)]


def _subsampled(case):
    if not case.request.strain_energy or case.request.t_s.size <= 30:
        return case
    t = case.request.t_s[:: case.request.t_s.size // 30]
    return dataclasses.replace(case, request=Request(t_s=t, strain_energy=True))


@pytest.mark.parametrize(("rheology", "case"), CASES, ids=[f"{r}-{c.name}" for r, c in CASES])
def test_stiff_case_against_laplace_reference(rheology, case):
    assert case.rheology == rheology
    case = _subsampled(case)
    if case.name == "strain_energy/lp<<h":
        opts = SolverOptions(tol=1e-6)
        sol = simulate(case.bar, case.protocol, case.request, "exact", opts)
        most = SolverOptions(tol=1e-8, strict=False)  # as many modes as allowed (2^18)
        tight = simulate(case.bar, case.protocol, case.request, "exact", most)
        assert sol.info["estimated_error"] <= 1e-6  # burgers: already 2^18 modes here
        a, b = sol.strain_energy_pJ, tight.strain_energy_pJ
        assert np.max(np.abs(a - b)) / np.max(np.abs(b)) < 1e-6
        return
    sol = simulate(case.bar, case.protocol, case.request, "exact", SolverOptions(tol=1e-8))
    x = case.request.x_um
    u_ref, w_ref = reference(case.bar, case.protocol, case.request.t_s, np.abs(x))
    if case.request.strain_energy:
        got, ref = sol.strain_energy_pJ, w_ref
    else:
        got, ref = sol.displacement_um, u_ref * np.sign(x)[None, :]
    assert np.max(np.abs(got - ref)) / np.max(np.abs(ref)) < 1e-7


def test_as_rheology_keeps_scene_and_springs():
    k = kymograph_problem()
    for rheology in OTHERS:
        b = as_rheology(k.bar, rheology)
        assert b.rheology == rheology and b.scene == "glass" and b.L_um == k.bar.L_um
    s = stiff_cases("sls")[1].bar
    assert s.kN == pytest.approx(stiff_cases()[1].bar.kN, rel=1e-15)


def test_stiff_table_has_a_rheology_column():
    from rhofit.verification.report import stiff_table

    st = stiff_table(repeats=1, rheologies=("elastic",))
    assert {"case", "note", "solver", "resolution", "bounded", "error", "rheology"} <= set(st)
    assert set(st.solver) == {"exact"} and set(st.rheology) == {"elastic"}
    assert len(st) == len(stiff_cases("elastic")) and st.bounded.all()
    assert (st.error <= 1e-6).all()
