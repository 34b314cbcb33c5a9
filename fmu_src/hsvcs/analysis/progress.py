"""Progress bars: tqdm where it is installed (the ``progress`` extra), else none."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

T = TypeVar("T")


class _Silent:
    """The part of tqdm's interface the package uses, doing nothing."""

    def __init__(self, iterable: Iterable[Any], **_: Any) -> None:
        self._it = iterable

    def __iter__(self) -> Iterator[Any]:
        return iter(self._it)

    def set_postfix_str(self, text: str) -> None:
        """Ignored."""


def progress_bar(iterable: Iterable[T], *, disable: bool = False, **kwargs: Any) -> Any:
    """``tqdm(iterable, **kwargs)``, or a silent iterator when disabled or tqdm is missing."""
    if not disable:
        try:
            from tqdm import tqdm
        except ImportError:
            pass
        else:
            return tqdm(iterable, **kwargs)
    return _Silent(iterable)
