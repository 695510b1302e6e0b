"""Every flow model refuses a bad parameter in its constructor, naming the key (before data)."""

import pytest

from romexp.rom.calibrated import CalibratedGalerkin
from romexp.rom.dmd import DMDModel
from romexp.rom.galerkin import PODGalerkin
from romexp.rom.opinf import OpInf
from romexp.rom.persistence import Persistence

MODELS = [PODGalerkin, Persistence, OpInf, DMDModel, CalibratedGalerkin]


@pytest.mark.parametrize("cls", MODELS)
@pytest.mark.parametrize(
    "kw,key",
    [
        ({"max_substep_s": 0.0}, "max_substep_s"),
        ({"max_substep_s": float("nan")}, "max_substep_s"),
        ({"bound_factor": -1.0}, "bound_factor"),
        ({"bound_factor": 0}, "bound_factor"),
        ({"n_modes": 0}, "n_modes"),
        ({"energy": 1.5}, "energy"),
    ],
)
def test_bad_parameter_fails_in_the_constructor(cls, kw, key):
    with pytest.raises(ValueError, match=key):
        cls(**kw)


@pytest.mark.parametrize("cls", [PODGalerkin, CalibratedGalerkin])
def test_bad_viscosity_fails_in_the_constructor(cls):
    with pytest.raises(ValueError, match="viscosity_m2ps"):
        cls(viscosity_m2ps=-5.0)


@pytest.mark.parametrize("cls", MODELS)
def test_defaults_construct(cls):
    m = cls()
    assert m.max_substep_s == 600.0 and m.bound_factor == 3.0
