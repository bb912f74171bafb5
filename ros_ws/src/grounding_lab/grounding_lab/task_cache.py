"""Finished sweep tasks on disk, under a key derived from everything that decides their result.

A task's key hashes its command line, the code (grounding_lab's sources and the icub_sim modules they use),
the input files it names (the data set), and the environment variables that pick the numerics
(the portable pins, the fused build). Anything else (which node ran it, when, how many workers
the sweep had) does not enter the key, because it does not change the result.

An entry is a folder OUT/runs/tasks/<task>-<key>/ holding task.json (what ran, where, how long),
log.txt and files/ (what the task wrote under its output folder). It is written under a
temporary name and renamed into place: after a kill an entry is whole or absent.
"""
import hashlib
import json
import os
import shutil
from pathlib import Path

from icub_sim.portable import PORTABLE_ENV, PORTABLE_MARK

# The variables that change a task's numbers; the sweep hands the driver's values to every worker.
NUMERIC_ENV = (*PORTABLE_ENV, PORTABLE_MARK, "GROUNDING_LAB_BUILD")
CODE_PACKAGES = ("grounding_lab", "icub_sim")
# The runner's own modules: they move results around and decide none of them.
RUNNER_FILES = {"sweep.py", "sweep_task.py", "task_cache.py", "local_cluster.py", "bench_sweep.py"}
KEY_DIGITS = 16


def numeric_env(environ=os.environ):
    return {k: environ[k] for k in NUMERIC_ENV if k in environ}


def file_sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def code_files():
    """grounding_lab's sources and the icub_sim modules they import, transitively (read with ast,
    nothing imported): the rest of icub_sim (the simulator, the robot adapters) decides no result."""
    import ast
    import importlib
    lab, sim = (Path(importlib.import_module(name).__file__).parent for name in CODE_PACKAGES)
    files = {p for p in lab.rglob("*") if p.suffix in (".py", ".cpp") and "__pycache__" not in p.parts
             and not (p.parent == lab and p.name in RUNNER_FILES)}
    files.add(sim / "__init__.py")
    todo = [p for p in files if p.suffix == ".py"]
    while todo:
        source = todo.pop()
        for node in ast.walk(ast.parse(source.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[1:2] for a in node.names if a.name.startswith("icub_sim.")]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("icub_sim"):
                names = [node.module.split(".")[1:2] or [a.name] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 1 and source.parent == sim:
                names = [[node.module.split(".")[0]]] if node.module else [[a.name] for a in node.names]
            else:
                continue
            for name in names:
                path = sim / f"{name[0]}.py"
                if path.is_file() and path not in files:
                    files.add(path)
                    todo.append(path)
    return sorted(files)


def code_sha256():
    """One hash of the code a task's numbers come from (not git: an uncommitted edit must change the
    key too)."""
    h = hashlib.sha256()
    for path in code_files():
        h.update(f"{path.parent.name}/{path.name}".encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def task_key(argv, inputs, code, env):
    """argv: the task's command line; inputs: {path: sha256}; code: code_sha256(); env: numeric_env()."""
    blob = json.dumps({"argv": list(argv), "inputs": inputs, "code": code, "env": env}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:KEY_DIGITS]


class TaskCache:
    def __init__(self, folder):
        self.folder = Path(folder)

    def entry(self, name, key):
        return self.folder / f"{name}-{key}"

    def has(self, name, key):
        return (self.entry(name, key) / "task.json").is_file()

    def record(self, name, key):
        return json.loads((self.entry(name, key) / "task.json").read_text())

    def store(self, name, key, record, files, log):
        """record: JSON-able; files: {relative path: bytes}. Whole or not at all."""
        final = self.entry(name, key)
        tmp = self.folder / f".tmp-{name}-{key}-{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        for rel, data in files.items():
            path = tmp / "files" / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        tmp.mkdir(parents=True, exist_ok=True)
        (tmp / "log.txt").write_text(log)
        (tmp / "task.json").write_text(json.dumps(record, indent=1))
        shutil.rmtree(final, ignore_errors=True)        # an older entry of the same key (never a partial one)
        tmp.rename(final)

    def clean_partial(self):
        """Leftovers of a sweep killed while it stored an entry."""
        for tmp in self.folder.glob(".tmp-*"):
            shutil.rmtree(tmp, ignore_errors=True)

    def materialise(self, name, key, out):
        """Copy the entry's files into out, each through a temporary name."""
        files = self.entry(name, key) / "files"
        for src in sorted(p for p in files.rglob("*") if p.is_file()):
            dst = Path(out) / src.relative_to(files)
            dst.parent.mkdir(parents=True, exist_ok=True)
            tmp = dst.with_name(dst.name + ".tmp")
            shutil.copyfile(src, tmp)
            tmp.replace(dst)
