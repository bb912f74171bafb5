"""One recording of the project's lexicon per test session, shared by the dataset tests, and
scripts/make_dataset.sh's portable recording, made beside it on the other core."""
import json
import subprocess

import pytest

from icub_sim.dataset import build_dataset, dumps, record_lexicon
from icub_sim.lexicon import load_lexicon, repo_root

LEXICON_FILE = repo_root() / 'data' / 'lexicon.json'


class PortableRecording:
    """scripts/make_dataset.sh in its own process (the portable recording) into a temporary
    file, started when the first dataset test needs a recording: the two recordings take about
    a minute each and run at once."""

    def __init__(self, folder):
        self.output, self.figure = folder / 'dataset.json', folder / 'trajectories.png'
        self.process = subprocess.Popen(['bash', str(repo_root() / 'scripts' / 'make_dataset.sh'),
                                         '--output', str(self.output), '--figure', str(self.figure)],
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def result(self):
        stdout, stderr = self.process.communicate(timeout=600)
        assert self.process.returncode == 0, stderr
        return json.loads(stdout.strip().splitlines()[-1]), self.output, self.figure


@pytest.fixture(scope='session')
def portable_recording_started(tmp_path_factory):
    recording = PortableRecording(tmp_path_factory.mktemp('recording'))
    yield recording
    if recording.process.poll() is None:
        recording.process.kill()
        recording.process.communicate()


@pytest.fixture(scope='session')
def portable_recording(portable_recording_started):
    return portable_recording_started.result()


@pytest.fixture(scope='session')
def lexicon():
    return load_lexicon(LEXICON_FILE)


@pytest.fixture(scope='session')
def recorded(lexicon, portable_recording_started):
    return record_lexicon(lexicon)


@pytest.fixture(scope='session')
def dataset(recorded):
    return build_dataset(recorded)


@pytest.fixture(scope='session')
def dataset_text(dataset):
    return dumps(dataset)
