"""Flow data: the dataset contract, the built-in Navier–Stokes source, ERA5 files."""

from romexp.data.contract import FlowData, FlowSource, segments, validate_dataset

__all__ = ["FlowData", "FlowSource", "segments", "validate_dataset"]
