"""The fusion table: the config, the adapter and the host layer's seams follow each row's declarations."""

import dataclasses
import typing

import pytest

from force_adapter import ConfigError, ForceAdapterConfig, ForceToken, FVLMoE
from force_adapter.config import HostSpec
from force_adapter.fusions import FUSIONS, MODEL_ENTRIES, FusionName, fusions_where
from force_adapter.wrap import build_adapter

SPEC = HostSpec(vlm_width=16, expert_width=8, horizon=4)


def test_the_config_takes_exactly_the_tables_fusions_and_its_help_names_each():
    assert typing.get_args(FusionName) == tuple(FUSIONS)
    help_text = {f.name: f.metadata["help"] for f in dataclasses.fields(ForceAdapterConfig)}["fusion"]
    assert all(f"'{name}' ({fusion.summary})" in help_text for name, fusion in FUSIONS.items())
    with pytest.raises(ConfigError, match=r"fusion must be one of \['fvlmoe', 'state_concat', 'none', .*got 'late'"):
        ForceAdapterConfig(fusion="late")


@pytest.mark.parametrize("fusion", sorted(FUSIONS))
def test_each_fusion_builds_what_its_row_declares(fusion):
    config = ForceAdapterConfig(fusion=fusion, num_heads=2).resolve(SPEC)
    spec = config.fusion_spec
    adapter = build_adapter(config)
    assert spec is FUSIONS[fusion] and spec.model_reads_force == (adapter is not None)
    expected = {"guidance": FVLMoE, "prefix_token": ForceToken, "suffix_token": ForceToken}.get(spec.enters)
    assert type(adapter) is expected if expected else adapter is None
    if isinstance(adapter, ForceToken):  # the VLM's width before it, the expert's after
        assert adapter.proj.out_features == (SPEC.expert_width if spec.enters == "suffix_token" else SPEC.vlm_width)
        assert (adapter.moe is not None) == spec.routes


def test_the_declarations_answer_the_questions_the_code_asks():
    assert fusions_where(lambda f: not f.reads_force) == ("none",)
    assert fusions_where(lambda f: f.has_fvlmoe) == ("fvlmoe",)
    assert fusions_where(lambda f: f.enters == "state") == ("state_concat",)
    assert fusions_where(lambda f: f.adds_token) == ("linear_before_vlm", "moe_before_vlm", "concat_after_vlm")
    assert fusions_where(lambda f: f.fresh_equals_base) == ("fvlmoe", "none")
    assert fusions_where(lambda f: f.routes) == ("fvlmoe", "moe_before_vlm")
    assert set(MODEL_ENTRIES) == {f.enters for f in FUSIONS.values() if f.model_reads_force}


@pytest.mark.parametrize("option", [{"force_history": 2}, {"future_force_coef": 0.1}])
@pytest.mark.parametrize("fusion", fusions_where(lambda f: not f.has_fvlmoe))
def test_fvlmoes_options_are_refused_by_the_other_fusions_naming_those_that_take_them(fusion, option):
    with pytest.raises(ConfigError, match=rf"{next(iter(option))} is an option of FVLMoE \(fusion in \['fvlmoe'\]\)"):
        ForceAdapterConfig(fusion=fusion, **option)
