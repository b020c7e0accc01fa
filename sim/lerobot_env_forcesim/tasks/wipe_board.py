"""``wipe_board``: wipe two rows of marks off a board whose height and tilt vary, in a force band.

The board stands at a random height (0-20 mm, seen to about +/-5 mm) and is tilted by up to 6
degrees about each horizontal axis, which the cameras do not resolve; over its 18 cm that is up
to 9 mm of height, more than the 5-15 N band allows at the arm's 1500 N/m. A mark counts as wiped
when the pad passes over it pressing within the band. Success: at least 80% of the marks wiped,
never above the force limit.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from ..scene import TABLE_TOP, sub
from .base import StepView, Task

BAND = (5.0, 15.0)  # N
ROWS, COLUMNS = 2, 8
PITCH = 0.02  # m between marks
BOARD_HALF = (0.09, 0.04, 0.005)
BOARD_HEIGHT = 0.04  # m, board surface above the table at height offset 0
REACH = 0.012  # m, how close the pad centre must pass over a mark


def mark_offsets() -> np.ndarray:
    """Mark centres in the board frame [ROWS*COLUMNS, 2]."""
    xs = (np.arange(COLUMNS) - (COLUMNS - 1) / 2) * PITCH
    ys = (np.arange(ROWS) - (ROWS - 1) / 2) * 0.03
    return np.array([(x, y) for y in ys for x in xs])


class WipeBoard(Task):
    name = "wipe_board"
    instruction = "wipe the marks off the board"
    max_steps = 300
    force_limit = 30.0
    required_fraction = 0.8

    @classmethod
    def variants(cls) -> tuple[str, ...]:
        return ("default", "high", "flat")

    def tool(self) -> ET.Element:
        tool = ET.Element("body", {"name": "tool"})
        sub(
            tool,
            "geom",
            type="cylinder",
            size=(0.01, 0.01),
            pos=(0, 0, 0.01),
            rgba=(0.3, 0.3, 0.3, 1),
            contype=0,
            conaffinity=0,
            mass=0.02,
        )
        sub(tool, "geom", name="pad", type="box", size=(0.015, 0.015, 0.006), pos=(0, 0, 0.026), rgba=(0.95, 0.85, 0.3, 1),
            friction=(0.2, 0.005, 0.0001), mass=0.03)  # fmt: skip
        sub(tool, "site", name="tcp", pos=(0, 0, 0.032), size=0.002)
        return tool

    def objects(self) -> list[ET.Element]:
        board = ET.Element("body", {"name": "board", "pos": f"0.5 0 {TABLE_TOP + BOARD_HEIGHT}", "mocap": "true"})
        sub(board, "geom", name="board", type="box", size=BOARD_HALF, pos=(0, 0, -BOARD_HALF[2]), rgba=(0.95, 0.95, 0.95, 1),
            friction=(0.2, 0.005, 0.0001))  # fmt: skip
        sub(
            board,
            "geom",
            type="box",
            size=(0.02, 0.02, 0.05),
            pos=(0, 0, -0.06),
            rgba=(0.4, 0.4, 0.45, 1),
            contype=0,
            conaffinity=0,
        )
        for i, (x, y) in enumerate(mark_offsets()):
            sub(board, "geom", name=f"mark{i}", type="box", size=(0.006, 0.006, 0.0003), pos=(x, y, 0.0003),
                rgba=(0.1, 0.2, 0.7, 1), contype=0, conaffinity=0)  # fmt: skip
        return [board]

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        height = rng.uniform(*((0.02, 0.05) if self.variant == "high" else (0.0, 0.02)))
        self.centre = np.array([rng.uniform(0.47, 0.53), rng.uniform(-0.05, 0.05), TABLE_TOP + BOARD_HEIGHT + height])
        tilt = np.zeros(3) if self.variant == "flat" else np.radians(rng.uniform(-6, 6, size=3)) * np.array([1, 1, 0])
        self.quat = np.zeros(4)
        mujoco.mju_euler2Quat(self.quat, tilt, "xyz")
        mocap = model.body("board").mocapid[0]
        data.mocap_pos[mocap], data.mocap_quat[mocap] = self.centre, self.quat
        self.rotation = np.zeros(9)
        mujoco.mju_quat2Mat(self.rotation, self.quat)
        self.rotation = self.rotation.reshape(3, 3)
        self.marks = [model.geom(f"mark{i}").id for i in range(ROWS * COLUMNS)]
        model.geom_rgba[self.marks, 3] = 1.0
        self.wiped = np.zeros(len(self.marks), dtype=bool)
        self.seen_height_error = rng.uniform(-0.005, 0.005)
        self.in_band_steps = self.contact_steps = 0

    def perceived_target(self) -> np.ndarray:
        """The board's surface centre as seen (tilt not resolved)."""
        return self.centre + np.array([0.0, 0.0, self.seen_height_error])

    def perceived_marks(self) -> np.ndarray:
        """Mark centres [n, 3] as seen: on the untilted board at the seen height."""
        target = self.perceived_target()
        return np.array([[target[0] + x, target[1] + y, target[2]] for x, y in mark_offsets()])

    def update(self, model: mujoco.MjModel, data: mujoco.MjData, view: StepView) -> None:
        press = float(view.wrench[2])
        in_band = BAND[0] <= press <= BAND[1]
        if press > 1.0:
            self.contact_steps += 1
            self.in_band_steps += in_band
        if in_band:
            local = self.rotation.T @ (view.tcp_pos - self.centre)
            near = np.linalg.norm(mark_offsets() - local[:2], axis=1) < REACH
            self.wiped |= near
            model.geom_rgba[np.array(self.marks)[self.wiped], 3] = 0.0
        self.metrics.extra["wiped_fraction"] = float(self.wiped.mean())
        self.metrics.extra["in_band_fraction"] = self.in_band_steps / max(self.contact_steps, 1)

    def succeeded(self) -> bool:
        return self.wiped.mean() >= self.required_fraction and not self.failed()
