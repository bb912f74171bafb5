"""Training on the dataset (the real one when present) and what a trained net does."""
import json
from dataclasses import replace

import numpy as np
import torch

from grounding_lab import checkpoint, data, dtw, scoring, trainer
from grounding_lab.config import get_preset
from grounding_lab.seed import init_weights


def test_short_training_reduces_loss_by_a_large_factor(data_path):
    config = replace(get_preset("default", data_path=str(data_path)), num_threads=1)
    ds = data.load_dataset(config.data_path)
    lo, hi = data.normalisation_limits(ds, config)
    pats = data.build_patterns(ds, data.stage_sequences(ds, (2,)), config, lo, hi)
    w_in, w_out = init_weights(range(4), config.hidden, config.init_range, torch.float32)
    r = trainer.train_stage(w_in, w_out, pats, config, max_epochs=400)
    assert (r.mse_end < r.mse_start / 20).all(), (r.mse_start, r.mse_end)


def test_use_knife_chops(tiny_run, data_path):
    """The best seed, fed back its own motor output, answers "USE KNIFE" with a trajectory
    nearer (DTW) to CHOP than to any other action's."""
    out, _ = tiny_run
    net, config, lexicon, norm = checkpoint.load(out / "best.pt")
    ds = data.load_dataset(data_path)
    names, targets = scoring.reference_targets(ds)
    use_knife = next(s for s in ds["sequences"] if s["stage"] == 3 and s["object_word"] == "KNIFE")
    aw = data.one_hot(ds["action_words"], "USE")
    ow = data.one_hot(ds["object_words"], "KNIFE")
    joints0 = data.normalise(use_knife["joints_rad"][0], norm["lower"], norm["upper"])
    outs, hidden = net.rollout(aw, ow, ds["features"]["KNIFE"], joints0)
    produced = np.vstack([use_knife["joints_rad"][0],
                          data.denormalise(outs[:, data.OUT_JOINTS].numpy(), norm["lower"], norm["upper"])])
    d = [dtw.distance(produced, t) for t in targets]
    assert names[int(np.argmin(d))] == "CHOP", dict(zip(names, np.round(d, 3)))
    assert hidden.shape == (12, 13)


def test_metrics_and_checkpoint_contents(tiny_run):
    out, metrics = tiny_run
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk["best_seed"] in on_disk["seeds"] and len(on_disk["seeds"]) == 3
    assert set(on_disk["stages"]) == {"1", "2", "3"}
    blob = checkpoint.read(out / "checkpoint.pt")
    assert blob["stages"][2]["w_in"].shape == (3, 57, 13) and blob["stages"][2]["w_out"].shape == (3, 14, 49)
    assert blob["config"]["preset"] == "default" and len(blob["normalisation"]["lower"]) == 7
    # Stage II starts from stage I's weights: the stage II net still knows the stage I features.
    assert not torch.equal(blob["stages"][0]["w_in"], blob["stages"][1]["w_in"])
