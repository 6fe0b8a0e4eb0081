"""The ROS 2 shell: one module per executable, each a thin rclpy node over the pure core.

Importing this package makes SIGINT stop the process even when it was started with SIGINT
ignored (:func:`hga_pointing.ros_env.stop_on_sigint`): a node executable imports it before
rclpy and numpy, whose imports take seconds in which a stop must not be lost.  A node stopped
in those seconds says so in one line instead of a KeyboardInterrupt traceback (it still exits
by SIGINT, as Python does).
"""

import os
import signal
import sys

from hga_pointing.ros_env import stop_on_sigint


def _interrupted(exc: BaseException | None) -> bool:
    """A KeyboardInterrupt, or an exception it caused (a SIGINT inside an extension
    module's initialisation comes out as that module's ImportError)."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _stopped_while_importing(exc_type, exc, tb):  # type: ignore[no-untyped-def]
    if _interrupted(exc):
        print(f"[{sys.argv[0].rsplit('/', 1)[-1]}] stopped while starting", file=sys.stderr, flush=True)
        if not isinstance(exc, KeyboardInterrupt):
            # Python exits by SIGINT for a KeyboardInterrupt only: do so for the wrapped one too.
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGINT)
        return
    sys.__excepthook__(exc_type, exc, tb)


if sys.excepthook is sys.__excepthook__:  # an excepthook someone installed is left alone
    sys.excepthook = _stopped_while_importing
stop_on_sigint()
