"""Log times as text: ISO 8601 in UTC with milliseconds, as the bag tools print them."""

from __future__ import annotations

import datetime as dt

__all__ = ["iso_ns"]


def iso_ns(ns: int) -> str:
    """``ns`` nanoseconds since the Unix epoch as ``2026-12-13T20:41:53.847+00:00``."""
    return dt.datetime.fromtimestamp(ns / 1e9, tz=dt.timezone.utc).isoformat(timespec="milliseconds")
