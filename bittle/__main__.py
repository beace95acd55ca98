"""``python -m bittle replay <best.yaml> --port P`` | ``pose balance|rest --port P`` (see bittle/cli.py)."""

from bittle.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
