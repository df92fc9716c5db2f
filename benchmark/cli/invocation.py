"""The command line this process was started with, to print the exact command that continues it.

`main` records its arguments here; `resume_command` gives them back as one shell line, with
`--resume` added, for a recording that stopped (Ctrl-C, lost server, --max-calls).
"""

from __future__ import annotations

import shlex

_args: list[str] = []


def set_args(args: list[str]) -> None:
    global _args
    _args = list(args)


def resume_command() -> str:
    """`hintbench <the same arguments> --resume`, quoted for a POSIX shell."""
    args = [a for a in _args if a != "--dry-run"]
    if "--resume" not in args:
        args.append("--resume")
    return shlex.join(["hintbench", *args])
