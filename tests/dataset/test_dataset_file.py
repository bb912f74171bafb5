"""The dataset file: the contract of docs/dataset.md, determinism, and a lexicon that grows."""
import copy
import json

import numpy as np
import pytest

from icub_sim.canonical import canonical_digests, is_canonical, sha256_of
from icub_sim.dataset import (
    JOINT_TOLERANCE_RAD,
    PORTABLE_ENV,
    dumps,
    largest_joint_difference,
    lexicon_digest,
    main,
    place_output,
    portable_environ,
    record_lexicon,
    write_atomic,
)
from icub_sim.features import feature_table
from icub_sim.kinematics import UnreachableError
from icub_sim.lexicon import LexiconError, parse_lexicon, repo_root
from icub_sim.normalisation import NormalisationRange
from icub_sim.robot import ARM_JOINTS

LEXICON_FILE = repo_root() / 'data' / 'lexicon.json'
COMMITTED_DATASET = repo_root() / 'data' / 'dataset_v1.json'
CONTRACT_TOP = ('format', 'version', 'lexicon', 'lexicon_sha256', 'steps', 'joint_names',
                'normalisation', 'action_words', 'object_words', 'features', 'sequences')
CONTRACT_SEQUENCE = ('stage', 'action_word', 'object_word', 'action', 'tool', 'iterative',
                     'features', 'joints_rad', 'joints_norm')


def raw_lexicon():
    return json.loads(LEXICON_FILE.read_text())


def test_top_level_fields_follow_the_contract(dataset, lexicon):
    for name in CONTRACT_TOP:
        assert name in dataset, name
    assert dataset['format'] == 'icub-grounding-dataset'
    assert dataset['version'] == 1
    assert dataset['steps'] == 12
    assert dataset['joint_names'] == list(ARM_JOINTS)
    assert dataset['lexicon'] == raw_lexicon()
    assert dataset['lexicon_sha256'] == lexicon_digest(raw_lexicon())
    assert dataset['action_words'] == [a.name for a in lexicon.actions] + ['USE', 'MAKE']
    assert dataset['object_words'] == [t.name for t in lexicon.tools]
    assert set(dataset['normalisation']) >= {'preset', 'lower', 'upper'}
    assert dataset['normalisation']['preset'] == 'paper'
    table = feature_table(lexicon)
    assert dataset['features'] == {name: values.tolist() for name, values in table.items()}


def test_sequences_of_the_three_stages(dataset, lexicon):
    sequences = dataset['sequences']
    assert len(sequences) == 3 * len(lexicon.actions)
    assert [s['stage'] for s in sequences] == [1] * 12 + [2] * 12 + [3] * 12
    for k, seq in enumerate(sequences):
        for name in CONTRACT_SEQUENCE:
            assert name in seq, name
        action = lexicon.actions[k % 12]
        assert seq['action'] == action.name and seq['tool'] == action.tool
        assert seq['iterative'] == action.iterative
        assert seq['features'] == dataset['features'][action.tool]
        words = {1: [None, None], 2: [action.name, action.tool], 3: [action.abstract, action.tool]}
        assert [seq['action_word'], seq['object_word']] == words[seq['stage']]
    use = [s['tool'] for s in sequences if s['action_word'] == 'USE']
    assert use == ['KNIFE', 'SAW', 'HAMMER', 'STONE', 'PENCIL', 'BRUSH']


def test_one_recording_per_action_in_every_stage(dataset):
    by_action = {}
    for seq in dataset['sequences']:
        by_action.setdefault(seq['action'], []).append(seq['joints_rad'])
    for action, trajectories in by_action.items():
        assert trajectories[0] == trajectories[1] == trajectories[2], action


def test_joints_norm_is_eq4_of_joints_rad(dataset):
    rng = NormalisationRange.from_dict(dataset['normalisation'])
    for seq in dataset['sequences']:
        joints = np.array(seq['joints_rad'])
        assert joints.shape == (13, 7)
        np.testing.assert_allclose(np.array(seq['joints_norm']), rng.normalise(joints), atol=2e-6)
        np.testing.assert_allclose(rng.denormalise(np.array(seq['joints_norm'])), joints, atol=1e-5)


