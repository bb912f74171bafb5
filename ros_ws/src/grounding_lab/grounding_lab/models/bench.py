"""Training speed of every model family beside jordan's fused engine: one JSON line.

    python -m grounding_lab.models.bench [--seeds 25] [--epochs 200] [--data PATH] [--append FILE]

Each family trains stage III of the full command set (stage II + III sequences) for --epochs
epochs with no early stopping (thresholds below zero), every seed in one batch, one thread; the
figure is seed-epochs per second. Wall-clock rates on a shared machine measure its load too: only
rates from the same line compare.
"""
import argparse
import json
import os
import platform
import time
from dataclasses import replace

import numpy as np
import torch

from .. import models
from ..config import get_preset
from ..data import Layout, load_dataset, normalisation_limits
from ..stage_one import stage_patterns
from ..trainer import seed_list


def measure(name, dataset, config, epochs):
    fam = models.get(name)
    mc = models.model_config(name, config=config)
    lower, upper = normalisation_limits(dataset, config)
    layout = Layout.of(dataset)
    params = fam.init(config, mc, layout, seed_list(config), getattr(torch, config.dtype), dataset=dataset,
                      lower=lower, upper=upper)
    prepare = models.trait(name, "BEFORE_STAGE3")
    if prepare is not None:
        params = prepare(params, stage_patterns(dataset, config, 2, lower, upper)[0], mc)
    pats, cfg = stage_patterns(dataset, config, 3, lower, upper)
    cfg = replace(cfg, mse_threshold=-1.0, motor_mse_threshold=-1.0)
    t0 = time.perf_counter()
    fam.train_stage3(params, [pats], np.zeros(config.seeds, int), cfg, mc, epochs)
    seconds = time.perf_counter() - t0
    return {"seed_epochs_per_s": round(config.seeds * epochs / seconds, 1), "seconds": round(seconds, 2),
            "trains": models.trait(name, "STAGE3_TRAINS"), "engine": fam.ENGINE}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=25)
    p.add_argument("--epochs", type=int, default=200)
    p.add_argument("--data", default="data/dataset_many_to_many.json")
    p.add_argument("--append", help="also append the line to this JSONL file")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)
    dataset = load_dataset(a.data)
    config = get_preset("default", data_path=a.data, seeds=a.seeds, num_threads=1)
    line = {"benchmark": "models_train", "time": time.strftime("%Y-%m-%dT%H:%M:%S"), "data": a.data,
            "seeds": a.seeds, "epochs": a.epochs, "dtype": config.dtype, "threads": 1,
            "fused_build": os.environ.get("GROUNDING_LAB_BUILD", "portable"),
            "load_1min": round(os.getloadavg()[0], 2), "cpu": platform.processor() or platform.machine(),
            "models": {name: measure(name, dataset, config, a.epochs) for name in models.FAMILIES}}
    text = json.dumps(line)
    print(text)
    if a.append:
        with open(a.append, "a") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
