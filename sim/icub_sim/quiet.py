"""PyBullet prints a banner ("pybullet build time: ...") when imported and "argv[0]=" when a
client connects, from C, straight to file descriptors 1 and 2. Node logs and CLI output should
open with what the program says, so both happen here with those descriptors on /dev/null."""
from __future__ import annotations

import contextlib
import ctypes
import os
import sys

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def c_output_silenced(descriptors=(1, 2)):
    """The descriptors go to /dev/null inside; C's buffered output is flushed before they
    come back. Only around calls whose output is known chatter: errors raise exceptions."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(fd) for fd in descriptors]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in descriptors:
            os.dup2(devnull, fd)
        yield
    finally:
        _LIBC.fflush(None)
        for fd, copy in zip(descriptors, saved):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


with c_output_silenced():
    import pybullet  # noqa: E402,F401  (the banner, once per process)
    from pybullet_utils import bullet_client


def direct_client() -> bullet_client.BulletClient:
    """A headless (DIRECT) BulletClient, without PyBullet's connect chatter."""
    with c_output_silenced():
        return bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
