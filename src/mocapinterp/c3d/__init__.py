"""The C3D format: header, parameters, number encodings, reader and writer."""

from ._errors import C3DError
from ._params import Group, Parameter, ParameterTree
from ._reader import read, read_info
from ._writer import atomic_write_bytes, write

__all__ = ["C3DError", "Group", "Parameter", "ParameterTree", "atomic_write_bytes", "read",
           "read_info", "write"]
