"""`python -m MODULE ARGS` and `python SCRIPT ARGS`, many of them, each in a child forked from one
Python that has already imported the heavy third-party libraries (torch, scipy, matplotlib, rclpy).

The command-line tests start some hundred commands that only parse their arguments and stop;
each fresh interpreter spends seconds importing torch and scipy before it gets there. Here the
project's own code still runs from the start in every child (run as __main__ by runpy, nothing
of the project is imported beforehand), with its own stdout, stderr and exit status; only the
libraries' import time is shared.

Protocol: a JSON list of {"argv": [...]} on stdin (argv as after `python`: ['-m', MODULE, ...]
or [SCRIPT, ...]); a JSON list of {"returncode", "stdout", "stderr"} on stdout, in order.
"""
from __future__ import annotations

import json
import os
import runpy
import sys
import tempfile
import time
import traceback

PRELOAD = ('numpy', 'scipy.stats', 'scipy.signal', 'torch', 'matplotlib', 'cv2', 'yaml', 'rclpy', 'tqdm')


def preload() -> None:
    import importlib
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except ImportError:
            pass


def child(argv: list[str], out_fd: int, err_fd: int) -> None:
    """In the forked child: run the command as `python ARGV` would, then leave with its status."""
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.dup2(out_fd, 1)
    os.dup2(err_fd, 2)
    code = 0
    try:
        if argv[0] == '-m':
            sys.argv = [argv[1], *argv[2:]]
            runpy.run_module(argv[1], run_name='__main__', alter_sys=True)
        else:
            sys.argv = list(argv)
            sys.path.insert(0, os.path.dirname(os.path.abspath(argv[0])))
            runpy.run_path(argv[0], run_name='__main__')
    except SystemExit as stop:
        if stop.code is None:
            code = 0
        elif isinstance(stop.code, int):
            code = stop.code
        else:
            print(stop.code, file=sys.stderr)
            code = 1
    except BaseException:  # noqa: BLE001 - what python itself would print
        traceback.print_exc()
        code = 1
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001
            pass
    os._exit(code)


def run_all(commands: list[list[str]], parallel: int, timeout: float) -> list[dict]:
    results: list[dict | None] = [None] * len(commands)
    running: dict[int, tuple[int, float, object, object]] = {}
    pending = list(enumerate(commands))
    while pending or running:
        while pending and len(running) < parallel:
            index, argv = pending.pop(0)
            out, err = tempfile.TemporaryFile(), tempfile.TemporaryFile()
            pid = os.fork()
            if pid == 0:
                child(argv, out.fileno(), err.fileno())
            running[pid] = (index, time.monotonic(), out, err)
        pid, status = os.waitpid(-1, os.WNOHANG)
        if pid == 0:
            for pid, (index, started, _, _) in list(running.items()):
                if time.monotonic() - started > timeout:
                    os.kill(pid, 9)
            time.sleep(0.02)
            continue
        index, _, out, err = running.pop(pid)
        out.seek(0)
        err.seek(0)
        results[index] = {'returncode': os.waitstatus_to_exitcode(status),
                          'stdout': out.read().decode(errors='replace'),
                          'stderr': err.read().decode(errors='replace')}
    return results


def main() -> int:
    commands = [c['argv'] for c in json.load(sys.stdin)]
    preload()
    parallel = int(os.environ.get('PRELOADED_PARALLEL', os.cpu_count() or 2))
    results = run_all(commands, max(1, parallel), float(os.environ.get('PRELOADED_TIMEOUT_S', 90)))
    sys.stdout.write(json.dumps(results))
    return 0


if __name__ == '__main__':
    sys.exit(main())
