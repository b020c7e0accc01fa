"""``force-adapter-policy-server``: LeRobot's async policy server, serving the force-aware policy types too.

LeRobot's server accepts a fixed list of policy types (``SUPPORTED_POLICIES`` in
`lerobot.async_inference.constants`). This command imports the installed plugins, adds to that list
every registered type whose config has a ``force_adapter`` (``pi0_force``, ``pi05_force``,
``smolvla_force``), and runs LeRobot's server, with LeRobot's flags. LeRobot's robot client is used
as it is: it sends the robot's raw observation; with `lerobot_robot_ft.WithFTSensor` the wrench arrives folded into the state, which
the force-aware types' processors split off again (`ForceShapeProcessorStep`).

    force-adapter-policy-server --host=127.0.0.1 --port=8080 --fps=20
    python -m lerobot.async_inference.robot_client --server_address=127.0.0.1:8080 \\
        --robot.type=with_ft_sensor --robot.robot.type=... --robot.sensor.type=netft ... \\
        --policy_type=pi0_force --pretrained_name_or_path=<checkpoint> --actions_per_chunk=20 --fps=20
"""

from __future__ import annotations

from dataclasses import fields


def force_aware_policy_types() -> list[str]:
    """The registered policy types whose config carries a force adapter."""
    from lerobot.configs import PreTrainedConfig

    choices = PreTrainedConfig.get_known_choices().items()
    return sorted(name for name, config in choices if any(f.name == "force_adapter" for f in fields(config)))


def allow_force_aware_policies() -> list[str]:
    """Import the installed plugins and let LeRobot's policy server accept their force-aware types."""
    from lerobot.async_inference.constants import SUPPORTED_POLICIES
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    added = [name for name in force_aware_policy_types() if name not in SUPPORTED_POLICIES]
    SUPPORTED_POLICIES.extend(added)  # the list the server module imported, changed in place
    return added


def main() -> None:
    from lerobot.async_inference.policy_server import serve

    allow_force_aware_policies()
    serve()
