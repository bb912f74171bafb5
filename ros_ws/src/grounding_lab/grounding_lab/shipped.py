"""The shipped models (models/NAME.pt, .npz) and their provenance records (NAME.provenance.json):
the config, the data set's sha256, the build, the code commit, the run and seed they came
from, and the rule that chose the seed. A shipped model is the shipped seed (best.pt) of a
results run, so it comes from today's code and can be made again from its record:

    python -m grounding_lab.shipped ship results/runs/default_split default   # copy + record
    python -m grounding_lab.shipped check default     # retrain its seed from the record, compare

Retraining one seed alone gives that seed's weights in the 25-seed run: every network of a
batch trains on its own (fused.cpp), from its own seed's initial weights (seed.py).
"""
import argparse
import json
import shutil
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from icub_sim.lexicon import repo_root

from . import checkpoint, numpy_net, provenance
from .config import Config
from .train import SHIPPED_SEED_CRITERION, train_run

MODELS = Path("models")


def record_path(name):
    return repo_root() / MODELS / f"{name}.provenance.json"


def ship(run_dir, name):
    """Copy run_dir's best.pt (and its weights export) to models/NAME.* with its record."""
    run_dir = Path(run_dir)
    best = run_dir / "best.pt"
    blob = checkpoint.read(best)
    metrics = json.loads((run_dir / "metrics.json").read_text())
    target = repo_root() / MODELS / f"{name}.pt"
    shutil.copyfile(best, target)
    checkpoint.export_weights(target)
    record = {"model": name, "source_run": str(run_dir), "seed": blob["best_seed"],
              "seeds_in_run": metrics["seeds"], "selection_rule": SHIPPED_SEED_CRITERION,
              "config": blob["config"],
              "provenance": blob.get("provenance") or provenance.of(Config.from_dict(blob["config"]))}
    tmp = record_path(name).with_suffix(".tmp")
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    tmp.replace(record_path(name))
    return record


def retrain(record, out):
    """Train the record's seed alone with the record's config; its stage-III weights."""
    config = replace(Config.from_dict(record["config"]), seeds=1, first_seed=record["seed"])
    train_run(config, out, show_progress=False)
    _, w_in, w_out = checkpoint.seed_weights(checkpoint.read(Path(out) / "best.pt"), out)
    return w_in.numpy(), w_out.numpy()


def check(name):
    """The largest weight difference between models/NAME.pt and its retraining from the record."""
    record = json.loads(record_path(name).read_text())
    shipped = checkpoint.read(repo_root() / MODELS / f"{name}.pt")
    _, w_in, w_out = checkpoint.seed_weights(shipped, name)
    with tempfile.TemporaryDirectory() as tmp:
        r_in, r_out = retrain(record, tmp)
    return max(float(np.abs(w_in.numpy() - r_in).max()), float(np.abs(w_out.numpy() - r_out).max()))


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m grounding_lab.shipped", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("ship", help="copy a run's best.pt to models/NAME.* and write its record")
    s.add_argument("run")
    s.add_argument("name")
    c = sub.add_parser("check", help="retrain models/NAME's seed from its record and compare")
    c.add_argument("name")
    a = p.parse_args(argv)
    try:
        if a.command == "ship":
            r = ship(a.run, a.name)
            print(f"shipped seed {r['seed']} of {a.run} as models/{a.name}.pt ({provenance.label(r['provenance'])})")
        else:
            if not record_path(a.name).is_file():
                print(f"shipped: models/{a.name} has no provenance record ({record_path(a.name).name})",
                      file=sys.stderr)
                return 2
            print(json.dumps({"model": a.name, "largest_weight_difference": check(a.name)}))
    except (checkpoint.CheckpointError, numpy_net.CheckpointError, OSError) as err:
        print(f"shipped: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
