"""The ``track-twin`` command line: one verb per module in :mod:`track_twin.cli.verbs`.

Each verb module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
Errors raised on purpose (:class:`~track_twin.core.errors.TrackTwinError`) and bad command
lines end in one line on stderr and exit code 1, never a traceback.

May import every other layer (it is the top); a verb imports ROS only inside ``run`` so that
``--help`` and the offline verbs work without a ROS installation.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from .. import __version__
from ..core.errors import TrackTwinError
from . import verbs as _verbs_pkg

PROG = "track-twin"


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit code 1 (the project's bad-input contract)."""

    def error(self, message: str):  # noqa: D401 - argparse API
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(1)


def _verb_modules(only: str | None = None):
    for info in sorted(pkgutil.iter_modules(_verbs_pkg.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        name = info.name.replace("_", "-")
        if only is not None and name != only:
            continue
        yield name, importlib.import_module(f"{_verbs_pkg.__name__}.{info.name}")


def _verb_names() -> set[str]:
    return {i.name.replace("_", "-") for i in pkgutil.iter_modules(_verbs_pkg.__path__) if not i.name.startswith("_")}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole command line, or with ``only`` just that verb: a command imports only its
    own verb module (the verbs' imports cost up to 0.3 s of start-up for every command)."""
    parser = _Parser(
        prog=PROG,
        description="Digital twin of a ballasted high-speed track section: vehicle/track "
        "dynamics, irregularity quality (EN 13848) and ballast settlement. SI units throughout.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    for name, module in _verb_modules(only):
        p = sub.add_parser(name, help=module.HELP, description=getattr(module, "DESCRIPTION", module.HELP))
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else list(argv)
    verb = words[0] if words and words[0] in _verb_names() else None
    parser = build_parser(verb)
    args = parser.parse_args(words)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 1
    try:
        return int(args._run(args) or 0)
    except TrackTwinError as exc:
        sys.stderr.write(f"{PROG} {args.verb}: error: {exc}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG} {args.verb}: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
