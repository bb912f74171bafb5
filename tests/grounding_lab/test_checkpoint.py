"""Bad checkpoint and dataset inputs fail with a message that says which and why."""
import copy
import json
import subprocess
import sys

import pytest

from grounding_lab import checkpoint, data


def test_missing_checkpoint(tmp_path):
    with pytest.raises(checkpoint.CheckpointError, match=r"nope\.pt does not exist"):
        checkpoint.load(tmp_path / "nope.pt")


def test_corrupt_checkpoint(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"this is not a torch file" * 10)
    with pytest.raises(checkpoint.CheckpointError, match=r"bad\.pt is corrupt"):
        checkpoint.load(bad)


def test_checkpoint_from_another_lexicon(tiny_run, data_path):
    out, _ = tiny_run
    lexicon = copy.deepcopy(data.load_dataset(data_path)["lexicon"])
    checkpoint.load(out / "best.pt", lexicon=lexicon)          # its own lexicon is accepted
    lexicon["tools"][0]["colour"] = "blue"
    with pytest.raises(checkpoint.CheckpointError, match="another lexicon"):
        checkpoint.load(out / "best.pt", lexicon=lexicon)


def test_unknown_seed_and_stage(tiny_run):
    out, metrics = tiny_run
    with pytest.raises(checkpoint.CheckpointError, match="not 99"):
        checkpoint.load(out / "checkpoint.pt", seed=99)
    with pytest.raises(checkpoint.CheckpointError, match="stages 1..3, not 4"):
        checkpoint.load(out / "checkpoint.pt", stage=4)
    net, config, lexicon, norm = checkpoint.load(out / "checkpoint.pt", seed="best")
    assert config.seeds == 3 and net.hidden_size == 13


def test_other_torch_file_is_not_a_checkpoint(tmp_path):
    import torch
    p = tmp_path / "weights.pt"
    torch.save({"w": torch.zeros(3)}, p)
    with pytest.raises(checkpoint.CheckpointError, match="not a grounding-net-checkpoint"):
        checkpoint.read(p)


def test_bad_dataset_files(tmp_path):
    with pytest.raises(data.DatasetError, match="does not exist"):
        data.load_dataset(tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    with pytest.raises(data.DatasetError, match="not valid JSON"):
        data.load_dataset(broken)
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(data.DatasetError, match="format"):
        data.load_dataset(other)


def test_evaluate_cli_names_the_missing_checkpoint(tmp_path):
    r = subprocess.run([sys.executable, "-m", "grounding_lab.evaluate", str(tmp_path / "norun")],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "checkpoint.pt does not exist" in r.stderr
