"""A run's file holds every seed's weights after every stage plus what is needed to use them:
the config, the lexicon (and its hash) and the normalisation limits (Eq. 4/5).

Beside each checkpoint lies its export for the live node (numpy_net.py, no torch): every
seed's stage-III weights as .npz (and which is best), written by `save` and by

    python -m grounding_lab.checkpoint export CHECKPOINT [--stage K] [--out FILE]
"""
import argparse
from pathlib import Path

import numpy as np
import torch

from icub_sim.lexicon import lexicon_digest

from . import numpy_net, provenance
from .config import Config
from .model import JordanNet
from .numpy_net import CheckpointError  # noqa: F401  (one error class for both file kinds)

FORMAT = "grounding-net-checkpoint"
VERSION = 1


def save(path, config, dataset, lower, upper, stages, seeds, best_seed=None, extra=None, model="jordan",
         model_config=None):
    """stages: list of dicts with w_in (S,57,H), w_out (S,H+1,49) and per-seed stats (jordan), or
    with params {name: (S, ...) tensor} (any model of grounding_lab.models; jordan's hold both).
    model, model_config: the model family and its configuration (models.model_config); a
    checkpoint without them (written before model families existed) is a jordan of config.hidden.
    Also writes the best seed's exported weights beside it (numpy_net.weights_path)."""
    blob = {
        "format": FORMAT, "version": VERSION, "config": config.to_dict(),
        "lexicon": dataset["lexicon"], "lexicon_sha256": lexicon_digest(dataset["lexicon"]),
        "action_words": dataset["action_words"], "object_words": dataset["object_words"],
        "features": dataset["features"],
        "normalisation": {"lower": list(map(float, lower)), "upper": list(map(float, upper)),
                          "kind": config.normalisation},
        "seeds": list(seeds), "best_seed": best_seed, "stages": stages, "extra": extra or {},
        "model": model, "model_config": dict(model_config or {"hidden": config.hidden}),
        "provenance": provenance.of(config),      # data set sha256, build, code commit
    }
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    torch.save(blob, path)
    export_weights(path, blob=blob)


def read(path, lexicon=None):
    """The raw checkpoint dict, checked. lexicon: if given, must be the one it was made from."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:   # torch raises many kinds (pickle, zip, EOF, runtime) for a bad file
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""  # torch's own advice runs on for lines
        raise CheckpointError(f"checkpoint {path} is corrupt or not a torch file: {type(e).__name__}: {first}") from e
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path} is not a {FORMAT} file")
    if blob.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {path} has version {blob.get('version')}, this code reads {VERSION}")
    if lexicon is not None and blob["lexicon_sha256"] != lexicon_digest(lexicon):
        raise CheckpointError(f"checkpoint {path} was trained on another lexicon "
                              f"(sha256 {blob['lexicon_sha256'][:12]}... != {lexicon_digest(lexicon)[:12]}...); "
                              "retrain it on this lexicon's dataset")
    return blob


def model_of(blob):
    """(model name, model configuration) of a checkpoint; older checkpoints are jordan nets."""
    return blob.get("model", "jordan"), blob.get("model_config") or {"hidden": blob["config"]["hidden"]}


def stage_params(blob, stage):
    """{name: (S, ...) tensor} of every seed after `stage` (1-based), for any model."""
    st = blob["stages"][stage - 1]
    return st["params"] if "params" in st else {"w_in": st["w_in"], "w_out": st["w_out"]}


def seed_weights(blob, path, seed="best", stage=3):
    """(seed number, w_in (57, H), w_out (H+1, 49)) of one seed after `stage`."""
    seeds = blob["seeds"]
    if seed == "best":
        seed = blob["best_seed"] if blob["best_seed"] is not None else seeds[0]
    if seed not in seeds:
        raise CheckpointError(f"checkpoint {path} holds seeds {seeds[0]}..{seeds[-1]}, not {seed}")
    if not 1 <= stage <= len(blob["stages"]):
        raise CheckpointError(f"checkpoint {path} holds stages 1..{len(blob['stages'])}, not {stage}")
    k = seeds.index(seed)
    st = blob["stages"][stage - 1]
    if "w_in" not in st:
        raise CheckpointError(f"checkpoint {path} holds a {model_of(blob)[0]} model, not a Jordan net; read it with "
                              "grounding_lab.models (checkpoint.stage_params)")
    return seed, st["w_in"][k], st["w_out"][k]


def load(path, seed="best", stage=3, lexicon=None):
    """One seed's network after `stage` -> (net, config, lexicon, normalisation dict).
    seed: "best" (highest closed-loop accuracy, chosen by grounding_evaluate/train) or a seed number."""
    blob = read(path, lexicon)
    _, w_in, w_out = seed_weights(blob, path, seed, stage)
    norm = dict(blob["normalisation"], lower=np.array(blob["normalisation"]["lower"]),
                upper=np.array(blob["normalisation"]["upper"]))
    return JordanNet(w_in, w_out), Config.from_dict(blob["config"]), blob["lexicon"], norm


def export_weights(path, stage=3, out=None, blob=None):
    """Write every seed's weights after `stage` for the live node (default: beside the
    checkpoint, .npz); the live node picks the best seed or the one it is told."""
    blob = read(path) if blob is None else blob
    if not 1 <= stage <= len(blob["stages"]):
        raise CheckpointError(f"checkpoint {path} holds stages 1..{len(blob['stages'])}, not {stage}")
    st, n = blob["stages"][stage - 1], blob["normalisation"]
    best = blob["best_seed"] if blob["best_seed"] is not None else blob["seeds"][0]
    out = numpy_net.weights_path(path) if out is None else Path(out)
    from . import models
    name, mc = model_of(blob)
    if not models.trait(name, "PAPER_FORMAT"):
        numpy_net.save_model(out, name, mc, {k: v.double().numpy() for k, v in stage_params(blob, stage).items()},
                             blob["seeds"], best, stage, np.array(n["lower"], float), np.array(n["upper"], float),
                             blob["action_words"], blob["object_words"], blob["lexicon_sha256"],
                             n_feature=len(next(iter(blob["features"].values()))))
        return out
    numpy_net.save(out, st["w_in"].double().numpy(), st["w_out"].double().numpy(), blob["seeds"], best, stage,
                   np.array(n["lower"], float), np.array(n["upper"], float), blob["action_words"],
                   blob["object_words"], blob["lexicon_sha256"])
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description="export a checkpoint's weights for the live node (numpy .npz)")
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("export", help="write CHECKPOINT's .npz beside it (or to --out)")
    e.add_argument("checkpoint")
    e.add_argument("--stage", type=int, default=3)
    e.add_argument("--out", default=None)
    a = p.parse_args(argv)
    try:
        print(export_weights(a.checkpoint, a.stage, a.out))
    except CheckpointError as err:
        p.exit(2, f"export: {err}\n")


if __name__ == "__main__":
    main()
