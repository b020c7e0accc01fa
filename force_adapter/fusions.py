"""The fusions: every way the force can reach a policy, as one table of strategies.

Each `Fusion` declares what it builds, whether the policy reads the force, where the force enters
and whether a fresh wrap equals its base. The config's validation, the adapter `wrap_policy`
builds and the host layer's seams are all derived from these declarations, so a new fusion is one
row here (plus, at most, one seam in a host layer); nothing else compares a fusion's name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from torch import nn

from .force_token import ForceToken
from .fvlmoe import FVLMoE

if TYPE_CHECKING:
    from .config import ForceAdapterConfig

# Where the force enters: FVLMoE's H guidance tokens (added to the action expert's suffix or output),
# a force token at the VLM prefix's end or at the expert suffix's start, the policy's state, or nowhere.
Entry = Literal["guidance", "prefix_token", "suffix_token", "state", "nowhere"]
MODEL_ENTRIES: tuple[Entry, ...] = ("guidance", "prefix_token", "suffix_token")  # the inner model takes the force


@dataclass(frozen=True)
class Fusion:
    """One fusion: what it builds, where its force enters, and what follows from that."""

    name: str
    enters: Entry
    summary: str  # what it is, for the config's help
    label: str  # a report's row name; ``{base}`` is the host policy's name
    adapter: Callable[[ForceAdapterConfig], nn.Module] | None = None  # the module attached to the model
    routes: bool = False  # the adapter routes through a sparse MoE (router losses apply)

    @property
    def reads_force(self) -> bool:
        """Whether the policy reads the force at all."""
        return self.enters != "nowhere"

    @property
    def model_reads_force(self) -> bool:
        """Whether the policy's inner model takes the force (FVLMoE or a force token), not its state."""
        return self.enters in MODEL_ENTRIES

    @property
    def adds_token(self) -> bool:
        """Whether the force enters as one token (the paper's ablations of where it enters)."""
        return self.enters in ("prefix_token", "suffix_token")

    @property
    def fresh_equals_base(self) -> bool:
        """Whether a freshly wrapped policy (zero-initialized output) acts exactly as its base: FVLMoE's
        guidance starts at zero, but an added token takes attention from the others even when it is zero,
        and a force in the state meets the base's own weights of the padded state columns it fills."""
        return self.enters in ("guidance", "nowhere")

    @property
    def has_fvlmoe(self) -> bool:
        """Whether FVLMoE runs, so its options (force history, the future-force head) apply."""
        return self.enters == "guidance"

    def build(self, config: ForceAdapterConfig) -> nn.Module | None:
        """The module attached to the model for ``config`` (resolved), or None when the model takes no force."""
        return None if self.adapter is None else self.adapter(config)


FUSIONS: dict[str, Fusion] = {
    fusion.name: fusion
    for fusion in (
        Fusion(
            "fvlmoe", "guidance", "ForceVLA: FVLMoE over [VLM output; force token] guides the action expert",
            "{base} + FVLMoE (ForceVLA)", FVLMoE, routes=True,
        ),
        Fusion(
            "state_concat", "state", "the paper's 'pi0 w/ F' baseline: the force appended to the state",
            "{base} + force in state",
        ),
        Fusion("none", "nowhere", "the base policy, force ignored: the 'pi0 w/o F' baseline", "{base} (no force)"),
        Fusion(
            "linear_before_vlm", "prefix_token",
            "ablation: a linearly projected force token appended to the VLM's prefix and processed by the VLM",
            "force token before the VLM", ForceToken,
        ),
        Fusion(
            "moe_before_vlm", "prefix_token", "ablation: that token passed through a sparse MoE first",
            "MoE force token before the VLM", ForceToken, routes=True,
        ),
        Fusion(
            "concat_after_vlm", "suffix_token",
            "ablation: the projected token joins the action expert's input after the VLM, no FVLMoE",
            "force token after the VLM (no FVLMoE)", ForceToken,
        ),
    )
}  # fmt: skip
FusionName = Literal[tuple(FUSIONS)]  # the config field's type: draccus and the CLI read its choices


def fusions_where(predicate: Callable[[Fusion], bool]) -> tuple[str, ...]:
    """The names of the fusions for which ``predicate`` holds, in the table's order."""
    return tuple(name for name, fusion in FUSIONS.items() if predicate(fusion))
