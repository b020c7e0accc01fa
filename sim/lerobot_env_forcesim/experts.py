"""Scripted experts, one per task: force-guided, and a variant that ignores the F/T sensor.

An expert sees what a policy sees (the observation) plus where the cameras put the goal
(`ForceSimEnv.perceived_target`, which is off by a few millimetres); never the true geometry. It
keeps its own setpoint, as the env does (delta actions, clipped the same way), and acts on it.
"""

from __future__ import annotations

import numpy as np

from .env import ACTION_LIMIT, WORKSPACE, ForceSimEnv
from .tasks.press_pump import STROKE_DONE

PRESS_STIFFNESS = 1500.0  # N/m, the controller's vertical stiffness: force ~ stiffness x setpoint depth


class Expert:
    """Base: setpoint bookkeeping; subclasses choose the next setpoint in `plan`."""

    def __init__(self, use_force: bool = True) -> None:
        self.use_force = use_force

    def reset(self, env: ForceSimEnv, observation: dict) -> None:
        self.env = env
        self.setpoint = np.asarray(observation["agent_pos"][:3], dtype=np.float64).copy()
        self.target = env.perceived_target()
        self.phase = "approach"
        self.steps_in_phase = 0

    def act(self, observation: dict) -> np.ndarray:
        desired = self.plan(
            np.asarray(observation["agent_pos"][:3], dtype=np.float64),
            np.asarray(observation["force"], dtype=np.float64),
        )
        delta = np.clip(desired - self.setpoint, -ACTION_LIMIT[:3], ACTION_LIMIT[:3])
        self.setpoint = np.clip(self.setpoint + delta, *WORKSPACE)
        self.steps_in_phase += 1
        return np.concatenate([delta, np.zeros(3)]).astype(np.float32)

    def go(self, phase: str) -> None:
        self.phase, self.steps_in_phase = phase, 0

    def follow(self, tcp: np.ndarray, force: np.ndarray) -> None:
        """Shadowing a policy (`expert_labels.py`): take up the phase the state is in when the policy, not
        this expert, brought it there. By default the phase machine runs on as when the expert drives."""

    def plan(self, tcp: np.ndarray, force: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class InsertPlugExpert(Expert):
    """Above the seen hole; down until the face pushes back; spiral while pressing; push in on the drop.

    Without force: down to the seen hole's bottom at the seen spot, and keep pushing.
    """

    CONTACT_N, SEARCH_DEPTH, DROP = 3.0, 0.003, 0.0015  # N; m below the face (~4.5 N); m
    PITCH, SPEED, MAX_RADIUS = 0.0007, 0.0007, 0.006  # m per turn; m per step along the spiral; m

    def plan(self, tcp: np.ndarray, force: np.ndarray) -> np.ndarray:
        above = self.target + np.array([0, 0, 0.015])
        if self.phase == "approach":
            if np.linalg.norm(tcp - above) < 0.002:
                self.go("descend")
            return above
        if not self.use_force:
            return np.array([*self.target[:2], self.target[2] - 0.03])
        if self.phase == "descend":
            if force[2] > self.CONTACT_N:
                self.contact_z = tcp[2]
                self.theta = 0.0
                self.go("search")
                return np.array([*tcp[:2], self.contact_z - self.SEARCH_DEPTH])
            return self.setpoint + np.array([0, 0, -0.002])
        if self.phase == "search":
            if tcp[2] < self.contact_z - self.DROP:
                self.go("insert")
                return np.array([*tcp[:2], tcp[2] - 0.006])
            radius = self.PITCH * self.theta / (2 * np.pi)
            self.theta += self.SPEED / max(radius, 0.001)
            if radius > self.MAX_RADIUS:
                self.theta = 0.0
            spot = self.target[:2] + radius * np.array([np.cos(self.theta), np.sin(self.theta)])
            return np.array([*spot, self.contact_z - self.SEARCH_DEPTH])
        return np.array([*tcp[:2], tcp[2] - 0.006])  # insert: ~9 N down, sideways compliant


class PressPumpExpert(Expert):
    """Onto the head; press 1 mm a step until the tool stops following (the hard stop); lift off.

    Without force: press to the seen head height minus the stroke and a 5 mm margin, then lift off.
    """

    STROKE, CONTACT_N, HOVER = 0.015, 1.0, 0.012  # m, N, m above the seen head
    STEP = 0.001  # m: how far each press step moves the setpoint down
    MIN_TRAVEL = 0.0  # m: the shortest stroke, before which a stall is the spring's preload, not the stop
    BLIND_DEPTH = STROKE + 0.005  # m below the seen head: where the blind expert presses to
    BLIND_STEP = 0.01  # m: how far it moves the setpoint down a step (the action limit: straight there)
    # m: the pusher's axis this near the head's presses it through (the 15 mm pusher overlaps the 22 mm head;
    # tested from 30 mm off); the setpoint this far below hovering
    ON_HEAD, BELOW_HOVER = 0.03, 0.003

    def follow(self, tcp: np.ndarray, force: np.ndarray) -> None:
        """Press whenever the tool is over the head with the stroke unfinished and touches it or is commanded
        below the hover point, however it got there; release once the stroke is done. The stroke reached
        is the task's (privileged: a labeller may read it, a policy may not). On the expert's own episode
        no jump fires: it presses from the hover point and releases on the hard stop, after the stroke is
        done (tested)."""
        hover_z = self.target[2] + self.HOVER
        over = np.linalg.norm(tcp[:2] - self.target[:2]) < self.ON_HEAD
        on_head = over and (force[2] > self.CONTACT_N or self.setpoint[2] < hover_z - self.BELOW_HOVER)
        stroke_done = self.env.task.pressed >= STROKE_DONE
        if self.phase == "approach" and stroke_done:
            self.go("release")
        elif self.phase != "press" and on_head and not stroke_done:
            self.go("press")
            self.last_z = self.contact_z = tcp[2]

    def plan(self, tcp: np.ndarray, force: np.ndarray) -> np.ndarray:
        above = self.target + np.array([0, 0, self.HOVER])
        if self.phase == "approach":
            if np.linalg.norm(tcp - above) < 0.002:
                self.go("press")
                self.last_z = self.contact_z = tcp[2]
            return above
        if self.phase == "press":
            if self.use_force:
                moved = self.last_z - tcp[2]
                self.last_z = tcp[2]
                if force[2] <= self.CONTACT_N:
                    self.contact_z = tcp[2]  # where the head was last touched lightly
                travelled = self.contact_z - tcp[2] >= self.MIN_TRAVEL
                if force[2] > self.CONTACT_N and moved < 0.3 * self.STEP and travelled and self.steps_in_phase > 2:
                    self.go("release")  # the tool no longer follows the setpoint: end of stroke
                return self.setpoint + np.array([0, 0, -self.STEP])
            bottom = self.target[2] - self.BLIND_DEPTH
            if self.setpoint[2] <= bottom + 1e-6:
                self.go("release")
            return np.array([*self.target[:2], max(self.setpoint[2] - self.BLIND_STEP, bottom)])
        return np.array([*self.target[:2], self.target[2] + 0.03])  # release: lift off


class PressPumpV1Expert(PressPumpExpert):
    """`PressPumpExpert` for `press_pump_v1`, pressing 0.3 mm a step: a policy that copies it and executes 10
    actions of a chunk before it reads the force again gets at most 3 mm past the stop. It counts a stall
    as the stop only 4 mm into the stroke (the preloaded spring stalls the tool at first touch). Blind, it
    presses as slowly to 24 mm below the seen head: the best depth on the validation seeds
    (`benchmarks/press_pump_v1_design.py`)."""

    STEP, MIN_TRAVEL = 0.0003, 0.004
    BLIND_DEPTH, BLIND_STEP = 0.024, STEP


class WipeBoardExpert(Expert):
    """Down onto the first mark; sweep both rows holding 10 N with a force loop; no force: follow the seen plane."""

    FORCE, GAIN, SPEED = 10.0, 0.5, 0.004  # N, fraction of the force error corrected a step, m a step

    def reset(self, env: ForceSimEnv, observation: dict) -> None:
        super().reset(env, observation)
        marks = env.task.perceived_marks()
        first, last = marks[0], marks[len(marks) // 2 - 1]
        second_first, second_last = marks[len(marks) // 2], marks[-1]
        margin = np.array([0.012, 0, 0])
        self.waypoints = [first - margin, last + margin, second_last + margin, second_first - margin]
        self.target = self.waypoints[0]
        self.depth = 0.0  # setpoint below the seen surface, m

    def plan(self, tcp: np.ndarray, force: np.ndarray) -> np.ndarray:
        above = self.target + np.array([0, 0, 0.012])
        if self.phase == "approach":
            if np.linalg.norm(tcp - above) < 0.002:
                self.go("descend" if self.use_force else "wipe")
                self.depth = -0.012 if self.use_force else self.FORCE / PRESS_STIFFNESS
                self.leg = 1
            return above
        if self.phase == "descend":
            self.depth += 0.002
            if force[2] > 2.0:
                self.go("wipe")
            return self._along(tcp)
        if self.use_force:
            self.depth += self.GAIN * (self.FORCE - force[2]) / PRESS_STIFFNESS
        return self._along(tcp)

    def _along(self, tcp: np.ndarray) -> np.ndarray:
        """Next setpoint along the current leg, ``depth`` below the seen surface."""
        if self.phase == "wipe" and self.leg < len(self.waypoints):
            goal = self.waypoints[self.leg]
            step = goal[:2] - self.setpoint[:2]
            if np.linalg.norm(step) < 0.001:
                self.leg += 1
            xy = self.setpoint[:2] + np.clip(step, -self.SPEED, self.SPEED)
        else:
            xy = self.setpoint[:2]
        return np.array([*xy, self.waypoints[0][2] - self.depth])


EXPERTS = {
    "insert_plug": InsertPlugExpert,
    "press_pump": PressPumpExpert,
    "press_pump_v1": PressPumpV1Expert,
    "wipe_board": WipeBoardExpert,
}


def make_expert(task: str, use_force: bool = True) -> Expert:
    if task not in EXPERTS:
        raise ValueError(f"no expert for task {task!r}; experts: {sorted(EXPERTS)}")
    return EXPERTS[task](use_force)


def run_episode(env: ForceSimEnv, expert: Expert, seed: int, on_step=None) -> dict:
    """Roll one episode out; ``on_step(observation, action)`` sees every step. Returns the final info."""
    observation, info = env.reset(seed=seed)
    expert.reset(env, observation)
    for _ in range(env.task.max_steps):
        action = expert.act(observation)
        if on_step is not None:
            on_step(observation, action)
        observation, _, terminated, _, info = env.step(action)
        if terminated:
            break
    return info
