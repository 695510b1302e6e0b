"""romexp: flow-aware path planning with POD reduced-order models and MPC."""

__version__ = "0.1.0"
