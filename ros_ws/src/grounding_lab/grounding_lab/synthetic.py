"""A synthetic stand-in for data/dataset_v1.json with exactly the contract's schema.

Used by tests when the simulator-made file is absent and while it is being produced.
Joint curves are smooth home -> target -> home bumps whose direction and size follow the
Table 1 displacement through a fixed linear map (rad per metre), so actions along the
same Cartesian axis differ only in amplitude, as the real ones do.
"""
import argparse
import json
from pathlib import Path

import numpy as np

from icub_sim.features import feature_table
from icub_sim.lexicon import lexicon_digest, parse_lexicon

URDF_LOWER = [-1.667, 0.0, -0.646, 0.262, -1.047, -1.396, -0.349]
URDF_UPPER = [0.175, 2.806, 1.396, 1.85, 1.047, 0.436, 0.436]
JOINT_NAMES = ["r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow",
               "r_wrist_prosup", "r_wrist_pitch", "r_wrist_yaw"]
HOME_RAD = np.array([-0.6, 0.5, 0.2, 1.0, 0.0, -0.4, 0.0])
STEPS = 12


def action_trajectory(lexicon, action, rad_per_metre):
    k = np.arange(STEPS + 1) / STEPS
    cycles = 3 if action["iterative"] else 1
    bump = 0.5 * (1.0 - np.cos(2.0 * np.pi * cycles * k))          # 0 -> 1 -> 0, per cycle
    displacement = np.array(action["target"]) - np.array(lexicon["home"])
    return HOME_RAD[None, :] + bump[:, None] * (rad_per_metre @ displacement)[None, :]


def make_dataset(lexicon):
    rng = np.random.default_rng(0)
    rad_per_metre = rng.normal(0.0, 4.0, size=(7, 3))
    lower, upper = np.array(URDF_LOWER), np.array(URDF_UPPER)
    features = {name: f.tolist() for name, f in feature_table(parse_lexicon(lexicon)).items()}
    sequences = []
    for stage in (1, 2, 3):
        for action in lexicon["actions"]:
            q = action_trajectory(lexicon, action, rad_per_metre)
            words = {1: (None, None), 2: (action["name"], action["tool"]),
                     3: (action["abstract"], action["tool"])}[stage]
            sequences.append({
                "stage": stage, "action_word": words[0], "object_word": words[1],
                "action": action["name"], "tool": action["tool"],
                "iterative": action["iterative"], "features": features[action["tool"]],
                "joints_rad": q.tolist(),
                "joints_norm": ((q - lower) / (upper - lower)).tolist(),
            })
    return {
        "format": "icub-grounding-dataset", "version": 1,
        "lexicon": lexicon, "lexicon_sha256": lexicon_digest(lexicon),
        "steps": STEPS, "joint_names": JOINT_NAMES,
        "normalisation": {"preset": "paper", "lower": URDF_LOWER, "upper": URDF_UPPER},
        "action_words": [a["name"] for a in lexicon["actions"]] + list(lexicon["abstract_words"]),
        "object_words": [t["name"] for t in lexicon["tools"]],
        "features": features, "sequences": sequences,
        "synthetic": True,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description="write a synthetic dataset_v1-format file")
    parser.add_argument("--lexicon", default="data/lexicon.json")
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    try:
        lexicon = json.loads(Path(args.lexicon).read_text())
    except (OSError, ValueError) as e:
        parser.exit(2, f"{parser.prog}: lexicon file {args.lexicon}: {e}\n")
    Path(args.out).write_text(json.dumps(make_dataset(lexicon)))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
