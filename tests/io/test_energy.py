import pytest

from rhofit.io.cells import read_cell_data
from rhofit.io.energy import read_strain_energy
from rhofit.io.errors import InputError
from rhofit.io.sheet import read_cell_sheet

GOOD = "t_s,strain_energy_pJ\n10,0.1\n20,0.12\n30,0.15\n40,0.2\n"


def _csv(tmp_path, text):
    p = tmp_path / "w.csv"
    p.write_text(text)
    return p


def test_good(tmp_path):
    df = read_strain_energy(_csv(tmp_path, GOOD))
    assert df.strain_energy_pJ.tolist() == [0.1, 0.12, 0.15, 0.2]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            GOOD.replace("strain_energy_pJ", "strain_energy"),
            "w.csv:1: missing column 'strain_energy_pJ' (found 'strain_energy': misspelt?)",
        ),
        (GOOD.replace("0.12", "-0.01"), "w.csv:3: strain_energy_pJ = -0.01 is negative"),
        (GOOD.replace("30,", "20,"), "w.csv:4: time does not increase"),
        (GOOD.replace("0.15", "abc"), "w.csv:4: column strain_energy_pJ: 'abc' is not a number"),
        ("t_s,strain_energy_pJ\n1,1\n2,1\n", "w.csv: 2 sample(s); at least 3"),
    ],
)
def test_bad(tmp_path, text, message):
    with pytest.raises(InputError) as err:
        read_strain_energy(_csv(tmp_path, text))
    assert message in str(err.value)


def test_pulses_must_lie_in_the_record(tmp_path):
    _csv(tmp_path, GOOD)
    sheet = tmp_path / "cells.tsv"
    sheet.write_text(
        "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\twidth_um\n"
        "s1\t3T3\tstrain_energy\tw.csv\t25\t6\t10:30;35:60\t30\n"
    )
    (cell,) = read_cell_sheet(sheet, root=tmp_path)
    with pytest.raises(
        InputError,
        match=r"cells.tsv:2: column pulses: pulse 35:60 of cell s1 "
        r"ends after the record of w.csv, which ends at t = 40 s",
    ):
        read_cell_data(cell)
