"""``press_pump_v1``: `press_pump` with a stroke of hidden, random length on a near-constant-force spring.

In `press_pump` (v0) every stroke is 15 mm long, so an arm that ignores its sensor presses to the seen
head height minus the stroke and a margin, and succeeds whenever the seen height is close enough. Here
the stroke is 6-42 mm long, drawn per episode, and nothing in an image or in the arm's pose tells it:
the spring is soft and preloaded, so it pushes back with 1.8-2.8 N over the whole stroke, and a frame's
pose and force say only "pressing" until the hard stop, where the force climbs at the arm's stiffness.
The force limit (7 N) leaves a few millimetres past the stop. A memory of the arm's motion would find
the stop too (the tool stops following its setpoint); a pi0-style policy's state is its current pose.
``benchmarks/press_pump_v1_design.py`` measures what this buys: the blind expert at each depth, and a
rule that reads the force only every 5 or 10 steps, as a policy executing chunks does.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .press_pump import PressPump, head_weight

STROKES = (0.006, 0.042)  # m, the stroke length's range
STIFFNESS = (10.0, 15.0)  # N/m
PRELOAD = (1.8, 2.2)  # N, what the tool must push to move the head off its top stop (the spring less its weight)


class PressPumpV1(PressPump):
    name = "press_pump_v1"
    max_steps = 300
    force_limit = 7.0
    base_height = 0.075
    stem_half = 0.03
    max_stroke = STROKES[1]

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        super().reset(model, data, rng)  # v0's draws first, so each seed keeps v0's placement
        self.stroke = rng.uniform(*STROKES)
        model.jnt_range[self.joint.id] = (-self.stroke, 0.0)
        stiffness = rng.uniform(*STIFFNESS)
        model.jnt_stiffness[self.joint.id] = stiffness
        model.qpos_spring[self.joint.qposadr[0]] = (head_weight(model) + rng.uniform(*PRELOAD)) / stiffness
