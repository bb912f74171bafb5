"""Provenance: every run records its data set's sha256 and whether it is canonical, its build and
its commit; a shipped model can be retrained from its record."""
import json
import subprocess
import sys

import pytest

from grounding_lab import fused, provenance
from grounding_lab.config import get_preset
from icub_sim.canonical import canonical_digests, sha256_of
from icub_sim.lexicon import repo_root

DATA = repo_root() / 'data' / 'dataset_v1.json'


def test_a_run_on_the_canonical_data_says_so_with_its_hash_and_build():
    rec = provenance.of(get_preset('default', data_path=str(DATA)))
    assert rec['data_sha256'] == sha256_of(DATA) == canonical_digests()['dataset_v1.json']
    assert rec['canonical_data'] is True
    assert rec['build'] == fused.build_name() and rec['engine'] in ('fused', 'torch')
    assert provenance.label(rec).endswith(f"data {rec['data_sha256'][:12]}")


def test_a_copy_that_differs_by_one_byte_is_not_canonical(tmp_path):
    copy = tmp_path / 'dataset_v1.json'
    copy.write_bytes(DATA.read_bytes().replace(b'"steps": 12', b'"steps":  12', 1))
    rec = provenance.of(get_preset('default', data_path=str(copy)))
    assert rec['canonical_data'] is False and rec['data_sha256'] != sha256_of(DATA)
    assert '(not the canonical data set)' in provenance.label(rec)
    r = subprocess.run([sys.executable, '-m', 'grounding_lab.provenance', 'check', str(copy)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count('\n') == 1 and 'is not a canonical data set' in r.stderr
    assert subprocess.run([sys.executable, '-m', 'grounding_lab.provenance', 'check', str(DATA)]).returncode == 0


def test_the_native_build_is_named_in_the_record(monkeypatch):
    monkeypatch.setenv(fused.BUILD_VARIABLE, 'native')
    rec = provenance.of(get_preset('default', data_path=str(DATA)))
    if rec['engine'] == 'fused':
        assert rec['build'] == 'native' and rec['march'] == 'native'


def test_a_checkpoint_carries_its_provenance(tmp_path):
    from dataclasses import replace

    from grounding_lab import checkpoint
    from grounding_lab.train import train_run
    config = replace(get_preset('default', data_path=str(DATA)), seeds=1, max_epochs=3)
    train_run(config, tmp_path, show_progress=False)
    blob = checkpoint.read(tmp_path / 'checkpoint.pt')
    assert blob['provenance']['data_sha256'] == sha256_of(DATA)
    assert blob['provenance']['canonical_data'] is True


SHIPPED = repo_root() / 'models' / 'default.provenance.json'


@pytest.mark.skipif(not SHIPPED.is_file(), reason='models/default has no provenance record')
def test_the_shipped_model_is_retrained_from_its_record_to_the_same_weights():
    from grounding_lab import shipped
    record = json.loads(SHIPPED.read_text())
    assert record['provenance']['canonical_data'] is True
    assert record['config']['stage_one'] == 'split' and record['config']['preset'] == 'default'
    assert shipped.check('default') <= 1e-6
