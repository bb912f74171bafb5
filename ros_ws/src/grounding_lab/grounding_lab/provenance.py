"""Where a result came from: the data set (its sha256, and whether it is a canonical one),
the training engine and fused build, and the code commit. Every run, checkpoint and
results file carries `of(config)`.

The canonical data sets are the ones results/ was made from: data/canonical.sha256 names
them in `sha256sum` format (`cd data && sha256sum -c canonical.sha256` checks them).

    python -m grounding_lab.provenance check DATA     # exit 2, one line, unless DATA is canonical
    python -m grounding_lab.provenance show [DATA]    # the provenance record as JSON
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path

from icub_sim.canonical import canonical_digests, is_canonical, sha256_of
from icub_sim.lexicon import repo_root


def code_commit():
    """The checkout's commit, with "+changes" when tracked files differ from it; None outside git."""
    try:
        run = lambda *a: subprocess.run(["git", *a], cwd=repo_root(), capture_output=True, text=True, timeout=10)
        head = run("rev-parse", "HEAD")
        if head.returncode != 0:
            return None
        dirty = run("diff", "--quiet", "HEAD", "--").returncode != 0
        return head.stdout.strip() + ("+changes" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def engine_of(config):
    """The engine that trains `config` and, for the fused one, its build."""
    from . import fused, trainer
    engine = trainer.choose_engine(config)
    if engine != "fused":
        return {"engine": engine, "build": "torch"}
    return {"engine": engine, "build": fused.build_name(), "march": fused.portable_march()
            if fused.build_name() == "portable" else "native"}


def of(config, data_path=None):
    """The provenance record of a run of `config` (on `data_path`, default the config's)."""
    path = Path(data_path or config.data_path)
    resolved = path if path.is_absolute() else repo_root() / path if not path.is_file() else path
    return {"data": str(path), "data_sha256": sha256_of(resolved) if resolved.is_file() else None,
            "canonical_data": is_canonical(resolved), **engine_of(config), "commit": code_commit()}


def label(record):
    """One line for a report: build, data hash (12 digits) and whether it is canonical."""
    if not record:
        return "provenance not recorded"
    sha = (record.get("data_sha256") or "?")[:12]
    data = f"data {sha}" + ("" if record.get("canonical_data") else " (not the canonical data set)")
    build = record.get("build", "?") + (f" ({record['march']})" if record.get("march") else "")
    return f"{build} build, {data}"


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m grounding_lab.provenance", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    check = sub.add_parser("check", help="exit 2 unless DATA is a canonical data set")
    check.add_argument("data")
    show = sub.add_parser("show", help="print the provenance record of a default-preset run on DATA")
    show.add_argument("data", nargs="?", default="data/dataset_v1.json")
    a = p.parse_args(argv)
    path = Path(a.data)
    if not path.is_file():
        print(f"provenance: data set {path} does not exist", file=sys.stderr)
        return 2
    if a.command == "check":
        if is_canonical(path):
            return 0
        known = canonical_digests()
        why = (f"its sha256 {sha256_of(path)[:12]} is not {known[path.name][:12]}, the canonical one"
               if path.name in known else "data/canonical.sha256 names no file of that name")
        print(f"{path} is not a canonical data set: {why}", file=sys.stderr)
        return 2
    from .config import get_preset
    print(json.dumps(of(get_preset("default", data_path=str(path)))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
