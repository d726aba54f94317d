"""Results on disk: HDF5 (write, read)."""

from .hdf5 import SCHEMA_VERSION, VARIABLES, read_result, write_result

__all__ = ["SCHEMA_VERSION", "VARIABLES", "read_result", "write_result"]
