"""The training data set: every sequence of the three stages, recorded from the simulated iCub.

    python -m icub_sim.dataset [--lexicon FILE] [--output data/dataset_v1.json]
                               [--figure data/trajectories.png]

Each lexicon action is recorded once from the arm's encoders (recording.py) and used in
all three stages: stage I (language silent), stage II (action word + object word) and
stage III (abstract word + object word). The file format is docs/dataset.md. Writing is
deterministic (same lexicon and code, same bytes) and atomic (a temporary file renamed
into place), so a failed run never leaves half a file.

Portable recording: run as a program, it records under portable.PORTABLE_ENV, which pins
the code paths that libraries otherwise pick by the CPU (OpenBLAS's kernels, numpy's SIMD
loops, glibc's FMA/AVX variants of sin, cos, exp...). A file whose name data/canonical.sha256 lists is never overwritten
by a recording that differs from it for the same lexicon: the new one is written beside it
(dataset_v1.<sha>.json) with its largest difference printed.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .canonical import CANONICAL_DIGESTS, canonical_digests, sha256_of
from .features import feature_table
from .kinematics import ArmKinematics, IKSettings
from .lexicon import Lexicon, LexiconError, load_lexicon, repo_root
from .normalisation import NormalisationRange
from .portable import PORTABLE_ENV, PORTABLE_MARK, is_portable, portable_environ  # noqa: F401
from .primitives import ITERATIVE_REPETITIONS, SINGLE_REPETITION, PathTiming, plan_joint_path, primitive_for, solve_home
from .recording import NETWORK_STEPS, SETTLE_STEPS, ArmRecorder, Recording
from .robot import ARM_JOINTS, DEFAULT_MODEL, HAND_DH_RPY, HAND_DH_XYZ
from .world import TIME_STEP, World

FORMAT = 'icub-grounding-dataset'
VERSION = 1
DECIMALS = 6                 # radians to a micro-radian: far below what the network resolves
STAGE_PRE_LINGUISTIC, STAGE_LINGUISTIC_PERCEPTUAL, STAGE_LINGUISTIC_ABSTRACT = 1, 2, 3
DEFAULT_OUTPUT = Path('data') / 'dataset_v1.json'
DEFAULT_FIGURE = Path('data') / 'trajectories.png'
JOINT_TOLERANCE_RAD = 5e-4   # what another machine's recording may differ by (measured: 7.1e-5)


@dataclass(frozen=True)
class DatasetSettings:
    timing: PathTiming = field(default_factory=PathTiming)
    ik: IKSettings = field(default_factory=IKSettings)
    steps: int = NETWORK_STEPS
    model: str = DEFAULT_MODEL


@dataclass(frozen=True)
class ActionData:
    """What was measured for one action: its IK at the target and its recording."""
    name: str
    target: tuple[float, float, float]
    target_position_error_m: float
    target_orientation_error_rad: float
    worst_path_position_error_m: float
    target_joints_rad: np.ndarray
    recording: Recording


@dataclass(frozen=True)
class RecordedLexicon:
    lexicon: Lexicon
    settings: DatasetSettings
    normalisation: NormalisationRange
    home_joints_rad: np.ndarray
    home_position_error_m: float
    home_orientation_error_rad: float
    actions: tuple[ActionData, ...]

    def action(self, name: str) -> ActionData:
        return next(a for a in self.actions if a.name == name)


def record_lexicon(lexicon: Lexicon, settings: DatasetSettings = DatasetSettings()) -> RecordedLexicon:
    """Solve home, plan every action, then record them. UnreachableError names the action.

    All paths are planned before anything is recorded, so a bad entry fails in seconds.
    """
    kinematics_world = World.create(lexicon, settings.model, physics=False)
    physics_world = World.create(lexicon, settings.model, physics=True)
    try:
        robot = kinematics_world.robot
        home = solve_home(ArmKinematics(robot, settings.ik), lexicon)
        # Along paths the redundancy resolves towards the home posture.
        kinematics = ArmKinematics(robot, settings.ik, rest=home.joints)
        paths = [plan_joint_path(kinematics, primitive_for(action, lexicon, settings.timing), home)
                 for action in lexicon.actions]
        recorder = ArmRecorder(physics_world, home.joints, settings.steps)
        actions = tuple(ActionData(
            path.primitive.action, tuple(path.primitive.target.tolist()),
            path.target_solution.position_error_m, path.target_solution.orientation_error_rad,
            path.worst_position_error_m, path.target_solution.joints, recorder.record(path))
            for path in paths)
        normalisation = NormalisationRange.from_robot(physics_world.robot, ARM_JOINTS)
    finally:
        kinematics_world.close()
        physics_world.close()
    return RecordedLexicon(lexicon, settings, normalisation, home.joints, home.position_error_m,
                           home.orientation_error_rad, actions)


# --- the file ------------------------------------------------------------------------------
def lexicon_digest(raw: dict) -> str:
    canonical = json.dumps(raw, sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(canonical.encode()).hexdigest()


def rounded(values, decimals: int = DECIMALS):
    """Nested lists of floats rounded to `decimals`, with -0.0 written as 0.0."""
    array = np.round(np.asarray(values, dtype=float), decimals) + 0.0
    if not np.all(np.isfinite(array)):
        raise ValueError(f'non-finite value in data: {array}')
    return array.tolist()


def build_dataset(recorded: RecordedLexicon) -> dict:
    lexicon = recorded.lexicon
    features = {name: rounded(values) for name, values in feature_table(lexicon).items()}
    normalisation = recorded.normalisation
    per_action = {}
    for data in recorded.actions:
        action = lexicon.action(data.name)
        rec = data.recording
        per_action[data.name] = {
            'action': data.name,
            'tool': action.tool,
            'iterative': action.iterative,
            'features': features[action.tool],
            'joints_rad': rounded(rec.joints_rad),
            'joints_norm': rounded(normalisation.normalise(rec.joints_rad)),
            'duration_s': rounded(rec.duration_s),
            'sample_times_s': rounded(rec.sample_times_s),
            'hand_positions': rounded(rec.hand_positions),
        }
    sequences = []
    for stage in (STAGE_PRE_LINGUISTIC, STAGE_LINGUISTIC_PERCEPTUAL, STAGE_LINGUISTIC_ABSTRACT):
        for action in lexicon.actions:
            words = {STAGE_PRE_LINGUISTIC: (None, None),
                     STAGE_LINGUISTIC_PERCEPTUAL: (action.name, action.tool),
                     STAGE_LINGUISTIC_ABSTRACT: (action.abstract, action.tool)}[stage]
            sequences.append({'stage': stage, 'action_word': words[0], 'object_word': words[1],
                              **per_action[action.name]})
    return {
        'format': FORMAT,
        'version': VERSION,
        'lexicon': lexicon.raw,
        'lexicon_sha256': lexicon_digest(lexicon.raw),
        'steps': recorded.settings.steps,
        'joint_names': list(ARM_JOINTS),
        'normalisation': {**normalisation.to_dict(), 'lower': rounded(normalisation.lower, 9),
                          'upper': rounded(normalisation.upper, 9)},
        'action_words': list(lexicon.action_words),
        'object_words': list(lexicon.object_words),
        'features': features,
        'recording': _recording_description(recorded),
        'ik': _ik_report(recorded),
        'sequences': sequences,
    }


def _recording_description(recorded: RecordedLexicon) -> dict:
    timing = recorded.settings.timing
    return {
        'model': recorded.settings.model,
        'frame': 'root_link (waist): x backward, y right, z up; metres, radians',
        'end_effector': {'link': 'r_hand', 'dh_frame_xyz': list(HAND_DH_XYZ),
                         'dh_frame_rpy': rounded(HAND_DH_RPY, 9)},
        'physics_step_s': rounded(TIME_STEP, 9),
        'control_period_s': rounded(timing.control_period_s, 9),
        'cycle_s': rounded(timing.cycle_s, 9),
        'repetitions': {'iterative': ITERATIVE_REPETITIONS, 'non_iterative': SINGLE_REPETITION},
        'settle_s': rounded(SETTLE_STEPS * TIME_STEP, 9),
        'home_joints_rad': rounded(recorded.home_joints_rad),
        'max_tracking_error_rad': {a.name: rounded(a.recording.max_tracking_error_rad)
                                   for a in recorded.actions},
    }


def _ik_report(recorded: RecordedLexicon) -> dict:
    lexicon = recorded.lexicon
    return {
        'orientation_axis_angle': list(lexicon.orientation_axis_angle),
        'home': {'position': list(lexicon.home),
                 'position_error_m': _small(recorded.home_position_error_m),
                 'orientation_error_rad': _small(recorded.home_orientation_error_rad),
                 'joints_rad': rounded(recorded.home_joints_rad)},
        'targets': {a.name: {'position': list(a.target),
                             'position_error_m': _small(a.target_position_error_m),
                             'orientation_error_rad': _small(a.target_orientation_error_rad),
                             'worst_path_position_error_m': _small(a.worst_path_position_error_m),
                             'joints_rad': rounded(a.target_joints_rad)}
                    for a in recorded.actions},
    }


def _small(value: float) -> float:
    """Residuals are micrometres: keep three significant digits, not six decimals."""
    return float(f'{value:.3g}')


def dumps(data) -> str:
    """JSON with one row of numbers per line: diffable, and the same bytes every time."""
    return _format(data, 0) + '\n'


def _format(value, depth: int) -> str:
    pad, inner = '  ' * depth, '  ' * (depth + 1)
    if isinstance(value, dict):
        if not value:
            return '{}'
        if all(_is_scalar(v) or _is_flat(v) for v in value.values()) and len(value) <= 4:
            return '{' + ', '.join(f'{json.dumps(k)}: {_format(v, 0)}' for k, v in value.items()) + '}'
        items = [f'{inner}{json.dumps(k)}: {_format(v, depth + 1)}' for k, v in value.items()]
        return '{\n' + ',\n'.join(items) + '\n' + pad + '}'
    if isinstance(value, (list, tuple)):
        if _is_flat(value):
            return '[' + ', '.join(_format(v, 0) for v in value) + ']'
        return '[\n' + ',\n'.join(inner + _format(v, depth + 1) for v in value) + '\n' + pad + ']'
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f'cannot write {value} to JSON')
    return json.dumps(value)


def _is_scalar(value) -> bool:
    return value is None or isinstance(value, (bool, int, float, str))


def _is_flat(value) -> bool:
    return isinstance(value, (list, tuple)) and all(_is_scalar(v) for v in value)


def write_atomic(path: Path, data: bytes) -> None:
    """Write to a temporary file beside `path`, then rename: readers never see half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, partial = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.part', dir=path.parent)
    try:
        with os.fdopen(fd, 'wb') as handle:
            handle.write(data)
        os.chmod(partial, 0o644)  # mkstemp makes it private; the data is for everyone
        os.replace(partial, path)
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise


