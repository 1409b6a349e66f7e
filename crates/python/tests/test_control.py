"""python-control: a stepped controller as a discrete-time nlsys closes the loop around a
python-control plant and gives supertwist's own run of that loop."""

import importlib.util
import pathlib

import numpy as np

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "control_loop.py"


def load_example():
    spec = importlib.util.spec_from_file_location("control_loop", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_python_control_loop_is_supertwists_loop():
    ex = load_example()
    t, r, theta, u = ex.closed_loop(seconds=6.0)
    ours = ex.supertwist_run(seconds=6.0)
    assert np.max(np.abs(theta - ours.signals["theta"])) < 1e-9
    assert np.max(np.abs(u - ours.signals["u"])) < 1e-6
    # And it tracks: within 0.01° at the end of the first step.
    k = int(round(4.999 / ex.TS))
    assert abs(np.degrees(r[k] - theta[k])) < 0.01