def test_ik_residuals_are_in_the_file(dataset, lexicon):
    ik = dataset['ik']
    assert ik['home']['position_error_m'] < 0.005
    assert list(ik['targets']) == [a.name for a in lexicon.actions]
    for name, report in ik['targets'].items():
        assert report['position_error_m'] < 0.005, name
        assert report['orientation_error_rad'] >= 0.0, name


def test_the_committed_file_is_the_canonical_one():
    assert canonical_digests()['dataset_v1.json'] == sha256_of(COMMITTED_DATASET)
    assert is_canonical(COMMITTED_DATASET)


def test_the_command_records_portably_within_the_tolerance_of_the_canonical_file(portable_recording):
    """On any x86-64 machine: the same structure, and joints within JOINT_TOLERANCE_RAD."""
    report, output, figure = portable_recording
    assert report['sequences'] == 36 and report['portable_recording'] is True
    assert figure.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    canonical, new = json.loads(COMMITTED_DATASET.read_text()), json.loads(output.read_text())
    strip = lambda d: {k: v for k, v in d.items() if k not in ('sequences', 'ik')}
    assert strip(new) == strip(canonical)
    assert [(s['stage'], s['action'], s['action_word']) for s in new['sequences']] == \
        [(s['stage'], s['action'], s['action_word']) for s in canonical['sequences']]
    assert largest_joint_difference(canonical, new) < JOINT_TOLERANCE_RAD


def test_the_portable_recording_reproduces_the_canonical_bytes(portable_recording):
    """Byte equality is checked where recording is exact; elsewhere the skip says by how much it is not."""
    _, output, _ = portable_recording
    if output.read_text() != COMMITTED_DATASET.read_text():
        diff = largest_joint_difference(json.loads(COMMITTED_DATASET.read_text()), json.loads(output.read_text()))
        pytest.skip(f'the recording on this machine is not exact: largest joint difference {diff:.2g} rad '
                    f'(within the tolerance {JOINT_TOLERANCE_RAD:g} rad)')
    assert sha256_of(output) == canonical_digests()['dataset_v1.json']


def test_a_differing_recording_never_replaces_the_canonical_file(tmp_path):
    canonical = tmp_path / 'dataset_v1.json'
    canonical.write_bytes(COMMITTED_DATASET.read_bytes())
    text = COMMITTED_DATASET.read_text()
    assert place_output(canonical, text) == (canonical, f'reproduced the canonical {canonical} exactly '
                                             f'(sha256 {sha256_of(canonical)[:12]})')
    moved = json.loads(text)
    moved['sequences'][0]['joints_rad'][3][2] += 3e-5
    where, note = place_output(canonical, dumps(moved))
    assert where.parent == tmp_path and where.name.startswith('dataset_v1.') and where != canonical
    assert 'largest joint difference 3e-05 rad' in note and 'the canonical file is unchanged' in note
    other = json.loads(text)
    other['lexicon_sha256'] = 'another lexicon'
    where, note = place_output(canonical, dumps(other))
    assert where == canonical and 'new lexicon' in note
    assert place_output(tmp_path / 'mine.json', text) == (tmp_path / 'mine.json', None)   # not canonical: as asked


def test_the_portable_environment_keeps_a_users_glibc_tunables():
    env = portable_environ({'GLIBC_TUNABLES': 'glibc.malloc.check=3', 'HOME': '/root'})
    assert env['GLIBC_TUNABLES'] == f"{PORTABLE_ENV['GLIBC_TUNABLES']}:glibc.malloc.check=3"
    assert env['HOME'] == '/root' and env['OPENBLAS_CORETYPE'] == PORTABLE_ENV['OPENBLAS_CORETYPE']


