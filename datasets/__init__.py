"""clrender's bundled scenes, installed as the package clrender.datasets: the quick-start scene,
the bench scenes (bench/), the hard cases (hardcases/) and their meshes.  generate.py writes them."""
