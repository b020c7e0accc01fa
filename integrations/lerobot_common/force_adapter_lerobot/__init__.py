"""force-adapter's shared LeRobot layer: what every force-aware LeRobot host is built on.

Written once for all hosts and free of any one policy's internals: strict checkpoint loading
(`weights`), the training RNG (`training_rng`), the force's processor step and statistics check
(`processor`), the config fields (`configuration`), the force-aware mixins (`force_aware`), the
host skeleton (`host`), the registered types' behaviour (`registered`), the dataset converter,
the offline tokenizer builder and the async policy server. `paligemma_split_pass` and
`paligemma_backbone` serve the two hosts on LeRobot's PaliGemma backbone (pi0, pi05).
"""
