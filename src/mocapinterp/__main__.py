"""``python -m mocapinterp``: the same command line as ``mocapinterp``."""

from .cli import main

if __name__ == "__main__":  # pragma: no cover - exercised through subprocess in the tests
    raise SystemExit(main())