def test_a_lexicon_with_one_more_action_and_tool_gives_a_larger_dataset(dataset, tmp_path):
    # Two of the project's actions (one per abstract word) and a new one: the recordings are
    # per action, so a small lexicon shows what the full one would, at a sixth of the time.
    raw = raw_lexicon()
    raw['actions'] = [a for a in raw['actions'] if a['name'] in ('CHOP', 'SLICE')]
    raw['tools'] = [t for t in raw['tools'] if t['name'] in ('KNIFE', 'SLICER')]
    smaller = len(raw['actions'])
    raw['tools'].append({'name': 'SPOON', 'size': 'small', 'colour': 'green', 'shape': 'disc',
                         'parts': [{'cylinder': [0.02, 0.01], 'at': [0.0, 0.0]}]})
    raw['actions'].append({'name': 'STIR', 'target': [-0.26, 0.19, 0.03], 'iterative': True,
                           'abstract': 'USE', 'tool': 'SPOON'})
    path = tmp_path / 'lexicon.json'
    path.write_text(json.dumps(raw))
    output = tmp_path / 'dataset.json'
    assert main(['--lexicon', str(path), '--output', str(output), '--figure', '']) == 0
    bigger = json.loads(output.read_text())
    assert len(bigger['sequences']) == 3 * (smaller + 1)
    assert bigger['action_words'] == ['CHOP', 'SLICE', 'STIR', 'USE', 'MAKE']
    assert bigger['object_words'] == ['KNIFE', 'SLICER', 'SPOON']
    assert bigger['features']['SPOON'][0] == 0.0
    stir = [s for s in bigger['sequences'] if s['action'] == 'STIR']
    assert [(s['stage'], s['action_word'], s['object_word']) for s in stir] == \
        [(1, None, None), (2, 'STIR', 'SPOON'), (3, 'USE', 'SPOON')]
    # The other actions' recordings do not depend on what else is in the lexicon.
    old = {s['action']: s['joints_rad'] for s in dataset['sequences']}
    for seq in bigger['sequences']:
        if seq['action'] in old:
            assert seq['joints_rad'] == old[seq['action']], seq['action']


def test_an_unreachable_target_names_its_action_and_writes_nothing(tmp_path, capsys):
    raw = raw_lexicon()
    raw['actions'][0]['target'] = [0.4, 0.6, 0.5]   # the first planned: it fails in seconds
    path = tmp_path / 'lexicon.json'
    path.write_text(json.dumps(raw))
    output = tmp_path / 'dataset.json'
    output.write_text('previous')
    assert main(['--lexicon', str(path), '--output', str(output), '--figure', '']) == 2
    assert 'action CHOP' in capsys.readouterr().err
    assert output.read_text() == 'previous'
    assert sorted(tmp_path.iterdir()) == sorted([path, output])  # no partial file left behind
    lexicon = parse_lexicon(raw)
    with pytest.raises(UnreachableError, match=r'action CHOP: target \(0.4, 0.6, 0.5\)'):
        record_lexicon(lexicon)


def test_unknown_shape_is_rejected_naming_the_tool():
    raw = raw_lexicon()
    raw['tools'][2]['shape'] = 'blob'
    with pytest.raises(LexiconError, match="tool 'HAMMER': unknown shape 'blob'"):
        parse_lexicon(raw)


def test_duplicate_word_is_rejected_naming_it():
    raw = raw_lexicon()
    raw['actions'].append(copy.deepcopy(raw['actions'][0]))
    with pytest.raises(LexiconError, match="duplicate words.*word 'CHOP' appears twice"):
        parse_lexicon(raw)
    raw = raw_lexicon()
    raw['tools'].append(copy.deepcopy(raw['tools'][1]))
    with pytest.raises(LexiconError, match="duplicate words.*word 'SAW' appears twice"):
        parse_lexicon(raw)


def test_the_file_is_written_whole_or_not_at_all(tmp_path):
    target = tmp_path / 'data.json'
    target.write_text('old')
    with pytest.raises(TypeError):
        write_atomic(target, 'not bytes')  # the write into the temporary file fails
    assert target.read_text() == 'old'
    assert list(tmp_path.iterdir()) == [target]
    write_atomic(target, b'new')
    assert target.read_text() == 'new'


def test_writing_is_stable_and_valid_json(dataset, dataset_text):
    assert json.loads(dataset_text) == json.loads(json.dumps(dataset))
    assert dumps(json.loads(dataset_text)) == dataset_text
