"""Small, fast forcesim envs (64 px cameras) shared by the simulator tests."""

import pytest
from lerobot_env_forcesim.env import ForceSimEnv


@pytest.fixture(scope="session")
def make_env():
    envs = {}

    def make(task: str = "insert_plug", variant: str = "default", **kwargs) -> ForceSimEnv:
        key = (task, variant, tuple(sorted(kwargs.items())))
        if key not in envs:
            envs[key] = ForceSimEnv(task, variant=variant, image_size=kwargs.pop("image_size", 64), **kwargs)
        return envs[key]

    yield make
    for env in envs.values():
        env.close()
