"""`ForceConfigMixin`: what every force-aware policy type's config adds to its base policy's config.

Every `ForceAdapterConfig` option is a nested field, so on the command line it is
``--policy.force_adapter.<name>=...``. The force feature is typed ``FeatureType.ENV``: LeRobot's
normalizer picks a mode per feature type, and every processor pipeline LeRobot builds or reloads
(ours, a base checkpoint's on ``lerobot-train --policy.pretrained_path``, a resumed run's) takes its
features and modes from the config, so mapping ENV to ``force_normalization`` is what normalizes the
force on every path. The base policies read only the state and images, so the type changes nothing
else. A host's config is ``class <Host>ForceConfig(ForceConfigMixin, <sized base config>)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
from torch import nn

from force_adapter import ConfigError, ForceAdapterConfig

from .weights import FORCE_CONFIG_FILE

PALIGEMMA_TOKENIZER = "google/paligemma-3b-pt-224"  # what pi0's and pi05's own processors use


@dataclass
class ForceConfigMixin:
    """The force adapter's fields and checks; placed before the base config in the bases."""

    force_adapter: ForceAdapterConfig = field(default_factory=ForceAdapterConfig)
    # How the processors normalize the force with the dataset's statistics.
    force_normalization: NormalizationMode = NormalizationMode.MEAN_STD
    # The prompt's tokenizer: a hub id or a local folder (force-adapter-build-tokenizer makes one offline).
    tokenizer: str = PALIGEMMA_TOKENIZER
    # The dataset's force windows the adapter trains on (history, future), key -> [steps, force_dim]: taken out
    # of the input features, since an env or robot never observes them (the policy keeps its own window).
    force_window_features: dict[str, PolicyFeature] = field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.force_adapter, dict):
            self.force_adapter = ForceAdapterConfig.from_dict(self.force_adapter)
        self.force_normalization = NormalizationMode(self.force_normalization)
        if Path(self.tokenizer).is_dir():  # saved processors must find it from any working directory
            self.tokenizer = str(Path(self.tokenizer).resolve())
        self._mirror_tokenizer()
        self.normalization_mapping = {**self.normalization_mapping, FeatureType.ENV.value: self.force_normalization}

    def _mirror_tokenizer(self) -> None:
        """LeRobot 0.7's pi0 and pi05 name their prompt tokenizer ``text_tokenizer_name`` (its own processor
        factories read it): kept equal to ``tokenizer``, and refused if set to another one."""
        if not hasattr(self, "text_tokenizer_name"):
            return
        if self.text_tokenizer_name not in (PALIGEMMA_TOKENIZER, self.tokenizer):
            raise ConfigError(
                f"text_tokenizer_name={self.text_tokenizer_name!r} differs from tokenizer={self.tokenizer!r}: "
                f"{self.type} tokenizes the prompt with --policy.tokenizer; set that one"
            )
        self.text_tokenizer_name = self.tokenizer

    def _save_pretrained(self, save_directory: Path) -> None:
        """The config, and ``force_adapter.json`` beside it: so that every checkpoint LeRobot writes loads
        force-aware, those of sharded runs too (their DCP layout saves the config, not the policy)."""
        super()._save_pretrained(save_directory)
        (Path(save_directory) / FORCE_CONFIG_FILE).write_text(self.force_adapter.to_json())

    @staticmethod
    def model_sizes(model: nn.Module) -> dict[str, Any]:
        """The config's size fields read from a built base model (for `of_wrapped`)."""
        raise NotImplementedError

    @classmethod
    def of_wrapped(cls, policy: nn.Module, adapter: ForceAdapterConfig) -> ForceConfigMixin:
        """The config equal to a `wrap_policy`'d base policy: its config's fields, its model's sizes,
        its adapter and (if its features lack it) the force feature, so that a checkpoint of it
        loads as this force-aware type everywhere, ``lerobot-eval`` included."""
        base = policy.config
        names = {f.name for f in fields(cls) if f.init} & {f.name for f in fields(base) if f.init}
        values = {name: getattr(base, name) for name in names} | cls.model_sizes(policy.model)
        values["input_features"] = dict(base.input_features)
        if adapter.fusion_spec.reads_force:
            force = PolicyFeature(type=FeatureType.ENV, shape=(adapter.force_dim,))
            values["input_features"].setdefault(adapter.force_key, force)
        mode = base.normalization_mapping.get(FeatureType.ENV.value, NormalizationMode.MEAN_STD)
        config = cls(**values | {"force_adapter": adapter, "force_normalization": mode})
        dim = adapter.force_dim
        config.force_window_features = {
            key: PolicyFeature(FeatureType.ENV, (steps, dim)) for key, steps in config.force_windows().items()
        }
        return config

    @property
    def force_key(self) -> str:
        return self.force_adapter.force_key

    def validate_features(self) -> None:
        """The base's checks, plus: the force feature exists, has ``force_dim`` values, and is typed ENV.

        With ``fusion='none'`` the force is optional (the policy never reads it).
        """
        super().validate_features()
        key, dim = self.force_key, self.force_adapter.force_dim
        feature = self.input_features.get(key)
        if feature is None and not self.force_adapter.fusion_spec.reads_force:
            return
        if feature is None:
            raise ValueError(
                f"{self.type} reads the force from {key!r}, but the input features (from the dataset or env) are "
                f"{sorted(self.input_features)}; record the wrench as {key!r}, convert a dataset that keeps it in "
                "the state with force-adapter-split-force, or set --policy.force_adapter.force_key"
            )
        if tuple(feature.shape) != (dim,):
            raise ValueError(
                f"feature {key!r} must have shape ({dim},) (force_adapter.force_dim), got {tuple(feature.shape)}"
            )
        if feature.type is not FeatureType.ENV:
            self.input_features[key] = PolicyFeature(type=FeatureType.ENV, shape=feature.shape)
        for window, steps in self.force_windows().items():
            self._take_force_window(window, steps)

    def force_windows(self) -> dict[str, int]:
        """The force windows the adapter trains on, key -> readings: the history (K > 1) and the future
        (H, the chunk size, with ``future_force_coef > 0``)."""
        adapter = self.force_adapter
        windows = {adapter.force_history_key: adapter.force_history} if adapter.force_history > 1 else {}
        if adapter.future_force_coef > 0:
            windows[adapter.future_force_key] = self.chunk_size
        return windows

    def _take_force_window(self, key: str, steps: int) -> None:
        """A window column [steps, force_dim] of the dataset: checked and moved from the input features into
        ``force_window_features`` (kept there by a saved config); refused if the dataset lacks it."""
        feature = self.input_features.pop(key, None) or self.force_window_features.get(key)
        dim = self.force_adapter.force_dim
        if feature is None:
            raise ValueError(
                f"{self.type} trains on {key!r} ({steps} readings of the force), but the input features are "
                f"{sorted(self.input_features)}; add the windows to the dataset with force-adapter-force-windows"
            )
        if tuple(feature.shape) != (steps, dim):
            raise ValueError(f"feature {key!r} must have shape ({steps}, {dim}), got {tuple(feature.shape)}")
        self.force_window_features[key] = PolicyFeature(FeatureType.ENV, tuple(feature.shape))
