"""Helpers shared by the tests (imported as ``helpers.<module>``; ``tests/`` is on sys.path through
its conftest.py). No test module imports another test module."""
