"""Flow data: the dataset contract, the built-in Navier–Stokes source, ERA5 files."""

from romexp.data.contract import FlowData, segments, validate_dataset
from romexp.interfaces import FlowSource

__all__ = ["FlowData", "FlowSource", "segments", "validate_dataset"]
