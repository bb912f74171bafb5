"""The arm-move rule: the bridge's arm reaches each set-point in two thirds of a network step.

It settles in the last third, so the joints the next step reads are the set-point, as the
network's own output was when it was trained closed loop. The step period itself has one home,
the network's runner (grounding_net.runner.RunnerConfig: a step is due step_period after the
last one); the harness gives the bridge its arm_move_time from the period in force
(icub_graph.launch), so the two cannot disagree. Pure.
"""
from __future__ import annotations

from grounding_net.runner import RunnerConfig

STEP_PERIOD_S = RunnerConfig().step_period
ARM_MOVE_SHARE = 2 / 3


def arm_move_time(step_period: float) -> float:
    """s the arm takes to reach a set-point when the network steps every `step_period` s."""
    return round(step_period * ARM_MOVE_SHARE, 4)
