"""romexp: flow-aware path planning with POD reduced-order models and MPC."""

# The single source of the version: pyproject.toml reads it from here (setuptools dynamic version),
# so the installed distribution's metadata (importlib.metadata.version("romexp")) always agrees.
__version__ = "0.2.0"
