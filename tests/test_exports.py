"""Every package re-exports what it says it does, and the light modules stay light."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest


@pytest.mark.parametrize("package", ["sim", "kb", "grounding", "dsl", "planner"])
def test_every_public_name_resolves(package):
    module = importlib.import_module(package)
    assert module.__all__
    missing = [name for name in module.__all__ if not hasattr(module, name)]
    assert missing == []


def test_the_sensor_contract_does_not_load_the_physics():
    # Grounding on a real robot imports sim.sensors; that must not pull in pymunk.
    code = "import sys, sim.sensors; print('pymunk' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
