"""force-adapter's shared LeRobot layer: what every force-aware LeRobot host is built on.

Written once for all hosts: the flow-matching template of a force-aware model
(`force_aware_model`) with the fusions' seams (`seams`), the policy mixin that reads the force
(`force_aware_policy`), the host skeleton (`host`), the registered types' behaviour (`registered`),
the config fields (`configuration`), the force's processor steps (`processor`), strict checkpoint
loading (`weights`) and the training RNG (`training_rng`). `paligemma/` serves the two hosts on
LeRobot's PaliGemma backbone (pi0, pi05); `tools/` holds the command-line tools.
"""
