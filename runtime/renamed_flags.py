"""Flags that were renamed or removed: a command line that names an old one is told why.

tyro alone would answer "unrecognized option"; a user who typed a flag the docs once gave should
hear what it is called now, or why it is no longer needed. Each command keeps its own tables of
old → new flags and of removed flags → the reason.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence

__all__ = ["refuse_renamed_flags"]

USAGE_ERROR = 2
"""The exit status of a command line error (argparse's and tyro's)."""


def _old_name(arg: str, renamed: Mapping[str, str]) -> tuple[str, str] | None:
    """(old, new) when `arg` is an old flag, as `--old`, `--old=VALUE` or `--no-old`."""
    flag = arg.split("=", 1)[0]
    for old, new in renamed.items():
        if flag == old:
            return old, new
        if flag == "--no-" + old.removeprefix("--"):
            return flag, "--no-" + new.removeprefix("--")
    return None


def refuse_renamed_flags(
    prog: str,
    renamed: Mapping[str, str],
    argv: Sequence[str] | None,
    removed: Mapping[str, str] | None = None,
) -> None:
    """Exits with a usage error naming the new flag if `argv` (default: sys.argv) uses an old one.

    Args:
        prog: The command, for the message (e.g. `becca run`).
        renamed: Old flag → new flag, both with their leading `--`.
        argv: The arguments after the command; None: the process's own.
        removed: Flag that is gone → why it is not needed (e.g. what is the default now).
    """
    for arg in sys.argv[1:] if argv is None else argv:
        if arg == "--":
            return
        hit = _old_name(arg, renamed)
        if hit is not None:
            old, new = hit
            print(f"{prog}: error: {old} was renamed: it is {new} now", file=sys.stderr)
            sys.exit(USAGE_ERROR)
        flag = arg.split("=", 1)[0]
        positive = "--" + flag.removeprefix("--no-") if flag.startswith("--no-") else flag
        if removed and positive in removed:
            print(f"{prog}: error: {flag} was removed: {removed[positive]}", file=sys.stderr)
            sys.exit(USAGE_ERROR)
