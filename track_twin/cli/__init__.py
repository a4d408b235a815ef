"""The ``track-twin`` command line: one verb per module in :mod:`track_twin.cli.verbs`.

Each verb module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
Errors raised on purpose (:class:`~track_twin.core.errors.TrackTwinError`) and bad command
lines end in one line on stderr and exit code 1, never a traceback; so do an operating-system
error (disk full, permission denied) and running out of memory.  A plausibility warning (a
legal value that is most likely a unit mistake) is one ``warning:`` line on stderr, or, with
the global ``--strict``, an error (exit 1).  A closed stdout (``track-twin info BAG | head -1``)
ends the command quietly with exit code 141 (128 + SIGPIPE, what the shell reports for a
command killed by a broken pipe).

May import every other layer (it is the top); a verb imports ROS only inside ``run`` so that
``--help`` and the offline verbs work without a ROS installation.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
import warnings

from .. import __version__
from ..core.errors import TrackTwinError
from ..core.limits import PlausibilityWarning
from . import verbs as _verbs_pkg

PROG = "track-twin"
#: Exit code after a closed stdout (128 + SIGPIPE).
EXIT_BROKEN_PIPE = 141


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


def _verb_of(words: list[str]) -> str | None:
    """The verb of a command line: its first word that is not a global option (``--strict``)."""
    for w in words:
        if w == "--strict":
            continue
        return w if w in _verb_names() else None
    return None


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole command line, or with ``only`` just that verb: a command imports only its
    own verb module (the verbs' imports cost up to 0.3 s of start-up for every command)."""
    parser = _Parser(
        prog=PROG,
        description="Digital twin of a ballasted high-speed track section: vehicle/track "
        "dynamics, irregularity quality (EN 13848) and ballast settlement. SI units throughout.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--strict", action="store_true",
                        help="refuse values that are legal but most likely a unit mistake "
                        "(levels in mm read as m, 100 000 km/h) instead of warning")
    sub = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    for name, module in _verb_modules(only):
        p = sub.add_parser(name, help=module.HELP, description=getattr(module, "DESCRIPTION", module.HELP))
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def _warning_printer(verb: str):
    """``warnings.showwarning`` for the CLI: a plausibility warning is one line, once."""
    seen: set[str] = set()
    default = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, PlausibilityWarning):
            return default(message, category, filename, lineno, file, line)
        text = str(message)
        if text not in seen:
            seen.add(text)
            sys.stderr.write(f"{PROG} {verb}: warning: {text} (refused with --strict)\n")

    return show


def _quiet_stdout() -> None:
    # the reader went away: what is still buffered must not raise again at exit
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


#: Library settings a verb takes as a command-line option: the library's errors name the setting
#: (a config key or an argument), and the CLI adds the option that sets it, when the verb has it.
FLAG_OF = {
    "`measured.file`": "--irregularity", "`measured.from_km`": "--from-km", "`measured.to_km`": "--to-km",
    "`measured.band_m`": "--band-m", "`search_m`": "--search-m", "`realisations`": "--realisations",
    "`speeds_kmh`": "--speeds-kmh",
}


def with_flags(text: str, options: set[str]) -> str:
    """An error message with the command-line option of each setting it names that the verb
    has (``options``: its option strings): "`measured.band_m` (--band-m) must be ..."."""
    for key, flag in FLAG_OF.items():
        if flag in options and key in text:
            text = text.replace(key, f"{key} ({flag})")
    return text


def _options_of(parser: argparse.ArgumentParser, verb: str) -> set[str]:
    for action in parser._actions:  # argparse keeps its subparsers there, and only there
        if isinstance(action, argparse._SubParsersAction) and verb in action.choices:
            return set(action.choices[verb]._option_string_actions)
    return set()


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_verb_of(words))
    try:
        args = parser.parse_args(words)
        if not getattr(args, "_run", None):
            parser.print_help()
            return 1
    except BrokenPipeError:  # --help into a closed pipe
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    verb = args.verb
    with warnings.catch_warnings():
        if args.strict:
            warnings.simplefilter("error", PlausibilityWarning)
        else:
            warnings.simplefilter("always", PlausibilityWarning)
            warnings.showwarning = _warning_printer(verb)
        try:
            code = int(args._run(args) or 0)
            sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
            return code
        except BrokenPipeError:
            _quiet_stdout()
            return EXIT_BROKEN_PIPE
        except TrackTwinError as exc:
            sys.stderr.write(f"{PROG} {verb}: error: {with_flags(str(exc), _options_of(parser, verb))}\n")
            return 1
        except PlausibilityWarning as exc:
            sys.stderr.write(f"{PROG} {verb}: error: {exc} (--strict)\n")
            return 1
        except KeyboardInterrupt:
            sys.stderr.write(f"{PROG} {verb}: interrupted\n")
            return 130
        except MemoryError:
            sys.stderr.write(f"{PROG} {verb}: error: out of memory (reduce the problem size)\n")
            return 1
        except OSError as exc:
            # the checks before the computation catch the usual cases; this is the last line
            # of defence (disk full, a file removed meanwhile)
            where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
            sys.stderr.write(f"{PROG} {verb}: error:{where}: {exc.strerror or exc}\n")
            return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
