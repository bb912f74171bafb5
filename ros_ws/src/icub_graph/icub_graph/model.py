"""Which model and data set the graph runs, and a checkpoint that fits them.

A model is its checkpoint and the data set (so the lexicon) it was trained on. The default is
the installed models/default.pt with data/dataset_v1.json; another model comes as a params file
(config/many_to_many.yaml), read with a YAML parser: its /**/grounding_net section names the
checkpoint and the data set, and the same file gives the other nodes their lexicon.
`ensure_checkpoint` picks the first checkpoint that fits the data set's lexicon (the one asked
for, the shipped one, one trained here before) and trains the default preset if none does.
    python -m icub_graph.model dataset [--model YAML]        the data set's path
    python -m icub_graph.model ensure [CHECKPOINT] [--model YAML]   a fitting checkpoint (last line)
"""
from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import yaml

from icub_ros import paths

from .cli import Parser, UsageError, guarded

NETWORK_SECTION = '/**/grounding_net'
DEFAULT_DATASET = paths.CHECKOUT / paths.DATASET
TRAINED_RUNS = paths.CHECKOUT / 'runs'


@dataclass(frozen=True)
class Model:
    checkpoint: str           # '' where none is named: ensure_checkpoint finds one
    dataset: Path
    params_file: Path | None  # the model's params file, layered on config/graph.yaml


def default_model() -> Model:
    return Model('', paths.share_file('grounding_net', paths.DATASET), None)


def from_params(path: str | Path) -> Model:
    """The model a params file names; UsageError (one line) for a missing or unreadable file."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f'no model params file {path}')
    try:
        raw = yaml.safe_load(path.read_text()) or {}
        network = (raw.get(NETWORK_SECTION) or {}).get('ros__parameters') or {}
    except (yaml.YAMLError, AttributeError) as err:
        raise UsageError(f'{path} is not a params file: {str(err).splitlines()[0]}') from None
    dataset = network.get('dataset')
    if not dataset:
        raise UsageError(f'{path} names no data set ({NETWORK_SECTION}: ros__parameters: dataset)')
    dataset = Path(dataset)
    if not dataset.is_absolute():
        dataset = paths.CHECKOUT / dataset   # relative to the repository root, as the scripts run there
    if not dataset.is_file():
        raise UsageError(f'{path}: its data set {dataset} does not exist')
    return Model(str(network.get('checkpoint') or ''), dataset, path)


def model_for(params_file: str | Path | None) -> Model:
    return from_params(params_file) if params_file else default_model()


def fits(checkpoint: Path, dataset: Path) -> str:
    """'' when `checkpoint` was trained on `dataset`'s lexicon, else why not."""
    from grounding_lab import checkpoint as checkpoints
    from grounding_lab.data import load_dataset
    try:
        checkpoints.read(checkpoint, load_dataset(dataset)['lexicon'])
    except checkpoints.CheckpointError as err:
        return str(err)
    return ''


def export_if_stale(checkpoint: Path) -> None:
    """The live node reads the weights exported beside the checkpoint (.npz): (re)written when
    missing or older than the checkpoint."""
    from grounding_lab import checkpoint as checkpoints
    from grounding_lab import numpy_net
    exported = numpy_net.weights_path(checkpoint)
    if not exported.exists() or exported.stat().st_mtime < checkpoint.stat().st_mtime:
        print(f'model: exporting {checkpoint} -> {checkpoints.export_weights(checkpoint)}', file=sys.stderr)


def ensure_checkpoint(asked: str, dataset: Path, explicit: bool = False) -> Path:
    """The first checkpoint that fits `dataset`: `asked`, the shipped one, one trained here
    before; else the default preset trained here now (25 seeds). Builds the paper's data set
    first if it is missing. explicit: the user named `asked`, so a checkpoint that does not
    fit (or is no checkpoint) is an error, never replaced by another model."""
    if not DEFAULT_DATASET.exists():
        subprocess.run(['bash', str(paths.CHECKOUT / 'scripts' / 'make_dataset.sh')], check=True,
                       stdout=sys.stderr)
    if not dataset.is_file():
        raise UsageError(f'no data set {dataset}')
    run = TRAINED_RUNS / ('default' if dataset.resolve() == DEFAULT_DATASET.resolve() else dataset.stem)
    for candidate in (asked, paths.CHECKOUT / paths.SHIPPED_MODEL, run / 'checkpoint.pt'):
        if not candidate:
            continue
        candidate = Path(candidate)
        if candidate.is_file():
            why_not = fits(candidate, dataset)
            if not why_not:
                export_if_stale(candidate)
                return candidate
            if explicit and candidate == Path(asked):
                raise UsageError(f'{candidate} cannot be used: {why_not}')
            print(f'model: {why_not}', file=sys.stderr)
        elif candidate == Path(asked):
            raise UsageError(f'no checkpoint {candidate}')
    print(f'model: training the default preset (25 seeds) on {dataset} into {run}', file=sys.stderr)
    trainer = Path(sys.executable).with_name('grounding_train')
    subprocess.run([str(trainer), '--preset', 'default', '--seeds', '25', '--data', str(dataset), '--out', str(run)],
                   check=True, stdout=sys.stderr)
    export_if_stale(run / 'checkpoint.pt')
    return run / 'checkpoint.pt'


def _main(argv=None) -> int:
    parser = Parser(prog='model', description=__doc__.splitlines()[0])
    parser.add_argument('what', choices=('dataset', 'ensure'))
    parser.add_argument('checkpoint', nargs='?', default='', help='ensure: the checkpoint asked for')
    parser.add_argument('--model', default='', help="a model's params file (config/many_to_many.yaml)")
    args = parser.parse_args(argv)
    model = model_for(args.model)
    if args.what == 'dataset':
        print(model.dataset)
    else:
        print(ensure_checkpoint(args.checkpoint or model.checkpoint, model.dataset, explicit=bool(args.checkpoint)))
    return 0


main = guarded(_main, 'model')

if __name__ == '__main__':
    sys.exit(main())
