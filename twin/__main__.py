"""The ``twin`` command (also ``python -m twin``): check the environment, then run :func:`twin.cli.main`."""

from __future__ import annotations

import sys

from . import environment


def main() -> int:
    """Exit code 2 with one line per unusable environment variable; else the command's own exit code."""
    bad = environment.problems()
    if bad:
        for message in bad:
            print(f"twin: error: {message}", file=sys.stderr)
        return 2
    from .cli import main as run

    return run()


if __name__ == "__main__":
    sys.exit(main())
