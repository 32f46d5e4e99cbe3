"""The one check every stage's parameter dataclass runs in ``__post_init__``."""

from __future__ import annotations

from collections.abc import Iterable


def require(owner: str, checks: Iterable[tuple[bool, str]]) -> None:
    """Raise ValueError("owner: message") for the first (ok, message) pair that is not ok. The
    config loader reports it with the TOML file and section (``casnav.config``)."""
    for ok, msg in checks:
        if not ok:
            raise ValueError(f"{owner}: {msg}")
