"""Flow data: the dataset contract, the built-in Navier–Stokes source, ERA5 files (the role a
source plays is ``romexp.interfaces.FlowSource``)."""

from romexp.data.contract import FlowData, segments, validate_dataset

__all__ = ["FlowData", "segments", "validate_dataset"]
