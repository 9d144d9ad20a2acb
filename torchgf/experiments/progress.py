"""Progress of a long loop that does not flood a log: a tqdm bar on a terminal, a few plain lines elsewhere.

    from torchgf.experiments.progress import progress
    for epoch in progress(range(first, epochs), desc="frame_transform: epochs", initial=first, total=epochs):
        ...

On a terminal (stderr is a TTY) it is tqdm's bar, redrawn in place. When stderr is a file or a
pipe (a cluster job, a CI log, a sweep's worker), a bar would write a carriage-return line per
update; instead one plain log line is written about every ``every_s`` seconds (and at the end),
through the ``torchgf`` logger, so a log holds tens of lines, not thousands.
"""

from __future__ import annotations

import logging
import sys
import time
from typing import Iterable, Iterator, TypeVar

T = TypeVar("T")
log = logging.getLogger("torchgf")


def _is_terminal() -> bool:
    stream = sys.stderr
    return bool(getattr(stream, "isatty", None)) and stream.isatty()


def progress(iterable: Iterable[T], *, desc: str, total: int | None = None, initial: int = 0,
             every_s: float = 30.0, enabled: bool = True) -> Iterator[T]:
    """Yield ``iterable``'s items, showing progress (see the module docstring).

    Args:
        iterable: the loop's items.
        desc: what is counted, e.g. ``"frame_transform: epochs"``.
        total: the count at the end (default ``initial + len(iterable)`` where it has a length).
        initial: the count already done (a resumed loop).
        every_s: seconds between plain log lines when stderr is not a terminal (30 s keeps a
            multi-hour run's log to a few hundred lines).
        enabled: False shows nothing (e.g. an experiment's ``progress: false`` setting).
    """
    if total is None and hasattr(iterable, "__len__"):
        total = initial + len(iterable)  # type: ignore[arg-type]
    if not enabled:
        yield from iterable
        return
    if _is_terminal():
        from tqdm import tqdm

        yield from tqdm(iterable, desc=desc, total=total, initial=initial, leave=False)
        return
    of = f"/{total}" if total is not None else ""
    start = last = time.monotonic()
    count = initial
    for item in iterable:
        yield item
        count += 1
        now = time.monotonic()
        if now - last >= every_s:
            log.info("%s: %d%s (%.0f s)", desc, count, of, now - start)
            last = now
    log.info("%s: %d%s done (%.1f s)", desc, count, of, time.monotonic() - start)
