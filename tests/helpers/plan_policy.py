"""The policy a plan's run would train, built from the plan's fields, for tests that check its size."""

CAMERAS = ("front", "wrist")


def plan_policy_parameters(plan, run: str) -> int:
    """Parameters of ``run``'s policy as ``lerobot-train`` builds it from ``plan`` (its cameras at the
    plan's image size, a 7-dof state and action, a 6-axis force)."""
    import draccus
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.policies.factory import get_policy_class

    image = (3, plan.image_size, plan.image_size)
    features = {f"observation.images.{c}": PolicyFeature(FeatureType.VISUAL, image) for c in CAMERAS}
    features |= {"observation.state": PolicyFeature(FeatureType.STATE, (7,)),
                 "observation.force": PolicyFeature(FeatureType.STATE, (6,))}  # fmt: skip
    fields = {**plan.policy_fields(run), "force_adapter": plan.adapter_options(run), "device": "cpu"}
    config = draccus.decode(PreTrainedConfig.get_choice_class(plan.policy_type), fields)
    config.input_features, config.output_features = features, {"action": PolicyFeature(FeatureType.ACTION, (7,))}
    return sum(p.numel() for p in get_policy_class(plan.policy_type)(config).parameters())
