"""The shared table of bad model files (tests/bad_inputs/expectations.toml): the deriver refuses
each with the field and reason listed there and accepts the valid variants, as the Rust runtime does
(runtime/tests/bad_inputs.rs)."""

import tomllib

import pytest
from conftest import ROOT, load_model

from eomgen_deriver.model import ModelError

BAD_INPUTS = ROOT / "tests" / "bad_inputs"
EXPECTATIONS = tomllib.loads((BAD_INPUTS / "expectations.toml").read_text())
CASES = EXPECTATIONS["case"]
VALID_CASES = EXPECTATIONS["valid_case"]


def test_the_base_of_the_bad_inputs_is_valid():
    load_model(BAD_INPUTS / "models" / "valid.toml")


@pytest.mark.parametrize("case", VALID_CASES, ids=[c["file"] for c in VALID_CASES])
def test_the_valid_variants_of_the_bad_inputs_are_accepted(case):
    load_model(BAD_INPUTS / "models" / case["file"])


@pytest.mark.parametrize("case", CASES, ids=[c["file"] for c in CASES])
def test_each_bad_input_is_refused_naming_its_field(case):
    with pytest.raises(ModelError) as refused:
        load_model(BAD_INPUTS / "models" / case["file"], shown_as=case["file"])
    e = refused.value
    assert (e.file, e.field) == (case["file"], case["field"]), str(e)
    assert case["reason"] in e.reason, str(e)
