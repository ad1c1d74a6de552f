"""Shared fixtures: preset parameter sets."""

import pytest

from seal_sim_pkg.params import SealParameters, preset_path


def preset(name: str, **over) -> SealParameters:
    return SealParameters.from_file(preset_path(name), over)


@pytest.fixture
def set1():
    return preset("set1_light_contact")


@pytest.fixture
def set2():
    return preset("set2_heavy_contact")


@pytest.fixture
def ros_env(tmp_path, monkeypatch):
    """ROS settings for one test (fresh domain, localhost, UDP, temp logs), also applied to this process."""
    from seal_sim_pkg.harness import ROS_ENV_KEYS
    from seal_sim_pkg.harness import ros_env as make_env

    env = make_env(tmp_path)
    for k in ROS_ENV_KEYS:
        monkeypatch.setenv(k, env[k])
    return env
