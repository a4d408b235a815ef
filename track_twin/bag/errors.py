"""Errors of the bag I/O: one line each, turned into exit code 1 by the CLI."""

from __future__ import annotations

from ..core.errors import InputError

__all__ = ["BagError", "DamagedBagError", "TruncatedBagError", "UnknownTypeError"]


class BagError(InputError):
    """A bag cannot be read or written as asked (missing, not MCAP, bad topic, ...)."""


class TruncatedBagError(BagError):
    """An MCAP file has no summary/footer: its writer did not finish (killed, disk full)."""

    def __init__(self, path: str, detail: str = ""):
        self.path = path
        extra = f" ({detail})" if detail else ""
        super().__init__(
            f"{path} is truncated or was not closed{extra}; "
            f"recover what was written with `python -m track_twin.bag.recover {path}`"
        )


class UnknownTypeError(BagError):
    """A message type's definition cannot be found in any install prefix."""


class DamagedBagError(BagError):
    """An MCAP file has chunks that fail their CRC or structure check (bit rot, a bad copy).

    ``damaged`` lists the :class:`~track_twin.bag.integrity.ChunkDamage` records, ``lost`` is
    the number of messages they held (None when no index tells).
    """

    def __init__(self, path: str, summary: str, damaged: list | None = None, lost: int | None = None):
        self.path = path
        self.damaged = list(damaged or [])
        self.lost = lost
        super().__init__(
            f"{path}: {summary}; read the intact chunks with --skip-damaged, or copy them into a "
            f"new bag with `python -m track_twin.bag.recover {path}`"
        )
