"""`wrap_policy` / `unwrap_policy`: make a host policy force-aware in place, and undo it."""

from __future__ import annotations

from torch import nn

from .config import ForceAdapterConfig
from .hosts import PolicyHost, find_host


def wrap_policy[P: nn.Module](policy: P, config: ForceAdapterConfig | None = None) -> P:
    """Attach a force adapter to ``policy`` (in place) and return it.

    The policy keeps its class API; its host integration decides where the adapter's weights live
    in the state dict. With the default zero-initialized output projection the wrapped policy
    acts exactly like the original until it is trained.
    """
    host = find_host(policy)
    if host.is_wrapped(policy):
        raise ValueError(f"{type(policy).__name__} is already wrapped with a force adapter; unwrap_policy it first")
    return attach_adapter(host, policy, config or ForceAdapterConfig())


def attach_adapter[P: nn.Module](host: PolicyHost, policy: P, config: ForceAdapterConfig) -> P:
    """Resolve ``config`` against ``policy``, build the adapter and let ``host`` attach it.

    The step `wrap_policy` takes after its checks; a host's own force-aware policy class calls it
    from its constructor.
    """
    config = config.resolve(host.spec(policy))
    host.attach(policy, build_adapter(config), config)
    return policy


def build_adapter(config: ForceAdapterConfig) -> nn.Module | None:
    """The module the fusion attaches to the model (FVLMoE, a force token), or None when the model
    takes no force (it enters through the state, or nowhere)."""
    return config.fusion_spec.build(config)


def unwrap_policy[P: nn.Module](policy: P) -> P:
    """Remove the force adapter from ``policy`` (in place), restoring the original, and return it."""
    host = find_host(policy)
    if not host.is_wrapped(policy):
        raise ValueError(f"{type(policy).__name__} is not wrapped with a force adapter; nothing to unwrap")
    host.detach(policy)
    return policy
