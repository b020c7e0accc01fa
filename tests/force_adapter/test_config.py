import pytest

from force_adapter import ConfigError, ForceAdapterConfig, HostSpec

HOST = HostSpec(vlm_width=2048, expert_width=1024, horizon=50)


def test_defaults_follow_the_paper():
    cfg = ForceAdapterConfig()
    assert (cfg.force_key, cfg.force_dim, cfg.fusion, cfg.injection) == (
        "observation.force",
        6,
        "fvlmoe",
        "suffix_embeddings",
    )
    assert (cfg.num_heads, cfg.mlp_ratio, cfg.num_experts, cfg.top_k) == (8, 1.0, 4, 1)
    assert (cfg.load_balance_coef, cfg.router_z_loss_coef, cfg.router_jitter) == (0.0, 0.0, 0.0)
    assert cfg.zero_init_output and not cfg.is_resolved


def test_resolve_takes_widths_and_horizon_from_the_host():
    cfg = ForceAdapterConfig().resolve(HOST)
    assert (cfg.vlm_width, cfg.expert_width, cfg.horizon) == (2048, 1024, 50)
    assert cfg.is_resolved
    assert ForceAdapterConfig(vlm_width=2048).resolve(HOST).vlm_width == 2048


@pytest.mark.parametrize(("field", "value"), [("vlm_width", 1024), ("expert_width", 2048), ("horizon", 10)])
def test_resolve_rejects_values_that_disagree_with_the_host(field, value):
    with pytest.raises(ConfigError, match=rf"{field}={value} disagrees with the host policy, which has {field}="):
        ForceAdapterConfig(**{field: value}).resolve(HOST)


def test_round_trips_through_dict_and_json():
    cfg = ForceAdapterConfig(injection="expert_output", num_experts=8, top_k=2, load_balance_coef=0.01)
    assert ForceAdapterConfig.from_dict(cfg.to_dict()) == cfg
    assert ForceAdapterConfig.from_json(cfg.to_json()) == cfg
    resolved = cfg.resolve(HOST)
    assert ForceAdapterConfig.from_json(resolved.to_json()) == resolved


def test_from_dict_rejects_unknown_keys():
    with pytest.raises(ConfigError, match=r"unknown ForceAdapterConfig keys \['num_expert'\]"):
        ForceAdapterConfig.from_dict({"num_expert": 4})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"fusion": "concat"},
            r"fusion must be one of \['fvlmoe', 'state_concat', 'none', 'linear_before_vlm', .*\], got 'concat'",
        ),
        ({"injection": "prefix"}, r"injection must be one of .*got 'prefix'"),
        ({"force_key": ""}, r"force_key must be a non-empty string"),
        ({"force_dim": 0}, r"force_dim must be a positive int, got 0"),
        ({"num_experts": 2.5}, r"num_experts must be a positive int, got 2.5"),
        ({"num_experts": 2, "top_k": 3}, r"top_k must be <= num_experts \(2\), got 3"),
        ({"mlp_ratio": 0}, r"mlp_ratio must be > 0, got 0"),
        ({"load_balance_coef": -1}, r"load_balance_coef must be >= 0, got -1"),
        ({"router_jitter": 1.0}, r"router_jitter must be < 1"),
        ({"vlm_width": 100}, r"vlm_width \(100\) must be divisible by num_heads \(8\)"),
        ({"horizon": -3}, r"horizon must be a positive int, got -3"),
        ({"load_balance_coef": float("inf")}, r"load_balance_coef must be a finite number, got inf"),
        ({"router_z_loss_coef": float("nan")}, r"router_z_loss_coef must be a finite number, got nan"),
        ({"mlp_ratio": float("inf")}, r"mlp_ratio must be a finite number, got inf"),
        ({"vlm_gradient": "yes"}, r"vlm_gradient must be True or False, got 'yes'"),
        ({"zero_init_output": 1}, r"zero_init_output must be True or False, got 1"),
    ],
)
def test_invalid_values_are_rejected_with_the_field_name(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        ForceAdapterConfig(**kwargs)
