import json
from dataclasses import replace
from pathlib import Path

import pytest

from grounding_lab.config import get_preset
from grounding_lab.synthetic import make_dataset

ROOT = Path(__file__).resolve().parents[2]
REAL_DATA = ROOT / "data" / "dataset_v1.json"


@pytest.fixture(scope="session")
def data_path(tmp_path_factory):
    """The simulator-made dataset when present, else a synthetic file with the same schema."""
    if REAL_DATA.is_file():
        return REAL_DATA
    path = tmp_path_factory.mktemp("data") / "synthetic_v1.json"
    path.write_text(json.dumps(make_dataset(json.loads((ROOT / "data" / "lexicon.json").read_text()))))
    return path


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory, data_path):
    """A 3-seed default-preset run, 2,500 epochs per stage: enough for USE KNIFE to chop."""
    from grounding_lab.train import train_run
    out = tmp_path_factory.mktemp("runs") / "tiny"
    config = replace(get_preset("default", data_path=str(data_path)), seeds=3, max_epochs=2500, num_threads=1)
    metrics = train_run(config, out, show_progress=False)
    return out, metrics
