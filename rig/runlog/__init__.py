"""The run folder: everything a run leaves behind, written as it goes so a crash loses nothing done."""

from .folder import RunFolder, StopReason
from .samples import SampleWriter, read_samples

__all__ = ["RunFolder", "SampleWriter", "StopReason", "read_samples"]
