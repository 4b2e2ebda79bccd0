"""PyBullet, imported without its build-time banner.

``import pybullet`` writes "pybullet build time: ..." to the process's stderr, without a
newline, from C: it lands in the middle of the next line of every command, log and progress
line.  The first import here points file descriptor 2 at /dev/null for its duration.
"""

from __future__ import annotations

import os
import sys


def _import_quietly():  # noqa: ANN202 - returns the pybullet module
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no real stderr: nothing to protect
        import pybullet

        return pybullet
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


pb = _import_quietly()


def connect_direct() -> int:
    """A new PyBullet physics client without a GUI; its id.

    ``pybullet.connect`` returns -1 instead of raising when no client can be made (the process
    is out of memory or file descriptors, or hit PyBullet's limit of clients), and every later
    call then fails with the unhelpful "Not connected to physics server".  Raise here instead.
    """
    cid = pb.connect(pb.DIRECT)
    if cid < 0:
        raise RuntimeError("PyBullet could not create a physics client (out of memory or of client "
                           "slots?); close other Worlds or run fewer workers")
    return cid
