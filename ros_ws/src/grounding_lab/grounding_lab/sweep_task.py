"""One sweep task as it runs on a worker: a module's main(argv) in a scratch folder, its output
files handed back to the driver as bytes (so the nodes of a cluster need no shared disk).

The scratch folder looks like the driver's working directory: its entries link to the
checkout's (data/, config/, ...), except the output folder, which is empty and the task's own.
So every path a result records (the data set, the run folder) is the string it would be in a
run on one machine, whichever node ran the task.
"""
import contextlib
import importlib
import io
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

from . import task_cache

OUT = "{out}"      # stands for the task's output folder in its argv (OUT/runs/x: a folder in it)


class NodeMismatch(RuntimeError):
    """This node's checkout is not the driver's: its result would not be the sweep's."""


def output_folder(out):
    """The task's output folder inside the scratch: the driver's own string when it is relative
    (results, runs/quick), else one fixed name (an absolute folder is a temporary one anyway)."""
    p = Path(out)
    return p if not p.is_absolute() and ".." not in p.parts else Path("sweep-out")


def scratch_like(root, out_rel):
    """A temporary folder whose entries link to root's, with out_rel a fresh empty folder (its
    parents real folders whose other entries link to root's too)."""
    scratch = Path(tempfile.mkdtemp(prefix="grounding-task-"))
    here, src = scratch, Path(root)
    for part in out_rel.parts:
        if src.is_dir():
            for entry in src.iterdir():
                if entry.name != part:
                    (here / entry.name).symlink_to(entry)
        here, src = here / part, src / part
        here.mkdir()
    return scratch


def execute(module, argv, out, root, expect, given=None):
    """Run module.main(argv) with OUT replaced by the task's output folder, holding `given` (files of
    the tasks it comes after, {relative path: bytes}); -> the record, the files written there
    ({relative path: bytes}) and the task's printed log."""
    t0 = time.perf_counter()
    if not Path(root).is_dir():
        raise NodeMismatch(f"{platform.node()}: no checkout at {root} (every node runs the same checkout, same path)")
    got = {"code": task_cache.code_sha256(), "env": task_cache.numeric_env(),
           "inputs": {p: task_cache.file_sha256(Path(root) / p) for p in expect["inputs"]}}
    for what in ("code", "env", "inputs"):
        if got[what] != expect[what]:
            raise NodeMismatch(f"{platform.node()}: its {what} differs from the driver's (another checkout or "
                               "setup, or the code was edited since the sweep began)")
    out_rel = output_folder(out)
    scratch = scratch_like(root, out_rel)
    for rel, data in (given or {}).items():
        (scratch / out_rel / rel).parent.mkdir(parents=True, exist_ok=True)
        (scratch / out_rel / rel).write_bytes(data)
    log = io.StringIO()
    cwd = os.getcwd()
    try:
        os.chdir(scratch)
        t_main = time.perf_counter()
        with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            status = importlib.import_module(module).main([a.replace(OUT, str(out_rel)) for a in argv])
        main_seconds = time.perf_counter() - t_main
        if status:
            raise RuntimeError(f"{module} exited {status}:\n{log.getvalue()[-2000:]}")
        folder = scratch / out_rel
        files = {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}
    finally:
        os.chdir(cwd)
        shutil.rmtree(scratch, ignore_errors=True)
    import ray
    ctx = ray.get_runtime_context()
    record = {"node": ray.util.get_node_ip_address(), "node_id": ctx.get_node_id()[:8], "host": platform.node(),
              "pid": os.getpid(), "seconds": round(time.perf_counter() - t0, 3), "main_seconds": round(main_seconds, 3)}
    return record, files, log.getvalue()
