"""Independent float64 numpy reference of every formula and every render mode: the oracle the
OpenCL kernels are tested against, written from docs/method.md and docs/design.md, not from the
kernels.  ``core`` holds the formulas, the camera, the geometry and the render modes;
``neighbours`` the ``edges = "neighbours"`` policy, built on core's helpers.
"""
from clrender.oracle.core import (
    PLASTIC, signed_barycentrics, containing_faces, surface_data, side_length_barycentrics, spherical_midpoint,
    linear_normal,
    quadratic_normal, enlarge_triangle, extrapolate_normals, shade, camera_frame, clipping_range,
    window_rays, sample_rays, view_vectors, sample_offsets, concentric_disk, footprint_pilot,
    PILOT_RADII, FlatGeometry, flatten_scene, nearest_hits, footprint_jacobian, footprint_samples,
    render_flat, render_gouraud, render_phong, render_quadratic, render_supersample, render_footprint,
    render_reference, _centre_hits, _normalize, _plane_points, _raw_rays, _window_coords,
)
from clrender.oracle.neighbours import edge_neighbours, render_neighbours, watertight_hits
from clrender.oracle.core import __all__ as _core_all

__all__ = [*_core_all, "edge_neighbours", "render_neighbours", "watertight_hits"]
