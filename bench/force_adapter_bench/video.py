"""A side-by-side video: policies on the same scene, their front camera above, the force each one
felt below, drawn as the episodes run (matplotlib frames, written by imageio through PyAV)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .rollouts import Rollout
from .sections import pyplot

FPS = 20  # the simulator's control rate: one frame a control step, played in real time


def side_by_side(rollouts: dict[str, Rollout], path: Path, fps: int = FPS) -> Path:
    """Write ``path`` (mp4): one column per named rollout (their frames and forces kept), and under them
    the magnitude of each one's force reading over time; an episode that ended holds its last frame."""
    import imageio.v3 as iio

    plt = pyplot()
    names, episodes = list(rollouts), list(rollouts.values())
    if not episodes or any(e.frames is None or e.force is None for e in episodes):
        raise ValueError("side_by_side needs rollouts run with keep=True (their frames and force)")
    steps = max(len(e.frames) for e in episodes)
    forces = [np.linalg.norm(e.force[:, :3], axis=1) for e in episodes]
    fig = plt.figure(figsize=(2.4 * len(episodes), 3.6), dpi=100)
    grid = fig.add_gridspec(2, len(episodes), height_ratios=[2.2, 1])
    images, lines = [], []
    for column, (name, episode) in enumerate(zip(names, episodes)):
        ax = fig.add_subplot(grid[0, column])
        images.append(ax.imshow(episode.frames[0], interpolation="nearest"))
        ax.set_title(f"{name}: {'success' if episode.success else 'failure'}", fontsize=8)
        ax.axis("off")
    trace = fig.add_subplot(grid[1, :])
    for column, name in enumerate(names):
        (line,) = trace.plot([], [], color=f"C{column}", label=name)
        lines.append(line)
    trace.set(xlim=(0, (steps - 1) / fps), ylim=(0, 1.1 * max(float(f.max()) for f in forces) + 1e-6),
              xlabel="time (s)", ylabel="|force| (N)")  # fmt: skip
    trace.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    frames = []
    for t in range(steps):
        for image, line, episode, force in zip(images, lines, episodes, forces):
            shown = min(t, len(episode.frames) - 1)
            image.set_data(episode.frames[shown])
            line.set_data(np.arange(shown + 1) / fps, force[: shown + 1])
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    path.parent.mkdir(parents=True, exist_ok=True)
    height, width = (size - size % 2 for size in frames[0].shape[:2])  # H.264 takes even sizes
    iio.imwrite(path, np.stack(frames)[:, :height, :width], fps=fps, codec="libx264", plugin="pyav")
    return path
