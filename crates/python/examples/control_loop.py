"""The paper's RBF-STA as a python-control system, closing the loop around a python-control
plant: joint 2 of Table 1 (the flexible joint), discretized with a zero-order hold at Ts.

    python crates/python/examples/control_loop.py

prints the tracking error at the end of each step of the reference, and compares the run
with supertwist's own simulation of the same loop (the ``exact`` integrator is the same
zero-order hold).
"""

import math

import control
import numpy as np

import supertwist
from supertwist.control import nlsys

TS = 1e-3
JM, BM, JL, BL, KS = 0.0035, 0.5, 0.0107, 0.0282, 4.0  # Table 1, joint 2


def plant():
    """The flexible joint, x = [θ, θ', φ, φ'], measured [θ, θ', φ], held torque in."""
    a = [[0, 1, 0, 0], [-KS / JM, -BM / JM, KS / JM, 0], [0, 0, 0, 1], [KS / JL, 0, -KS / JL, -BL / JL]]
    b = [[0], [1 / JM], [0], [0]]
    c = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
    continuous = control.ss(a, b, c, np.zeros((3, 1)))
    return control.c2d(continuous, TS, "zoh", inputs=["u"], outputs=["theta", "theta_dot", "phi"], name="joint")


def controller():
    """The paper's RBF-STA for joint 2 (section 5's gains and learning rates)."""
    return supertwist.RbfSta(
        ts=TS, motor_inertia=JM, motor_damping=BM, link_inertia=JL, link_damping=BL, stiffness=KS,
        lambda1=10.0, lambda2=110.0, eta_w=0.001, eta_b=0.01, eta_c=0.01,
        weights=[0.08147, 0.09058, 0.01270, 0.09134, 0.06324, 0.00975, 0.02785, 0.05469, 0.09575],
    )


def closed_loop(seconds=10.0):
    """Simulates the loop; returns (t, r, theta, u)."""
    rbf = controller()
    loop = control.interconnect(
        [plant(), nlsys(rbf)],
        inplist=["controller.r"], inputs=["r"],
        outlist=["joint.theta", "controller.u"], outputs=["theta", "u"],
        connections=[
            ["controller.theta", "joint.theta"],
            ["controller.theta_dot", "joint.theta_dot"],
            ["controller.phi", "joint.phi"],
            ["joint.u", "controller.u"],
        ],
    )
    n = int(round(seconds / TS))
    t = np.arange(n) * TS
    r = np.where(np.floor(2 * 0.1 * t + 1e-9) % 2 == 0, 1.0, -1.0) * math.radians(20.0)
    response = control.input_output_response(loop, t, r)
    return t, r, response.outputs[0], response.outputs[1]


def supertwist_run(seconds=10.0):
    """The same loop run by supertwist itself: `exact` integration is the zero-order hold."""
    scenario = {
        "name": "control-loop", "duration": seconds, "ts": TS,
        "integrator": {"kind": "exact", "substeps": 1},
        "reference": {"kind": "square", "amplitude_deg": 20.0, "frequency_hz": 0.1},
        "joints": [{
            "plant": {"kind": "flexible-joint", "motor_inertia": JM, "motor_damping": BM,
                      "link_inertia": JL, "link_damping": BL, "stiffness": KS},
            "controllers": [{
                "kind": "rbf-sta", "lambda1": 10.0, "lambda2": 110.0,
                "rbf": {"weights": [0.08147, 0.09058, 0.01270, 0.09134, 0.06324, 0.00975, 0.02785, 0.05469, 0.09575],
                        "eta_w": 0.001, "eta_b": 0.01, "eta_c": 0.01},
            }],
        }],
    }
    return supertwist.run(scenario, progress=False)[0]


if __name__ == "__main__":
    t, r, theta, u = closed_loop()
    ours = supertwist_run()
    for end in (4.999, 9.999):
        k = int(round(end / TS))
        print(f"t = {t[k]:.3f} s: error {math.degrees(r[k] - theta[k]):+.4f}°")
    gap = np.max(np.abs(theta - ours.signals["theta"]))
    print(f"largest difference from supertwist's own run of this loop: {gap:.2e} rad")
