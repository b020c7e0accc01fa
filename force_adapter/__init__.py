"""force-adapter: give pi0-style vision-language-action policies a sense of touch (ForceVLA)."""

from .config import ConfigError, ForceAdapterConfig, ForceAugmentation, HostSpec
from .force_token import ForceToken, ForceTokenOutput
from .fvlmoe import FVLMoE, FVLMoEOutput
from .hosts import PolicyHost, find_host, register_host, registered_hosts
from .moe import RouterStats, SparseMoE
from .wrap import unwrap_policy, wrap_policy

__all__ = [
    "ConfigError",
    "FVLMoE",
    "FVLMoEOutput",
    "ForceAdapterConfig",
    "ForceAugmentation",
    "ForceToken",
    "ForceTokenOutput",
    "HostSpec",
    "PolicyHost",
    "RouterStats",
    "SparseMoE",
    "find_host",
    "register_host",
    "registered_hosts",
    "unwrap_policy",
    "wrap_policy",
]
