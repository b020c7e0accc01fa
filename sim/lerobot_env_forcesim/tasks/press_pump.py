"""``press_pump``: press a spring-loaded pump head through its full stroke, then let it go.

The head sits on a 15 mm slide joint with a spring of random stiffness (300-800 N/m) and a hard
stop at the end of the stroke; the pump stands at a random height (0-20 mm), which the cameras
resolve to about +/-5 mm. The end of the stroke cannot be seen, but it can be felt: the force
stops following the spring and rises at the arm's stiffness. Success: the stroke completed
(>= 95%), then released (the head back up and the tool off it), never above the force limit.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from ..scene import TABLE_TOP, occluder, sub
from .base import StepView, Task

STROKE = 0.015
BASE_HEIGHT = 0.05  # m, head top above the table at height offset 0
HEAD_HALF = 0.005
STROKE_DONE = 0.95  # the stroke fraction that counts as pressed all the way (success needs it)


def head_weight(model: mujoco.MjModel) -> float:
    """N: what the pump head (and its stem) weighs, which the spring carries before any push."""
    return float(model.body_subtreemass[model.body("head").id] * -model.opt.gravity[2])


class PressPump(Task):
    name = "press_pump"
    instruction = "press the pump head all the way down and release it"
    max_steps = 200
    force_limit = 20.0
    base_height = BASE_HEIGHT
    max_stroke = STROKE  # m: the pump body stands clear of the head at this stroke
    stem_half = 0.02  # m: half the visible stem under the head, which reaches into the body

    @classmethod
    def variants(cls) -> tuple[str, ...]:
        return ("default", "high", "occluded")

    def tool(self) -> ET.Element:
        tool = ET.Element("body", {"name": "tool"})
        sub(
            tool,
            "geom",
            name="pusher",
            type="cylinder",
            size=(0.015, 0.015),
            pos=(0, 0, 0.015),
            rgba=(0.2, 0.5, 0.8, 1),
            mass=0.08,
        )
        sub(tool, "site", name="tcp", pos=(0, 0, 0.03), size=0.002)
        return tool

    def objects(self) -> list[ET.Element]:
        pump = ET.Element("body", {"name": "pump", "pos": f"0.5 0 {TABLE_TOP}", "mocap": "true"})
        sub(pump, "geom", type="cylinder", size=(0.03, 0.1), pos=(0, 0, -0.1 + self.base_height - self.max_stroke - 2 * HEAD_HALF - 0.005),
            rgba=(0.75, 0.75, 0.78, 1))  # fmt: skip
        head = sub(pump, "body", name="head", pos=(0, 0, self.base_height - HEAD_HALF))
        sub(head, "joint", name="plunger", type="slide", axis=(0, 0, 1), range=(-STROKE, 0), stiffness=500, damping=3,
            limited="true", solreflimit=(0.01, 1))  # fmt: skip
        sub(head, "geom", name="head", type="cylinder", size=(0.022, HEAD_HALF), rgba=(0.85, 0.3, 0.25, 1), mass=0.05)
        sub(head, "geom", type="cylinder", size=(0.006, self.stem_half), pos=(0, 0, -self.stem_half), rgba=(0.6, 0.6, 0.6, 1), mass=0.01,
            contype=0, conaffinity=0)  # fmt: skip
        objects = [pump]
        if self.variant == "occluded":
            objects.append(occluder(TABLE_TOP + 0.1, 0.05))
        return objects

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        height = rng.uniform(*((0.02, 0.05) if self.variant == "high" else (0.0, 0.02)))
        self.base = np.array([rng.uniform(0.45, 0.55), rng.uniform(-0.06, 0.06), TABLE_TOP + height])
        data.mocap_pos[model.body("pump").mocapid[0]] = self.base
        self.joint = model.joint("plunger")
        stiffness = rng.uniform(300, 800)
        model.jnt_stiffness[self.joint.id] = stiffness
        # preloaded against the top stop
        model.qpos_spring[self.joint.qposadr[0]] = head_weight(model) / stiffness + 0.002
        self.seen_height_error = rng.uniform(-0.005, 0.005)
        self.stroke = STROKE
        self.pressed = 0.0
        self.released = False

    def perceived_target(self) -> np.ndarray:
        """The head's top face centre, as seen."""
        return self.base + np.array([0.0, 0.0, self.base_height + self.seen_height_error])

    def depth(self, data: mujoco.MjData) -> float:
        """m: how far the head is pressed below its rest (the plunger joint's negated position)."""
        return -float(data.qpos[self.joint.qposadr[0]])

    def update(self, model: mujoco.MjModel, data: mujoco.MjData, view: StepView) -> None:
        compression = self.depth(data) / self.stroke
        self.pressed = max(self.pressed, compression)
        self.metrics.extra["max_stroke_fraction"] = self.pressed
        head_top = self.base[2] + self.base_height - compression * self.stroke
        off = view.tcp_pos[2] > head_top + 0.005 and view.wrench[2] < 0.5
        if self.pressed >= STROKE_DONE and compression < 0.1 and off:
            self.released = True

    def succeeded(self) -> bool:
        return self.released and not self.failed()
