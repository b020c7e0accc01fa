"""The scene: Menagerie's Panda with light visual meshes, the F/T sensor chain, two cameras that render."""

import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from lerobot_env_forcesim.tasks import TASKS


@pytest.mark.parametrize("task", sorted(TASKS))
def test_every_task_builds_and_both_cameras_render(make_env, task):
    env = make_env(task)
    model = env.model
    assert model.nu == 7 and model.sensor("ft_force").dim[0] == 3 and model.sensor("ft_torque").dim[0] == 3
    assert model.body(model.site("ft_site").bodyid[0]).name == "ft_sensor"
    assert model.body(model.body("tool").parentid[0]).name == "ft_sensor"
    observation, _ = env.reset(seed=0)
    for camera in ("front", "wrist"):
        image = observation["pixels"][camera]
        assert image.shape == (64, 64, 3) and image.dtype == np.uint8
        assert image.std() > 10, f"{camera} camera sees a blank image"
    assert not np.array_equal(observation["pixels"]["front"], observation["pixels"]["wrist"])


def test_visual_meshes_are_simplified(make_env):
    model = make_env().model
    visual = [
        g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and model.geom_group[g] == 2
    ]
    faces = sum(int(model.mesh_facenum[model.geom_dataid[g]]) for g in visual)
    assert 5_000 < faces < 30_000  # Menagerie ships ~126k


def test_importing_mujoco_first_without_a_gl_backend_gives_a_clear_error():
    environment = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY")}
    code = "import mujoco\nfrom lerobot_env_forcesim.env import ForceSimEnv\nForceSimEnv('insert_plug')"
    result = subprocess.run(
        [sys.executable, "-c", code], check=False, env=environment, capture_output=True, text=True, timeout=120
    )
    assert result.returncode != 0
    assert "MuJoCo could not create an offscreen OpenGL context" in result.stderr
    assert "import lerobot_env_forcesim before mujoco" in result.stderr