# --- the figure ----------------------------------------------------------------------------
def plot_trajectories(recorded: RecordedLexicon, path: Path) -> None:
    """One panel per action: the 7 encoder traces (lines) and the 13 recorded rows (dots)."""
    import io

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    count = len(recorded.actions)
    cols = 4
    rows = math.ceil(count / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.8 * rows), sharey=True, squeeze=False)
    colours = plt.get_cmap('tab10').colors
    for ax, data in zip(axes.flat, recorded.actions):
        rec = data.recording
        for j, name in enumerate(ARM_JOINTS):
            ax.plot(rec.trace_times_s, np.degrees(rec.trace_joints_rad[:, j]), color=colours[j],
                    linewidth=1.0, label=name)
            ax.plot(rec.sample_times_s, np.degrees(rec.joints_rad[:, j]), 'o', color=colours[j],
                    markersize=2.5)
        kind = 'iterative' if recorded.lexicon.action(data.name).iterative else 'non-iterative'
        ax.set_title(f'{data.name} ({kind})', fontsize=10)
        ax.grid(alpha=0.3)
    for ax in axes.flat[count:]:
        ax.axis('off')
    for ax in axes[-1]:
        ax.set_xlabel('time [s]')
    for ax in axes[:, 0]:
        ax.set_ylabel('joint [deg]')
    axes.flat[0].legend(fontsize=6, loc='upper right')
    fig.suptitle('Right-arm joint encoders while recording each action (dots: the 13 rows kept)')
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png', dpi=80, metadata={'Software': None})
    plt.close(fig)
    write_atomic(path, buffer.getvalue())


