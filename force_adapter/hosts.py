"""The host registry: how the framework-free core finds the code that knows a policy's internals.

A host integration implements `PolicyHost` for one family of policies and registers itself,
either by calling `register_host` or through the ``force_adapter.hosts`` entry-point group
(loaded on first use), so adding a policy family never touches the core.
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Protocol, runtime_checkable

from torch import nn

from .config import ForceAdapterConfig, HostSpec

ENTRY_POINT_GROUP = "force_adapter.hosts"


@runtime_checkable
class PolicyHost(Protocol):
    """What the core needs from a host integration."""

    name: str

    def supports(self, policy: nn.Module) -> bool:
        """Whether this host knows how to wrap ``policy``."""

    def spec(self, policy: nn.Module) -> HostSpec:
        """The widths and chunk size of ``policy``."""

    def supported_fusions(self, policy: nn.Module) -> tuple[str, ...]:
        """The fusions ``policy`` can take (names in `force_adapter.fusions.FUSIONS`); `attach` refuses others."""

    def is_wrapped(self, policy: nn.Module) -> bool:
        """Whether ``policy`` currently carries a force adapter."""

    def attach(self, policy: nn.Module, adapter: nn.Module | None, config: ForceAdapterConfig) -> None:
        """Make ``policy`` force-aware in place, with ``adapter`` (None when the model takes no force)."""

    def detach(self, policy: nn.Module) -> None:
        """Undo `attach` in place."""

    def adapter_config(self, policy: nn.Module) -> ForceAdapterConfig:
        """The resolved config a wrapped ``policy`` was wrapped with."""

    def full_training_modules(self, policy: nn.Module) -> list[str]:
        """Names of the modules a wrapped ``policy`` must train in full under LoRA (the adapter's)."""

    def default_lora_targets(self, policy: nn.Module) -> str | list[str]:
        """PEFT ``target_modules`` for LoRA on ``policy`` when the user names none."""


_HOSTS: dict[str, PolicyHost] = {}
_entry_points_loaded = False


def register_host(host: PolicyHost) -> None:
    """Register ``host`` under ``host.name`` (a later registration under the same name replaces it)."""
    if not isinstance(host, PolicyHost):
        raise TypeError(
            f"{host!r} does not implement PolicyHost (name, supports, spec, supported_fusions, is_wrapped, attach, detach, "
            "adapter_config, full_training_modules, default_lora_targets)"
        )
    _HOSTS[host.name] = host


def registered_hosts() -> dict[str, PolicyHost]:
    _load_entry_points()
    return dict(_HOSTS)


def find_host(policy: nn.Module) -> PolicyHost:
    """The registered host that supports ``policy``, or a TypeError listing what is supported."""
    hosts = registered_hosts()
    for host in hosts.values():
        if host.supports(policy):
            return host
    raise TypeError(
        f"unsupported policy class {type(policy).__module__}.{type(policy).__qualname__}; "
        f"registered hosts: {sorted(hosts) or 'none (is an integration such as lerobot_policy_pi0_force installed?)'}"
    )


def _load_entry_points() -> None:
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for point in entry_points(group=ENTRY_POINT_GROUP):
        register_host(point.load()())
