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
