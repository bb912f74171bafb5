"""The canonical data sets: the files results/ was made from, named with their sha256 in
data/canonical.sha256 (sha256sum format, so `cd data && sha256sum -c canonical.sha256`
checks them). Light on purpose: training and reports read it without the simulator.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

from .lexicon import repo_root

CANONICAL_DIGESTS = Path('data') / 'canonical.sha256'


def sha256_of(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def canonical_digests(path: Path | None = None) -> dict:
    """{file name: sha256} of the canonical data sets."""
    path = path or repo_root() / CANONICAL_DIGESTS
    if not path.is_file():
        return {}
    pairs = (line.split(maxsplit=1) for line in path.read_text().splitlines() if line.strip())
    return {name.strip().lstrip('*'): digest for digest, name in pairs}


def is_canonical(path) -> bool:
    """True when `path` has the sha256 canonical.sha256 gives for a file of its name."""
    path = Path(path)
    return path.is_file() and canonical_digests().get(path.name) == sha256_of(path)
