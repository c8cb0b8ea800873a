"""``python -m laxray``: the ``laxray`` command."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the package loads: one line, as for the command
    print("laxray: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

if __name__ == "__main__":
    raise SystemExit(main())
