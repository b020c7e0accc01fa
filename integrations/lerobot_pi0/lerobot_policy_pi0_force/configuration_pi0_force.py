"""`PI0ForceConfig`, registered as ``pi0_force``: pi0 at any size plus a force adapter.

Every `ForceAdapterConfig` option is a nested field, so on the command line it is
``--policy.force_adapter.<name>=...``; the model sizes are `SizedPI0Config`'s (defaults: the full
pi0, so ``--policy.pretrained_path`` can point at a pi0 checkpoint).

The force feature is typed ``FeatureType.ENV``. LeRobot's normalizer picks a mode per feature
type, and every processor pipeline LeRobot builds or reloads (ours, a pi0 checkpoint's on
``lerobot-train --policy.pretrained_path``, a resumed run's) takes its features and modes from
this config, so this is what gives the force its own mode (``force_normalization``) on every path.
pi0 reads only ``observation.state`` and images, so the type changes nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

from lerobot.configs import PreTrainedConfig
from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
from lerobot.policies.pi0.modeling_pi0 import PI0Policy

from force_adapter import ForceAdapterConfig

from .sized_pi0 import SizedPI0Config, model_sizes

PALIGEMMA_TOKENIZER = "google/paligemma-3b-pt-224"  # what pi0's own processor uses


@PreTrainedConfig.register_subclass("pi0_force")
@dataclass
class PI0ForceConfig(SizedPI0Config):
    """pi0 (`SizedPI0Config`) with ForceVLA's force adapter."""

    force_adapter: ForceAdapterConfig = field(default_factory=ForceAdapterConfig)
    # How the processors normalize the force with the dataset's statistics.
    force_normalization: NormalizationMode = NormalizationMode.MEAN_STD
    # The prompt's tokenizer: a hub id or a local folder (force-adapter-build-tokenizer makes one offline).
    tokenizer: str = PALIGEMMA_TOKENIZER

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.force_adapter, dict):
            self.force_adapter = ForceAdapterConfig.from_dict(self.force_adapter)
        self.force_normalization = NormalizationMode(self.force_normalization)
        if Path(self.tokenizer).is_dir():  # saved processors must find it from any working directory
            self.tokenizer = str(Path(self.tokenizer).resolve())
        self.normalization_mapping = {**self.normalization_mapping, FeatureType.ENV.value: self.force_normalization}

    @classmethod
    def of_wrapped(cls, policy: PI0Policy, adapter: ForceAdapterConfig) -> PI0ForceConfig:
        """The ``pi0_force`` config equal to a `wrap_policy`'d pi0: its config's fields, its model's
        sizes, its adapter and (if its features lack it) the force feature, so that a checkpoint of
        it loads as ``pi0_force`` everywhere, ``lerobot-eval`` included."""
        base = policy.config
        names = {f.name for f in fields(cls) if f.init} & {f.name for f in fields(base) if f.init}
        values = {name: getattr(base, name) for name in names} | model_sizes(policy.model)
        values["input_features"] = dict(base.input_features)
        if adapter.reads_force:
            force = PolicyFeature(type=FeatureType.ENV, shape=(adapter.force_dim,))
            values["input_features"].setdefault(adapter.force_key, force)
        mode = base.normalization_mapping.get(FeatureType.ENV.value, NormalizationMode.MEAN_STD)
        return cls(**values | {"force_adapter": adapter, "force_normalization": mode})

    @property
    def force_key(self) -> str:
        return self.force_adapter.force_key

    def validate_features(self) -> None:
        """pi0's checks, plus: the force feature exists, has ``force_dim`` values, and is typed ENV.

        With ``fusion='none'`` the force is optional (the policy never reads it).
        """
        super().validate_features()
        key, dim = self.force_key, self.force_adapter.force_dim
        feature = self.input_features.get(key)
        if feature is None and not self.force_adapter.reads_force:
            return
        if feature is None:
            raise ValueError(
                f"pi0_force reads the force from {key!r}, but the input features (from the dataset or env) are "
                f"{sorted(self.input_features)}; record the wrench as {key!r}, convert a dataset that keeps it in "
                "the state with force-adapter-split-force, or set --policy.force_adapter.force_key"
            )
        if tuple(feature.shape) != (dim,):
            raise ValueError(
                f"feature {key!r} must have shape ({dim},) (force_adapter.force_dim), got {tuple(feature.shape)}"
            )
        if feature.type is not FeatureType.ENV:
            self.input_features[key] = PolicyFeature(type=FeatureType.ENV, shape=feature.shape)
