"""Key-expression matching with Zenoh's `*` (one chunk) and `**` (any chunks) wildcards."""

from __future__ import annotations

from functools import lru_cache


def _match(a: tuple[str, ...], b: tuple[str, ...]) -> bool:
    if not a:
        return not b or all(c == "**" for c in b)
    if not b:
        return all(c == "**" for c in a)
    if a[0] == "**":
        return _match(a[1:], b) or _match(a, b[1:])
    if b[0] == "**":
        return _match(a, b[1:]) or _match(a[1:], b)
    if a[0] == "*" or b[0] == "*" or a[0] == b[0]:
        return _match(a[1:], b[1:])
    return False


@lru_cache(maxsize=4096)
def intersects(a: str, b: str) -> bool:
    """True if some concrete key matches both key expressions."""
    return _match(tuple(a.split("/")), tuple(b.split("/")))
