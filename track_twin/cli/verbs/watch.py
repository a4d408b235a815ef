"""``track-twin watch``: a live, redrawing terminal view of a running twin."""

from __future__ import annotations

import argparse
import os

from ...core.errors import ConfigError

HELP = "watch a running twin live in the terminal (iteration, settlement, quality, node health, rates)"
DESCRIPTION = (
    "Join the ROS 2 graph of a running twin (or a replayed bag) on the current domain "
    "(ROS_DOMAIN_ID, or --domain) and show, redrawn: iteration, N, settlement max/mean, the "
    "EN 13848 class per segment as a coloured bar, cycles and date to the intervention limit, "
    "each node's health from /diagnostics, message rates, the last warnings. q quits. When "
    "stdout is not a terminal, prints one plain line per iteration and warning and ends with the "
    "loop. Works over SSH (curses)."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--domain", type=int, default=None, metavar="ID",
                        help="ROS_DOMAIN_ID of the twin (default: $ROS_DOMAIN_ID, else 0); `track-twin run` "
                        "prints the one it uses")
    parser.add_argument("--namespace", default="", metavar="NS", help="namespace of the twin's topics (default: none)")
    parser.add_argument("--refresh", type=float, default=0.25, metavar="S", help="redraw period (default 0.25 s)")
    parser.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds (default: q, "
                        "or the loop's end when not a terminal)")


def run(args: argparse.Namespace) -> int:
    if args.domain is not None:
        domain = args.domain
    else:
        text = os.environ.get("ROS_DOMAIN_ID", "").strip() or "0"
        try:
            domain = int(text)
        except ValueError:
            raise ConfigError(f"ROS_DOMAIN_ID must be an integer, got {text!r}") from None
    if not 0 <= domain <= 232:
        raise ConfigError(f"`--domain` must be 0-232, got {domain}")
    if args.refresh <= 0:
        raise ConfigError(f"`--refresh` must be > 0 s, got {args.refresh:g}")
    if args.duration is not None and args.duration <= 0:
        raise ConfigError(f"`--duration` must be > 0 s, got {args.duration:g}")
    from ...live.watch import watch

    return watch(domain, namespace=args.namespace, refresh_s=args.refresh, duration_s=args.duration)


__all__ = ["HELP", "add_arguments", "run"]