# --- the command ---------------------------------------------------------------------------
def summary(recorded: RecordedLexicon, dataset: dict) -> dict:
    return {
        'sequences': len(dataset['sequences']),
        'actions': len(recorded.actions),
        'ik_home_position_error_m': _small(recorded.home_position_error_m),
        'ik_max_position_error_m': _small(max(a.worst_path_position_error_m for a in recorded.actions)),
        'ik_target_orientation_error_rad': {a.name: _small(a.target_orientation_error_rad)
                                            for a in recorded.actions},
        'max_tracking_error_rad': _small(max(a.recording.max_tracking_error_rad
                                             for a in recorded.actions)),
    }


def largest_joint_difference(a: dict, b: dict) -> float:
    """The largest |joints_rad| difference of two data sets of the same sequences."""
    if len(a['sequences']) != len(b['sequences']):
        return math.inf
    return max(float(np.abs(np.asarray(x['joints_rad']) - np.asarray(y['joints_rad'])).max())
               for x, y in zip(a['sequences'], b['sequences']))


def place_output(output: Path, text: str) -> tuple[Path, str | None]:
    """Where a recording goes, and a note for the user. A canonical file is only replaced by
    the same bytes, or by a recording of another lexicon (a data change, said so); a
    recording of the same lexicon that differs goes beside it, named by its sha256."""
    canonical = canonical_digests().get(output.name)
    if canonical is None or not output.is_file() or sha256_of(output) != canonical:
        return output, None
    new_sha = hashlib.sha256(text.encode()).hexdigest()
    if new_sha == canonical:
        return output, f'reproduced the canonical {output} exactly (sha256 {canonical[:12]})'
    old = json.loads(output.read_text())
    new = json.loads(text)
    if old.get('lexicon_sha256') != new.get('lexicon_sha256'):
        return output, (f'{output} now holds a new lexicon\'s data set: not the canonical one '
                        f'{canonical[:12]} that results/ was made from (update {CANONICAL_DIGESTS} to make it so)')
    aside = output.with_name(f'{output.stem}.{new_sha[:12]}{output.suffix}')
    return aside, (f'this machine\'s recording differs from the canonical {output} (largest joint difference '
                   f'{largest_joint_difference(old, new):.2g} rad; tolerance {JOINT_TOLERANCE_RAD:g}): wrote {aside}, '
                   f'the canonical file is unchanged')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m icub_sim.dataset', description=__doc__.split('\n')[0])
    parser.add_argument('--lexicon', type=Path, default=None,
                        help='lexicon file (default: $ICUB_LEXICON or data/lexicon.json)')
    parser.add_argument('--output', type=Path, default=repo_root() / DEFAULT_OUTPUT)
    parser.add_argument('--figure', type=str, default=str(repo_root() / DEFAULT_FIGURE),
                        help='PNG of the joint trajectories; "" for none')
    args = parser.parse_args(argv)
    started = time.monotonic()  # for the report line only; nothing recorded depends on it
    try:
        lexicon = load_lexicon(args.lexicon)
        recorded = record_lexicon(lexicon)
    except (LexiconError, ValueError) as err:
        print(f'make_dataset: {err}', file=sys.stderr)
        return 2
    dataset = build_dataset(recorded)
    text = dumps(dataset)
    output, note = place_output(args.output, text)
    write_atomic(output, text.encode())
    if args.figure and output == args.output:
        plot_trajectories(recorded, Path(args.figure))
    if note:
        print(f'make_dataset: {note}', file=sys.stderr)
    report = {'output': str(output), 'sha256': hashlib.sha256(text.encode()).hexdigest(),
              'portable_recording': is_portable(), **summary(recorded, dataset),
              'seconds': round(time.monotonic() - started, 1)}
    print(json.dumps(report))
    return 0


if __name__ == '__main__':
    # Start again under the portable environment: the libraries read it when they load.
    if os.environ.get(PORTABLE_MARK) != '1':
        os.execve(sys.executable, [sys.executable, '-m', 'icub_sim.dataset', *sys.argv[1:]], portable_environ())
    sys.exit(main())
