"""A run's file holds every seed's weights after every stage plus what is needed to use them:
the config, the lexicon (and its hash) and the normalisation limits (Eq. 4/5)."""
from pathlib import Path

import numpy as np
import torch

from .config import Config
from .model import JordanNet
from .synthetic import lexicon_sha256

FORMAT = "grounding-net-checkpoint"
VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint is missing, unreadable, of another kind, or made for another lexicon."""


def save(path, config, dataset, lower, upper, stages, seeds, best_seed=None, extra=None):
    """stages: list of dicts with w_in (S,57,H), w_out (S,H+1,49) and per-seed stats."""
    blob = {
        "format": FORMAT, "version": VERSION, "config": config.to_dict(),
        "lexicon": dataset["lexicon"], "lexicon_sha256": lexicon_sha256(dataset["lexicon"]),
        "action_words": dataset["action_words"], "object_words": dataset["object_words"],
        "features": dataset["features"],
        "normalisation": {"lower": list(map(float, lower)), "upper": list(map(float, upper)),
                          "kind": config.normalisation},
        "seeds": list(seeds), "best_seed": best_seed, "stages": stages, "extra": extra or {},
    }
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    torch.save(blob, path)


def read(path, lexicon=None):
    """The raw checkpoint dict, checked. lexicon: if given, must be the one it was made from."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:   # torch raises many kinds (pickle, zip, EOF, runtime) for a bad file
        raise CheckpointError(f"checkpoint {path} is corrupt or not a torch file: {type(e).__name__}: {e}") from e
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path} is not a {FORMAT} file")
    if blob.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {path} has version {blob.get('version')}, this code reads {VERSION}")
    if lexicon is not None and blob["lexicon_sha256"] != lexicon_sha256(lexicon):
        raise CheckpointError(f"checkpoint {path} was trained on another lexicon "
                              f"(sha256 {blob['lexicon_sha256'][:12]}... != {lexicon_sha256(lexicon)[:12]}...); "
                              "retrain it on this lexicon's dataset")
    return blob


def load(path, seed="best", stage=3, lexicon=None):
    """One seed's network after `stage` -> (net, config, lexicon, normalisation dict).
    seed: "best" (highest closed-loop accuracy, chosen by grounding_evaluate/train) or a seed number."""
    blob = read(path, lexicon)
    seeds = blob["seeds"]
    if seed == "best":
        seed = blob["best_seed"] if blob["best_seed"] is not None else seeds[0]
    if seed not in seeds:
        raise CheckpointError(f"checkpoint {path} holds seeds {seeds[0]}..{seeds[-1]}, not {seed}")
    if not 1 <= stage <= len(blob["stages"]):
        raise CheckpointError(f"checkpoint {path} holds stages 1..{len(blob['stages'])}, not {stage}")
    k = seeds.index(seed)
    st = blob["stages"][stage - 1]
    net = JordanNet(st["w_in"][k], st["w_out"][k])
    norm = dict(blob["normalisation"], lower=np.array(blob["normalisation"]["lower"]),
                upper=np.array(blob["normalisation"]["upper"]))
    return net, Config.from_dict(blob["config"]), blob["lexicon"], norm
