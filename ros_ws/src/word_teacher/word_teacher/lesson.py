"""A lesson: the recorded demonstration becomes a word of the running model. Pure: no rclpy.

1. `grown_dataset`: the running data set plus the new action's sequences, made from the
   recording: stage II (the word and the tool's name) and stage III (the abstract word and the
   tool's name), both with the joints measured on the robot. No stage I sequence: stage I is
   the tool's look alone, and the taught tool already has its action.
2. `learn`: the running checkpoint grows the new words' units (grounding_lab.grow_network:
   every old weight kept, the new ones documented there) and the seed the robot runs learns
   stage IV with rehearsal: the new sequences plus every old stage II and III one, on the
   trainer's fused engine, the checkpoint's own config and joint range, in checked rounds
   until every trained command, old and new, is right closed loop. Progress goes to a callback
   (epochs, the epoch cap, seconds left at the present rate if it runs to the cap, the error).
3. `install`: the grown model is written beside the running one and renamed over it, data set
   first, weights last (grounding_net.swap takes a model when its .npz is renamed over; a
   write in place is never read), after the files it replaces are kept for `undo`.

A lesson that dies before the last rename leaves only `model.tmp.*` files, which nothing loads.
"""
from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .demonstration import DemoPlan, Recorded
from .request import TeachError, grown_lexicon

PREVIOUS = '.previous'    # model.previous.pt / .npz / .dataset.json: what `undo` brings back
STAGED = '.tmp'           # model.tmp.npz: written whole, then renamed into place
SUFFIXES = ('.dataset.json', '.pt', '.npz')   # the order files are renamed into place


def grown_dataset(dataset: dict, plan: DemoPlan, recorded: Recorded) -> dict:
    from icub_sim.lexicon import lexicon_digest
    request = plan.request
    lexicon = grown_lexicon(request, dataset['lexicon'])
    n = dataset['normalisation']
    span = np.asarray(n['upper'], float) - np.asarray(n['lower'], float)
    norm = (recorded.joints_rad - np.asarray(n['lower'], float)) / span
    base = {'action': request.word, 'tool': request.tool, 'iterative': request.iterative,
            'features': [float(v) for v in recorded.features],
            'joints_rad': np.round(recorded.joints_rad, 6).tolist(), 'joints_norm': np.round(norm, 6).tolist(),
            'duration_s': plan.duration_s, 'sample_times_s': np.round(recorded.sample_times_s, 4).tolist(),
            'hand_positions': np.round(plan.hand_positions, 6).tolist(), 'taught': True}
    sequences = [dict(base, stage=2, action_word=request.word, object_word=request.tool),
                 dict(base, stage=3, action_word=request.abstract, object_word=request.tool)]
    return dict(dataset, lexicon=lexicon, lexicon_sha256=lexicon_digest(lexicon),
                action_words=[a['name'] for a in lexicon['actions']] + list(lexicon['abstract_words']),
                sequences=list(dataset['sequences']) + sequences)


@dataclass(frozen=True)
class Learned:
    blob: dict
    epochs: int
    converged: bool
    mse: float
    seconds: float
    right: int | None = None    # trained commands (old and new) right, closed loop, after the lesson
    of: int | None = None


def check_grows(blob: dict) -> None:
    """TeachError when the running model cannot learn a word here (only a Jordan net grows)."""
    from grounding_lab.grow_network import growth_refusal
    reason = growth_refusal(blob)
    if reason:
        raise TeachError(reason)


