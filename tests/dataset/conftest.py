"""One recording of the project's lexicon per test session, shared by the dataset tests."""
import pytest

from icub_sim.dataset import build_dataset, dumps, record_lexicon
from icub_sim.lexicon import load_lexicon, repo_root

LEXICON_FILE = repo_root() / 'data' / 'lexicon.json'


@pytest.fixture(scope='session')
def lexicon():
    return load_lexicon(LEXICON_FILE)


@pytest.fixture(scope='session')
def recorded(lexicon):
    return record_lexicon(lexicon)


@pytest.fixture(scope='session')
def dataset(recorded):
    return build_dataset(recorded)


@pytest.fixture(scope='session')
def dataset_text(dataset):
    return dumps(dataset)
