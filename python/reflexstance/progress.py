"""Progress of long work (sweeps, batches of runs, fits) with tqdm, on stderr.

Every function that takes `progress` reads it the same way:

* `None` (the default): a bar when stderr is a terminal, nothing when it is a pipe, a file
  or a notebook's captured stream, so piped output and logs stay clean. Without tqdm
  installed, nothing.
* `True`: a bar whatever stderr is (tqdm needed: `pip install 'reflexstance[progress]'`).
* `False`: never a bar.

Nothing is printed to stdout, so `python -m reflexstance.sweep ... > table.csv` or a
notebook's output cells hold only the results.
"""
from __future__ import annotations

import os
import sys
from typing import Iterable, Iterator, TypeVar

T = TypeVar("T")


class _Silent:
    """What `bar` returns when no bar is shown: the calls of a tqdm bar, doing nothing."""

    n = 0

    def update(self, n: int = 1) -> None:
        self.n += n

    def set_postfix_str(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _tqdm(required: bool):
    try:
        from tqdm import tqdm
    except ImportError as error:
        if required:
            raise ImportError("progress=True needs tqdm: pip install 'reflexstance[progress]' (or pip install tqdm)") \
                from error
        return None
    return tqdm


def shown(progress: bool | None) -> bool:
    """Whether `progress` asks for a bar here and now (see the module's doc)."""
    if progress is None:
        return _tqdm(False) is not None and _isatty(sys.stderr)
    if progress:
        _tqdm(True)
    return bool(progress)


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed, or an object without it
        return False


def bar(total: int, progress: bool | None, desc: str, unit: str = "run"):
    """A tqdm bar of `total` steps on stderr, or a silent stand-in with the same calls."""
    if not shown(progress):
        return _Silent()
    tqdm = _tqdm(True)
    # A terminal that reports no size (a bare pty) would get an empty bar: 80 x 24 then.
    sized = _columns(sys.stderr) > 0
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=sized, ncols=None if sized else 80,
                nrows=None if sized else 24, leave=True)


def _columns(stream) -> int:
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):
        return 0


def track(items: Iterable[T], total: int, progress: bool | None, desc: str, unit: str = "run") -> Iterator[T]:
    """Yields `items`, advancing a bar by one for each."""
    with bar(total, progress, desc, unit) as b:
        for item in items:
            yield item
            b.update(1)