def learn(blob: dict, dataset: dict, word: str, seed, progress=None, rehearsal: bool = True) -> Learned:
    """The checkpoint `blob` (checkpoint.read) grown to `dataset` and stage IV learned by one
    seed ('best' or a number), with rehearsal (or, the null, without: the new sequences alone);
    the result holds that seed only.

    With rehearsal a lesson is checked: after each round of training every trained command is
    run closed loop (scoring's DTW rule, as the evaluation) and the lesson ends at the first
    round with all of them right; the next round learns on from there to half the error. After
    ROUNDS it keeps the round with the most right. The null learns one round, unchecked."""
    import torch

    from grounding_lab.config import Config
    from grounding_lab.grow_network import grow_checkpoint, stage_iv_sets
    from grounding_lab.patterns import build_patterns
    from grounding_lab.trainer import train_networks
    seeds = list(blob['seeds'])
    seed = (blob['best_seed'] if blob['best_seed'] is not None else seeds[0]) if seed == 'best' else int(seed)
    if seed not in seeds:
        raise TeachError(f'the running checkpoint holds no seed {seed}')
    k = seeds.index(seed)
    try:
        grown = grow_checkpoint(blob, dataset)
    except ValueError as err:
        raise TeachError(str(err)) from None
    config = Config.from_dict(grown['config'])
    lower = np.asarray(blob['normalisation']['lower'], float)
    upper = np.asarray(blob['normalisation']['upper'], float)
    sets = stage_iv_sets(dataset, [word])
    taught = balanced(sets, word) if rehearsal else sets['without_rehearsal']
    patterns = build_patterns(dataset, taught, config, lower, upper)
    checked = build_patterns(dataset, sets['with_rehearsal'], config, lower, upper)
    last = grown['stages'][-1]
    dtype = getattr(torch, config.dtype)
    w_in, w_out = last['w_in'][k:k + 1].to(dtype), last['w_out'][k:k + 1].to(dtype)
    # The stopping rule: the paper's error, or the rehearsed sequences' error before the lesson
    # where that is lower: learn until the whole set is as good as the old commands were.
    old = build_patterns(dataset, [s for s in sets['with_rehearsal'] if s['action'] != word], config, lower, upper)
    before = float(train_networks(w_in, w_out, [old], None, config, max_epochs=1).mse_start[0])
    cap = config.max_epochs * (ROUNDS if rehearsal else 1)
    started, done, error = time.perf_counter(), [0], [before]

    def on_chunk(epochs, _active):
        done[0] += epochs
        if progress is not None:
            rate = done[0] / max(time.perf_counter() - started, 1e-9)
            progress(done[0], cap, (cap - done[0]) / rate, error[0])

    def on_error(mse):
        error[0] = float(mse[0])

    rounds, best = [], None
    for r in range(ROUNDS if rehearsal else 1):
        threshold = min(config.mse_threshold, before) * 0.5 ** r
        result = train_networks(w_in, w_out, [patterns], None, config, progress=on_chunk,
                                mse_threshold=threshold, mse_progress=on_error)
        w_in, w_out = result.w_in, result.w_out
        right = commands_right(w_in, w_out, checked, dataset, lower, upper) if rehearsal else None
        rounds.append({'mse_threshold': threshold, 'epochs': int(result.epochs[0]),
                       'converged': bool(result.converged[0]), 'mse': float(result.mse_end[0]),
                       'right': None if right is None else int(right.sum()), 'of': len(checked.names)})
        if best is None or rounds[-1]['right'] > rounds[best[0]]['right']:
            best = (r, w_in, w_out)
        if right is None or right.all():
            break
    r, w_in, w_out = best
    chosen = rounds[r]
    stages = [{'w_in': st['w_in'][k:k + 1], 'w_out': st['w_out'][k:k + 1]} for st in grown['stages']]
    stages.append({'w_in': w_in.to(last['w_in'].dtype), 'w_out': w_out.to(last['w_out'].dtype)})
    taught = list((grown.get('extra') or {}).get('taught', [])) + [word]
    epochs = sum(x['epochs'] for x in rounds[:r + 1])
    out = dict(grown, stages=stages, seeds=[seed], best_seed=seed,
               extra=dict(grown.get('extra') or {}, taught=taught,
                          stage_iv={'rehearsal': rehearsal, 'epochs': epochs, 'converged': chosen['converged'],
                                    'mse': chosen['mse'], 'mse_threshold': chosen['mse_threshold'],
                                    'rounds': rounds, 'chosen_round': r}))
    return Learned(out, epochs, chosen['converged'], chosen['mse'], time.perf_counter() - started,
                   chosen['right'], chosen['of'])


# Rounds of a checked lesson, each learning on to half the last one's error. Measured on 23
# lessons without the graph (icub_tools.lesson_bench): 15 right after one round, 6 after two, one
# after three, one used all four.
ROUNDS = 4


