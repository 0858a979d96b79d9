"""Built-in model variants (placeholder: the full catalogue is being written)."""

from __future__ import annotations

import numpy as np

from .problem import TrackingProblem
from .references import constant, ramp, step
from .variants import Variant, register


@register("double-integrator")
def double_integrator() -> Variant:
    dt = 0.1
    p = TrackingProblem(A=[[1, dt], [0, 1]], B=[[dt * dt / 2], [dt]], Cr=[[1, 0]], Q1=[0, 1], Q2=[10], R=[0.1],
                        dt=dt, name="double-integrator", state_labels=("position", "velocity"),
                        input_labels=("force",), output_labels=("position",))
    K = 300
    return Variant(name="double-integrator", description="Double integrator, position tracking (r = m = 1).",
                   source="textbook double integrator, ZOH at T = 0.1 s", problem=p, x0=np.array([0.5, 0.0]),
                   r_const=np.array([1.0]), horizon=K,
                   references={"step": step(K + 1, [1.0], start=10), "ramp": ramp(K + 1, [0.01])},
                   tags=("square",))
