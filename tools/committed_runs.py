"""The runs the main job publishes: those committed to git, one folder per line.

    python tools/committed_runs.py cassettes transcribed     (from the repository root)

Prints every run folder (a folder holding run.json) under the given folders whose run.json is
tracked by git, and says on stderr, one line each, which runs it skipped: a local run (a
recording made by following the README, say, must not reach the published site by accident)
and an unfinished recording (committed part by part while it is recorded, as `verify cassettes`
skips it). Outside a git checkout (an unpacked release) every finished run folder is printed.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def tracked(paths: list[str]) -> set[str] | None:
    """The tracked files under `paths`, or None when this is not a git checkout."""
    try:
        done = subprocess.run(["git", "ls-files", "-z", "--", *paths], capture_output=True,
                              check=False)
    except OSError:
        return None
    if done.returncode != 0:
        return None
    return {p for p in done.stdout.decode("utf-8", "surrogateescape").split("\0") if p}


def main(argv: list[str]) -> int:
    from benchmark.recording.replay import unfinished_note

    if not argv:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    files = tracked(argv)
    for top in argv:
        root = Path(top)
        if not root.is_dir():
            continue
        for folder in sorted(d for d in root.iterdir() if (d / "run.json").is_file()):
            if files is None or (folder / "run.json").as_posix() in files:
                note = unfinished_note(folder)
                if note:
                    print(f"skipped {folder.as_posix()}: {note}", file=sys.stderr)
                else:
                    print(folder.as_posix())
            else:
                print(f"skipped {folder.as_posix()}: not committed to git (a local run; commit "
                      "it to publish it)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
