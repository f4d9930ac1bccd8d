"""The PyVista side: scenes from and to a plotter (convert), VTK's genuine Gouraud (gouraud), and
the side-by-side comparison image (compare).  Importing this package does not import PyVista."""
