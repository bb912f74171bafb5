"""Fixed-size training benchmark: 25 seeds x 3 stages x 2,000 epochs, no early stopping.

Prints one JSON line. worst_case_full_run_s scales the measured time to 10,000 epochs per stage.
"""
import argparse
import json
import time
from dataclasses import replace

from .config import get_preset
from .data import load_dataset, normalisation_limits
from .trainer import train_all_stages


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--data", default="data/dataset_v1.json")
    p.add_argument("--preset", default="default")
    p.add_argument("--epochs", type=int, default=2000)
    p.add_argument("--seeds", type=int, default=25)
    p.add_argument("--threads", type=int, default=None)
    a = p.parse_args(argv)
    config = get_preset(a.preset, data_path=a.data, seeds=a.seeds, num_threads=a.threads)
    config = replace(config, mse_threshold=-1.0, motor_mse_threshold=None)   # never stop early
    dataset = load_dataset(config.data_path)
    lower, upper = normalisation_limits(dataset, config)
    t0 = time.perf_counter()
    results = train_all_stages(dataset, config, lower, upper, max_epochs=a.epochs)
    seconds = time.perf_counter() - t0
    seed_epochs = sum(int(r.epochs.sum()) for r in results)
    print(json.dumps({"preset": a.preset, "seeds": a.seeds, "stages": 3, "epochs_per_stage": a.epochs,
                      "seed_epochs": seed_epochs, "seconds": round(seconds, 3),
                      "seed_epochs_per_s": round(seed_epochs / seconds, 1),
                      "worst_case_full_run_s": round(seconds * 10_000 / a.epochs, 1),
                      "threads": config.num_threads, "dtype": config.dtype}))


if __name__ == "__main__":
    main()
