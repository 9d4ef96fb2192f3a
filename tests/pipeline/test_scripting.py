"""The scripts build the library's dataclasses from config sections by field name."""

from pathlib import Path

import pytest
import yaml

from rhofit.models.halfcell import HalfCell2D
from rhofit.models.network import NetworkParameters
from rhofit.pipeline.scripting import from_config
from rhofit.solvers.twod import Options2D

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(params=["config/config.yaml", ".test/config/config.yaml"])
def config(request):
    return yaml.safe_load((ROOT / request.param).read_text())


def test_the_config_sections_give_the_dataclasses_the_scripts_built_by_position(config):
    twod = config["twod"]
    assert from_config(HalfCell2D, twod) == HalfCell2D(
        twod["E_Pa"], twod["eta_Pa_s"], twod["gamma_Pa_s_per_um2"],
        twod["Lx_um"], twod["Ly_um"], twod["l0_um"],
    )  # fmt: skip
    assert from_config(Options2D, twod) == Options2D(h_um=twod["h_um"], dt_s=twod["dt_s"])
    bg = config["network"]["background"]
    built = from_config(
        NetworkParameters,
        bg,
        E_c_Pa=bg["E_Pa"],
        eta_c_Pa_s=bg["eta_Pa_s"],
        gamma_c_Pa_s_per_um2=bg["gamma_Pa_s_per_um2"],
    )
    assert built == NetworkParameters(
        bg["E_Pa"], bg["eta_Pa_s"], bg["gamma_Pa_s_per_um2"],
        background_E=bg["background_E"], background_eta=bg["background_eta"], links=bg["links"],
    )  # fmt: skip


def test_values_win_and_a_field_that_does_not_exist_is_an_error():
    assert from_config(Options2D, {"h_um": 2.0, "order": 2}, order=1).order == 1
    with pytest.raises(TypeError, match="Options2D has no field"):
        from_config(Options2D, {}, h=2.0)
