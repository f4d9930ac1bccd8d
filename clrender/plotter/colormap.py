"""Colour from data as VTK maps it: the mapping lives in :mod:`clrender.datacolors` (below the
scene-file reader, which maps a mesh file's scalars too); this module keeps its old names."""
from __future__ import annotations

from clrender.datacolors import MappedColors, lookup_table_colors, map_scalars

__all__ = ["MappedColors", "lookup_table_colors", "map_scalars"]
