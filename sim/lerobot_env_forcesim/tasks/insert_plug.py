"""``insert_plug``: a plug on the wrist into a socket the cameras cannot localize well enough.

The socket's hole has ~0.5 mm radial clearance and is 30 mm deep; its top stands at a random
height (0-20 mm above nominal). A visual-only cover hides the hole and shows a marker 2-4 mm away
from it, so vision alone places the plug on the socket's top face, not in the hole: finding it
takes contact (descend until the face pushes back, search while pressing, feel the plug drop).
Success: the plug seated (tip within 3 mm of the hole's bottom) without exceeding the force limit.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from ..scene import TABLE_TOP, occluder, sub
from .base import StepView, Task

PLUG_RADIUS = 0.010
PLUG_LENGTH = 0.05
HOLE_DEPTH = 0.030
RING_SEGMENTS = 24
SOCKET_BASE = 0.04  # m, socket top above the table at height offset 0
SOCKET_HALF = 0.035  # m, half width of the socket block


class InsertPlug(Task):
    name = "insert_plug"
    instruction = "insert the plug into the socket"
    max_steps = 300
    force_limit = 20.0  # N, a connector's typical insertion limit

    @classmethod
    def variants(cls) -> tuple[str, ...]:
        return ("default", "tight", "square", "high", "occluded", "unstable")

    @property
    def clearance(self) -> float:
        return 0.00025 if self.variant == "tight" else 0.0005

    def tool(self) -> ET.Element:
        tool = ET.Element("body", {"name": "tool"})
        sub(tool, "geom", type="cylinder", size=(0.018, 0.01), pos=(0, 0, 0.01), rgba=(0.15, 0.15, 0.15, 1),
            contype=0, conaffinity=0, mass=0.05)  # fmt: skip
        shape = "box" if self.variant == "square" else "cylinder"
        half = PLUG_RADIUS / np.sqrt(2)  # the square plug: corners on the round plug's circle
        size = (half, half, PLUG_LENGTH / 2) if shape == "box" else (PLUG_RADIUS, PLUG_LENGTH / 2)
        sub(tool, "geom", name="plug", type=shape, size=size, pos=(0, 0, 0.02 + PLUG_LENGTH / 2),
            rgba=(0.85, 0.75, 0.2, 1), mass=0.05)  # fmt: skip
        sub(tool, "site", name="tcp", pos=(0, 0, 0.02 + PLUG_LENGTH), size=0.002)
        return tool

    def objects(self) -> list[ET.Element]:
        socket = ET.Element("body", {"name": "socket", "pos": f"0.5 0 {TABLE_TOP + SOCKET_BASE}"})
        if self.variant == "unstable":  # a compliant mount: the socket can shift a few mm sideways
            for axis, name in (("1 0 0", "mount_x"), ("0 1 0", "mount_y")):
                sub(
                    socket,
                    "joint",
                    name=name,
                    type="slide",
                    axis=axis,
                    stiffness=800,
                    damping=20,
                    range=(-0.004, 0.004),
                )
            sub(socket, "inertial", pos=(0, 0, 0), mass=0.5, diaginertia=(1e-3, 1e-3, 1e-3))
        else:
            socket.set("mocap", "true")
        hole = PLUG_RADIUS + self.clearance
        wall = (SOCKET_HALF - hole) / 2
        angle_step = 2 * np.pi / RING_SEGMENTS
        chord = (hole + wall) * np.tan(angle_step / 2) * 1.15
        for i in range(RING_SEGMENTS):  # the hole: a ring of boxes, top at z = 0, bottom plate below
            a = i * angle_step
            r = hole + wall
            sub(socket, "geom", type="box", size=(wall, chord, HOLE_DEPTH / 2),
                pos=(r * np.cos(a), r * np.sin(a), -HOLE_DEPTH / 2), euler=(0, 0, a), rgba=(0.3, 0.3, 0.35, 1))  # fmt: skip
        sub(socket, "geom", type="box", size=(SOCKET_HALF, SOCKET_HALF, 0.005), pos=(0, 0, -HOLE_DEPTH - 0.005),
            rgba=(0.3, 0.3, 0.35, 1))  # fmt: skip
        sub(socket, "geom", name="pedestal", type="box", size=(SOCKET_HALF, SOCKET_HALF, 0.05),
            pos=(0, 0, -HOLE_DEPTH - 0.06), rgba=(0.35, 0.35, 0.4, 1))  # fmt: skip
        # What the cameras see: a cover over the hole, its marker where the hole seems to be.
        sub(socket, "geom", name="cover", type="box", size=(SOCKET_HALF, SOCKET_HALF, 0.0005), pos=(0, 0, 0.0006),
            rgba=(0.3, 0.3, 0.35, 1), contype=0, conaffinity=0, group=1)  # fmt: skip
        sub(socket, "geom", name="marker", type="cylinder", size=(PLUG_RADIUS, 0.0005), pos=(0, 0, 0.0012),
            rgba=(0.05, 0.05, 0.05, 1), contype=0, conaffinity=0, group=1)  # fmt: skip
        objects = [socket]
        if self.variant == "occluded":
            objects.append(occluder(TABLE_TOP + 0.12, 0.06))
        return objects

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        height_range = (0.02, 0.05) if self.variant == "high" else (0.0, 0.02)
        self.top = np.array(
            [rng.uniform(0.45, 0.55), rng.uniform(-0.06, 0.06), TABLE_TOP + SOCKET_BASE + rng.uniform(*height_range)]
        )
        angle = rng.uniform(0, 2 * np.pi)
        self.marker_offset = rng.uniform(0.002, 0.004) * np.array([np.cos(angle), np.sin(angle), 0.0])
        self.seen_height_error = rng.uniform(-0.005, 0.005)  # ~1 px of the front camera
        body = model.body("socket")
        if body.mocapid[0] >= 0:
            data.mocap_pos[body.mocapid[0]] = self.top
        else:
            model.body_pos[body.id] = self.top
        model.geom_pos[model.geom("marker").id][:2] = self.marker_offset[:2]
        self.seated = False

    def perceived_target(self) -> np.ndarray:
        return self.top + self.marker_offset + np.array([0.0, 0.0, self.seen_height_error])

    def hole_center(self, data: mujoco.MjData) -> np.ndarray:
        return data.xpos[mujoco.mj_name2id(data.model, mujoco.mjtObj.mjOBJ_BODY, "socket")].copy()

    def update(self, model: mujoco.MjModel, data: mujoco.MjData, view: StepView) -> None:
        hole = self.hole_center(data)
        depth = hole[2] - view.tcp_pos[2]
        lateral = np.linalg.norm(view.tcp_pos[:2] - hole[:2])
        self.metrics.extra["insertion_depth_mm"] = max(
            self.metrics.extra.get("insertion_depth_mm", 0.0), depth * 1000 if lateral < 0.003 else 0.0
        )
        self.seated = lateral < 0.003 and depth > HOLE_DEPTH - 0.003

    def succeeded(self) -> bool:
        return self.seated and not self.failed()
