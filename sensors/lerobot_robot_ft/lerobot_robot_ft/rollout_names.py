"""Feature names that survive ``lerobot-rollout``.

LeRobot 0.6.1's ``lerobot-rollout`` hands a policy only the cameras and the scalar features named
``*.pos`` or ``*.vel``, and sends it actions of those names only: a wrench ``force.fx`` or a
delta-pose action ``dx`` would be dropped without a word. `RolloutNames` names every other scalar
``<name>.pos`` on the way out (observation and action features, observations) and takes the
suffix off again on the way in (actions), keeping the order, so a robot's pose, its wrench and its
actions reach the policy with their meaning unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

KEPT_SUFFIXES = (".pos", ".vel")  # what lerobot-rollout keeps of a robot's scalar features
SUFFIX = ".pos"


@dataclass(frozen=True)
class RolloutNames:
    """The renaming for one robot's scalar features (``scalars``: their own names, in order)."""

    scalars: tuple[str, ...]

    @classmethod
    def of(cls, features: dict) -> RolloutNames:
        """From a robot's observation or action features (a scalar's value is ``float``)."""
        return cls(tuple(name for name, kind in features.items() if kind is float))

    def exposed(self, name: str) -> str:
        renamed = name in self.scalars and not name.endswith(KEPT_SUFFIXES)
        return name + SUFFIX if renamed else name

    def features(self, features: dict) -> dict:
        """``features`` with every scalar named as ``lerobot-rollout`` keeps it (order kept)."""
        return {self.exposed(name): kind for name, kind in features.items()}

    def outgoing(self, values: dict) -> dict:
        """An observation (or an applied action) with its scalars renamed."""
        return {self.exposed(name): value for name, value in values.items()}

    def incoming(self, action: dict) -> dict:
        """An action named as ``lerobot-rollout`` sends it, back under the robot's own names.

        Raises KeyError naming the names that are not exposed ones (``lerobot-rollout``'s return
        to the start pose sends the observation's names, for instance).
        """
        own = {self.exposed(name): name for name in self.scalars}
        unknown = sorted(set(action) - set(own))
        if unknown:
            raise KeyError(
                f"unknown action names {unknown}; this robot's actions are {list(own)} "
                "(with lerobot-rollout pass --return_to_initial_position=false: the start pose is not an action)"
            )
        return {own[name]: value for name, value in action.items()}
