"""``python -m laxray``: the same as the ``laxray`` command."""

from .cli.main import main

if __name__ == "__main__":
    raise SystemExit(main())
