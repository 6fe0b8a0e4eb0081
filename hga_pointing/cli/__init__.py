"""Command-line tools (console scripts): campaign, reduce, bag, monitor, report, plan."""

from __future__ import annotations

import gc
from collections.abc import Callable


def frozen_at_exit(main: Callable[[], int]) -> int:
    """``main()``, then every object alive frozen out of the interpreter's last collection.

    That collection walks the heap the imports made (scipy's, matplotlib's)
    for nothing just before the process ends: measured in paired runs, 0.2-0.3 s
    of ``hga-reduce``'s wall time and 0.5 s of ``hga-report``'s.  Executables
    only: a test that calls a tool's ``main`` in its own process keeps its
    collector as it was.
    """
    code = main()
    gc.freeze()
    return code
