"""The CLI test helpers under their former name, for tests/test_golden.py only (that file is kept
unchanged, byte for byte); every other test imports ``helpers.cli``."""

from helpers.cli import FAST, is_timing, romexp_cmd, romexp_env

__all__ = ["FAST", "is_timing", "romexp_cmd", "romexp_env"]
