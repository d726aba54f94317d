"""mdcwarp: human motion reconstruction by direct marker control, batched in Warp."""

__version__ = "0.1.0"
