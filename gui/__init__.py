"""The PyVista desktop comparison (gui/ in the source tree)."""