def commands_right(w_in, w_out, patterns, dataset: dict, lower, upper) -> np.ndarray:
    """(N,) bool: each command's closed-loop movement nearest (DTW) its own action's recording."""
    from grounding_lab.scoring import closed_loop_accuracy
    _, scores = closed_loop_accuracy(w_in.double(), w_out.double(), patterns, dataset, lower, upper)
    return scores['correct_all'][0]


def balanced(sets: dict, word: str) -> list:
    """Stage IV with rehearsal, the new word's sequences repeated to weigh as much as the old
    ones: the stopping rule is the mean error over every sequence, which the 24 rehearsed ones
    meet alone long before 2 new ones are learnt (unrepeated: stopped after 751 epochs with the
    taught steps 0.15 rad off, teacher-forced)."""
    taught = sets['without_rehearsal']
    old = [s for s in sets['with_rehearsal'] if s['action'] != word]
    return taught * max(1, len(old) // max(len(taught), 1)) + old


def carried(checkpoint) -> Path:
    """Where a model of a grown lexicon keeps its data set (grounding_net.swap.dataset_path)."""
    return Path(checkpoint).with_suffix('.dataset.json')


def with_suffix(checkpoint, suffix: str, tag: str = '') -> Path:
    path = Path(checkpoint)
    return path.with_name(path.stem + tag + suffix)


def install(checkpoint, learned: Learned, dataset: dict) -> None:
    """Write the learned model beside `checkpoint` and rename it over (module docstring)."""
    import torch

    from grounding_lab.checkpoint import export_weights
    keep_previous(checkpoint)
    staged = {s: with_suffix(checkpoint, s, STAGED) for s in SUFFIXES}
    try:
        staged['.dataset.json'].write_text(json.dumps(dataset))
        torch.save(learned.blob, staged['.pt'])
        export_weights(staged['.pt'], stage=len(learned.blob['stages']), out=staged['.npz'], blob=learned.blob)
        for suffix in SUFFIXES:
            os.replace(staged[suffix], with_suffix(checkpoint, suffix))
    finally:
        for path in staged.values():
            path.unlink(missing_ok=True)


def keep_previous(checkpoint) -> None:
    """The running files copied to model.previous.* (a copy: the running ones stay in place)."""
    for suffix in SUFFIXES:
        source, kept = with_suffix(checkpoint, suffix), with_suffix(checkpoint, suffix, PREVIOUS)
        if source.exists():
            staged = with_suffix(checkpoint, suffix, PREVIOUS + STAGED)
            shutil.copyfile(source, staged)
            os.replace(staged, kept)
        else:
            kept.unlink(missing_ok=True)


def undo(checkpoint) -> None:
    """The model before the last lesson renamed back over the running one, weights last."""
    if not with_suffix(checkpoint, '.npz', PREVIOUS).exists():
        raise TeachError(f'no earlier model beside {checkpoint} to go back to')
    dataset = with_suffix(checkpoint, '.dataset.json')
    for suffix in SUFFIXES:
        kept = with_suffix(checkpoint, suffix, PREVIOUS)
        if kept.exists():
            os.replace(kept, with_suffix(checkpoint, suffix))
        elif suffix == '.dataset.json':
            # The earlier model is of the node's own lexicon: a grown data set left beside it
            # would only be read at the next start, where it must not be.
            dataset.unlink(missing_ok=True)


def taught_words(checkpoint) -> list[str]:
    """The words lessons added to the model at `checkpoint` (its carried data set's)."""
    path = carried(checkpoint)
    if not path.exists():
        return []
    return [s['action'] for s in json.loads(path.read_text())['sequences'] if s.get('taught') and s['stage'] == 2]


def prepare(checkpoint, base_checkpoint) -> bool:
    """A working model to teach at `checkpoint`: the base model's files copied there the first
    time (the shipped model stays as it is). False where one is there from earlier lessons."""
    from grounding_lab.numpy_net import weights_path
    checkpoint = Path(checkpoint)
    if weights_path(checkpoint).exists() and checkpoint.exists():
        return False
    checkpoint.parent.mkdir(parents=True, exist_ok=True)
    for source, target in ((Path(base_checkpoint), checkpoint),
                           (weights_path(base_checkpoint), weights_path(checkpoint))):
        staged = target.with_name(target.stem + STAGED + target.suffix)
        shutil.copyfile(source, staged)
        os.replace(staged, target)
    return True
