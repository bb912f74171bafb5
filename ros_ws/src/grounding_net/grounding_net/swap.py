"""Hot swap: the grounding node takes a new model when its checkpoint is replaced on disk. Pure: no rclpy.

The node runs the exported weights beside its checkpoint (X.npz beside X.pt, numpy_net). A
writer replaces a model by renaming complete files over those paths (write X.npz.tmp, then
rename it onto X.npz): a rename is atomic, so the path names either the old file or the whole
new one. ModelWatch, polled on a slow timer, looks at each path's identity (inode, mtime, size)
and decides:

  - unchanged since the last decision: nothing to do;
  - changed since the last poll: wait one more poll (a writer replaces .pt and .npz one
    after the other);
  - the .npz changed with its inode kept: it was written in place, not renamed, and may be
    half-written (or be read half-way through a write): refused, never loaded;
  - only the .pt changed: its weights were not exported, so nothing runs differently: said so;
  - else the new weights are loaded and checked (`load_checked`), and the files' identity is
    taken again: changed meanwhile, the decision waits for the next poll.

A refusal (one line naming the reason) leaves the old model serving. Each new identity is
decided once: a refused file is not retried until it is replaced again.

What a model must fit (`load_checked`): the arm joints the runner drives and the detector's
feature width; and a lexicon. A model of the node's data set's lexicon (lexicon_sha256) runs
with that data set. A model of another lexicon (a grown one: taught words added) must carry
its data set beside it, X.dataset.json, written before the weights are renamed into place:
of the model's lexicon, with the model's word order, and holding every word of the node's
data set (the old commands keep working). Its trained trajectories are the DTW references.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from grounding_lab import numpy_net
from grounding_lab.data import DatasetError, load_dataset

from .live import CheckpointError, LiveNetwork, model_id


class SwapRefused(ValueError):
    """A replaced model that does not fit the running graph (the text says why)."""


@dataclass(frozen=True)
class Swapped:
    live: LiveNetwork
    identity: tuple


@dataclass(frozen=True)
class Refused:
    reason: str


def file_identity(path) -> tuple | None:
    """(inode, mtime ns, size) of a file, or None where there is none: a rename over the path
    gives a new inode, a write in place keeps it."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    return (st.st_ino, st.st_mtime_ns, st.st_size)


def model_identity(checkpoint) -> tuple:
    """The identities of a checkpoint (.pt) and of the exported weights the node runs (.npz)."""
    return file_identity(checkpoint), file_identity(numpy_net.weights_path(checkpoint))


def dataset_path(checkpoint) -> Path:
    """Where a model of another lexicon than the node's carries its data set."""
    return Path(checkpoint).with_suffix('.dataset.json')


def load_checked(checkpoint, seed, dataset: dict, joint_count: int, feature_count: int) -> LiveNetwork:
    """The model at `checkpoint`, if it fits the graph (the module docstring); SwapRefused if not."""
    try:
        net = numpy_net.load(checkpoint, seed)
        model = model_id(checkpoint)
    except (CheckpointError, OSError) as err:
        raise SwapRefused(str(err)) from err
    layout = net.layout
    if layout.n_joint != joint_count or layout.n_feature != feature_count:
        raise SwapRefused(f'{layout.n_joint} joints and {layout.n_feature} features, '
                          f'the graph has {joint_count} and {feature_count}')
    if net.lexicon_sha256 == dataset['lexicon_sha256']:
        return LiveNetwork.for_dataset(net, dataset, model)
    return LiveNetwork.for_dataset(net, carried_dataset(checkpoint, net, dataset), model)


def carried_dataset(checkpoint, net, dataset: dict) -> dict:
    """The data set a model of another lexicon carries, checked against it and the node's."""
    path = dataset_path(checkpoint)
    if not path.is_file():
        raise SwapRefused(f'another lexicon (sha256 {net.lexicon_sha256[:12]}... != '
                          f'{dataset["lexicon_sha256"][:12]}...) and no data set {path.name} beside it')
    try:
        grown = load_dataset(path)
    except DatasetError as err:
        raise SwapRefused(str(err)) from err
    if grown.get('lexicon_sha256') != net.lexicon_sha256:
        raise SwapRefused(f'{path.name} is of another lexicon than its weights')
    if (tuple(grown['action_words']), tuple(grown['object_words'])) != (net.action_words, net.object_words):
        raise SwapRefused(f'{path.name} orders its words unlike its weights')
    if not any(s['stage'] == 2 for s in grown['sequences']):
        raise SwapRefused(f'{path.name} holds no trained trajectories (stage 2) to compare with')
    lost = [w for w in [*dataset['action_words'], *dataset['object_words']]
            if w not in (*net.action_words, *net.object_words)]
    if lost:
        raise SwapRefused(f'its lexicon lacks {", ".join(lost[:5])} of the running data set')
    return grown


class ModelWatch:
    """When a replaced model is taken (the module docstring). `load()` returns the checked
    LiveNetwork or raises SwapRefused; `identity` is the files' identity of the running model.

    It keeps the last decided weights file open: while it is held, no other file can be given
    its inode, so a later file at the path with that inode is the same file, changed in place
    (a freed inode is reused at once: a file deleted and written again often gets the same)."""

    def __init__(self, checkpoint, load, identity: tuple):
        self.checkpoint = checkpoint
        self.weights = numpy_net.weights_path(checkpoint)
        self.load = load
        self.decided = identity   # the identity of the last decision (swap or refusal) ...
        self.held = self._open()  # ... and its weights file, kept open
        if _identity_of(self.held) != identity[1]:   # replaced since `identity`: not the running one
            self.held = _closed(self.held)
        self.seen = identity      # the identity the last poll found

    def close(self) -> None:
        if self.held is not None:
            self.held.close()

    def poll(self) -> Swapped | Refused | None:
        found = model_identity(self.checkpoint)
        if found == self.decided:
            self.seen = found
            return None
        if found != self.seen:    # still changing, or just changed: decide on the next poll
            self.seen = found
            return None
        try:
            candidate = self._open()
        except OSError as err:    # unreadable (permissions): the node must not die of it
            self.decided = found
            return Refused(f'{self.weights}: {err}')
        if _identity_of(candidate) != found[1]:   # replaced since the stat: decide on the next poll
            self.seen = None
            return _closed(candidate)
        outcome = self._decide(found, candidate)
        if outcome is None:
            return _closed(candidate)
        self.close()
        self.decided, self.held = found, candidate
        return outcome

    def _open(self):
        try:
            return open(self.weights, 'rb')
        except FileNotFoundError:
            return None

    def _decide(self, found: tuple, candidate) -> Swapped | Refused | None:
        npz, old_npz = found[1], self.decided[1]
        if npz is not None and npz == old_npz:
            return Refused(f'{self.checkpoint} was replaced but not its weights {self.weights.name}: '
                           'still running them')
        if candidate is not None and self.held is not None and (
                os.fstat(candidate.fileno()).st_ino == os.fstat(self.held.fileno()).st_ino):
            return Refused(f'{self.weights} changed in place (same inode), not replaced by a rename: '
                           'it may be half-written; not loaded')
        try:
            live = self.load()
        except SwapRefused as err:
            return Refused(f'{self.checkpoint}: {err}')
        if model_identity(self.checkpoint) != found:   # replaced again while it loaded
            self.seen = None
            return None
        return Swapped(live, found)


def _identity_of(handle) -> tuple | None:
    if handle is None:
        return None
    st = os.fstat(handle.fileno())
    return (st.st_ino, st.st_mtime_ns, st.st_size)


def _closed(handle) -> None:
    if handle is not None:
        handle.close()
