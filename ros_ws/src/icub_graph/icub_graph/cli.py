"""Command-line manners of the harness's tools: a bad argument or a missing file is one line
naming the problem, on stderr, with exit status 2; never a traceback."""
from __future__ import annotations

import argparse
import subprocess
import sys

USAGE_ERROR = 2


class UsageError(Exception):
    """A bad argument or a missing input file; the text names it."""


class Parser(argparse.ArgumentParser):
    """argparse whose errors are one line: `prog: what is wrong (see --help)`."""

    def error(self, message: str):
        fail(f'{message} (see --help)', self.prog)


def fail(message: str, prog: str) -> None:
    print(f'{prog}: {message}', file=sys.stderr)
    raise SystemExit(USAGE_ERROR)


def guarded(main, prog: str):
    """`main` with UsageError turned into its one line and exit status 2."""
    def run(argv=None) -> int:
        try:
            return main(argv)
        except UsageError as err:
            fail(str(err), prog)
        except subprocess.CalledProcessError as err:   # a step it ran (training, a data set) failed
            print(f'{prog}: {" ".join(map(str, err.cmd))} failed (status {err.returncode})', file=sys.stderr)
            return 1
    return run
