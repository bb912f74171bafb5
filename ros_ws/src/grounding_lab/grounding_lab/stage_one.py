"""Stage I as Sect. 5.1 describes it: actions and objects learned apart.

"We do not train the robot to CUT [with] KNIFE but to learn how a KNIFE looks like, and how
to perform the CUT action (independently from the usage of a specific tool)." The dataset
file's stage I sequences pair each action with its own tool's features (docs/dataset.md).
With `Config.stage_one == "split"` every one of them becomes two sequences:

- an *action* sequence: the recorded joints, the vision input silent (features 0); only the
  next-joint outputs carry an error (there is no object to represent);
- an *object* sequence: the tool's features with the arm still (every row the settled home
  posture that starts every recording, row 0); the feature outputs and the next-joint
  outputs (stay at home) carry an error.

Language is silent in both, as in the paper's stage I. The split is derived from the file
in memory, so the committed dataset stays byte-identical.

A motor-only sequence trained closed loop reads only row 0 (home, the same for every
actions) and nothing else that tells the actions apart, so it could only learn their mean:
split stage I is therefore always trained teacher-forced (the recorded joints as
proprioception), whatever `closed_loop_training` says for stages II and III.
"""
from dataclasses import replace

from .data import stage_sequences
from .patterns import build_patterns

KINDS = ("action", "object")


def split_sequences(dataset):
    """The 2N stage I sequences of the split: N action sequences, then N object sequences."""
    firsts = stage_sequences(dataset, (1,))
    actions = [dict(s, kind="action", features=[0.0] * len(s["features"])) for s in firsts]
    objects = []
    for s in firsts:
        still = [list(s["joints_rad"][0]) for _ in s["joints_rad"]]
        still_norm = [list(s["joints_norm"][0]) for _ in s["joints_norm"]]
        objects.append(dict(s, kind="object", joints_rad=still, joints_norm=still_norm))
    return actions + objects


def split_patterns(dataset, config, lower, upper):
    """Patterns for the split stage I: vision zeroed on the action sequences, per-kind masks."""
    seqs = split_sequences(dataset)
    pats = build_patterns(dataset, seqs, config, lower, upper)
    out = pats.layout.outputs
    for n, s in enumerate(seqs):
        pats.mask[n] = 0.0
        pats.mask[n, out["joints"]] = 1.0
        if s["kind"] == "action":
            pats.static[n, pats.layout.in_features] = 0.0       # vision silent
            pats.targets[n, out["features"]] = 0.0
        else:
            pats.mask[n, out["features"]] = 1.0
    pats.names = [f"(stage I {s['kind']}) {s['action'] if s['kind'] == 'action' else s['tool']}" for s in seqs]
    return pats


def stage_patterns(dataset, config, stage, lower, upper):
    """(patterns, config to train them with) for one stage under config.stage_one."""
    if stage == 1 and config.stage_one == "split":
        return split_patterns(dataset, config, lower, upper), replace(config, closed_loop_training=False)
    seqs = stage_sequences(dataset, config.stage_sets[stage - 1])
    return build_patterns(dataset, seqs, config, lower, upper), config
