"""PyVista front-end: scenes from a plotter and plotters from a scene.

:func:`from_plotter` reads what a PyVista plotter (or any vtkRenderer) shows
into a :class:`~clrender.scene.Scene`, so a user's PyVista script gets a
clrender render of exactly that view; :func:`to_plotter` goes the other way
for scene files.  Scenes from a plotter use VTK's lighting model
(``scene.lighting_model = "vtk"``, kernels/lighting.h ``VTK_LIGHTING``), which
is what lets clrender's ``phong`` render equal VTK's (tests/test_vtk_crosscheck.py).

What is read, and how it maps (docs/design.md, "Matching VTK"):

* Every visible vtkActor with a surface representation: its dataset's polygons
  (fan-triangulated from the first vertex, as VTK's OpenGL mapper draws them)
  and triangle strips (VTK's alternating order), moved by the actor's matrix.
* Normals: the mapper uses the point normals (``point_data`` active normals)
  unless the property's interpolation is flat.  Without them (or when flat)
  VTK's shader takes face normals from screen derivatives, facing the viewer:
  here every triangle then gets its own three vertices carrying its face
  normal, which renders the same facets in every clrender mode.
* Property: colour C = the diffuse colour, ka = ambient, kd = diffuse,
  ks = specular, n = specular power.  VTK's ambient and specular colours are
  taken to equal C (what ``vtkProperty::SetColor`` and PyVista's ``color=`` set);
  a different one is reported by a :class:`PlotterWarning`.
* Lights: after ``UpdateLightsGeometryToFollowCamera`` every switched-on light
  in its current world placement (light kit and camera lights included):
  colour = diffuse colour, intensity; positional lights become ``"point"``
  lights with their attenuation and spot cone, headlights stay headlights.
  Camera lights (the light kit's) stay camera lights (``Light.camera_light``,
  in VTK's camera-light coordinates), so they turn with the camera in clrender
  too, and :func:`to_plotter` gives them back to VTK as camera lights.  Switched-off
  lights are left out (in VTK a switched-off positional light still selects
  its positional shader, which differs only for a lone headlight).
  ``scene.ambient`` is 1 (VTK's ambient term is ka C, no light colour).
* Camera: position, focal point, view-up, vertical view angle, parallel
  projection and scale, clipping range; the renderer's size and background.
"""
from __future__ import annotations

import warnings
from contextlib import contextmanager
from dataclasses import replace
from typing import Optional

import numpy as np

from clrender.camera import clipping_range
from clrender.datacolors import ColorKeyError, MappedColors, file_array
from clrender.errors import SceneError
from clrender.mesh import Mesh
from clrender.meshio import angle_weighted_normals
from clrender.options import ShadingOptions
from clrender.plotter.colormap import map_scalars
from clrender.plotter.texture import read_texture, vtk_texture
from clrender.scenecolors import add_mesh_options
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject, register_scene_io

VTK_FLAT = 0
VTK_SURFACE = 2


class PlotterWarning(UserWarning):
    """Something a plotter shows that a clrender scene cannot represent exactly."""


def _warn(message: str) -> None:
    warnings.warn(message, PlotterWarning, stacklevel=3)


# ---------------------------------------------------------------- renderers, actors

def vtk_renderer(plotter, renderer=None):
    """The vtkRenderer to read: ``renderer`` (an index into ``plotter.renderers`` or a
    vtkRenderer), else the plotter's active renderer; a bare vtkRenderer passes through."""
    import vtk

    if isinstance(plotter, vtk.vtkRenderer):
        return plotter
    if renderer is None:
        return plotter.renderer
    if isinstance(renderer, vtk.vtkRenderer):
        return renderer
    return plotter.renderers[int(renderer)]


def _vtk_key(obj):
    """The identity of a VTK object: its C++ address (PyVista's prop collection hands out new Python
    wrappers, so id() of one is not stable, and a freed wrapper's id is reused)."""
    return getattr(obj, "__this__", None) or id(obj)


def _actor_names(ren) -> dict:
    """_vtk_key(actor) -> the name PyVista registered it under (add_mesh's ``name``)."""
    named = getattr(ren, "_actors", None) or {}
    return {_vtk_key(a): str(k) for k, a in named.items()}


def _input_of(mapper):
    """The mapper's input after updating its pipeline: PyVista's lazy scalar pipeline leaves it
    empty until the first render (random_hills, hexbeam, uniform with a default add_mesh)."""
    try:
        mapper.Update()
    except Exception:  # a pipeline that cannot update now: read what is there
        pass
    if mapper.GetNumberOfInputPorts() and mapper.GetNumberOfInputConnections(0):
        return mapper.GetInputDataObject(0, 0)
    return mapper.GetInput() if hasattr(mapper, "GetInput") else None


def _prop_name(prop) -> str:
    name = prop.GetClassName()
    return {"vtkVolume": "volume", "vtkAxesActor": "axes", "vtkTextActor": "text", "vtkActor2D": "2D actor",
            "vtkCubeAxesActor": "axes", "vtkScalarBarActor": "scalar bar",
            "vtkCornerAnnotation": "text"}.get(name, name)


def mesh_actors(ren, skipped: Optional[list] = None) -> list:
    """The visible vtkActors of ``ren`` with a mapper and data, in the renderer's order; other
    visible props (volumes, axes, text, 2D actors) are appended to ``skipped`` by kind."""
    import vtk

    out = []
    props = ren.GetViewProps()
    props.InitTraversal()
    for _ in range(props.GetNumberOfItems()):
        prop = props.GetNextProp()
        if prop is None or not prop.GetVisibility():
            continue
        if not isinstance(prop, vtk.vtkActor):
            if skipped is not None:
                skipped.append(_prop_name(prop))
            continue
        mapper = prop.GetMapper()
        if mapper is None and prop.GetClassName() not in ("vtkActor", "vtkOpenGLActor"):
            if skipped is not None:  # an actor that draws itself (show_grid's cube axes)
                skipped.append(_prop_name(prop))
            continue
        if mapper is None or prop.GetProperty().GetOpacity() <= 0.0:
            continue
        data = _input_of(mapper)
        if data is None:
            continue
        out.append(prop)
    return out


def actor_blocks(actor) -> list:
    """(block label suffix, dataset, block colour or None) of the actor's input: one per leaf of a composite dataset
    (MultiBlock, composite actors) that the composite mapper shows, else the dataset."""
    import vtk

    data = _input_of(actor.GetMapper())
    if not isinstance(data, vtk.vtkCompositeDataSet):
        return [("", data, None)] if data is not None and data.GetNumberOfPoints() > 0 else []
    attrs = getattr(actor.GetMapper(), "GetCompositeDataDisplayAttributes", lambda: None)()
    out = []
    it = data.NewIterator()
    it.SkipEmptyNodesOn()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        block = it.GetCurrentDataObject()
        visible = True
        if attrs is not None and attrs.HasBlockVisibility(block):
            visible = attrs.GetBlockVisibility(block)
        color = None
        if attrs is not None and attrs.HasBlockColor(block):
            color = tuple(float(c) for c in attrs.GetBlockColor(block))
        if visible and isinstance(block, vtk.vtkDataSet) and block.GetNumberOfPoints() > 0:
            out.append((f"[{it.GetCurrentFlatIndex()}]", block, color))
        it.GoToNextItem()
    return out


# ---------------------------------------------------------------- geometry

def _cell_array(cells) -> tuple[np.ndarray, np.ndarray]:
    """(offsets, connectivity) of a vtkCellArray."""
    from vtk.util.numpy_support import vtk_to_numpy

    return (vtk_to_numpy(cells.GetOffsetsArray()).astype(np.int64),
            vtk_to_numpy(cells.GetConnectivityArray()).astype(np.int64))


def _cell_triangles(offsets: np.ndarray):
    """Per triangle of cells of n >= 3 points (n - 2 triangles each): its cell's first
    connectivity index and its number i = 0 .. n-3 within the cell; None if there are none."""
    n_tri = np.maximum(np.diff(offsets) - 2, 0)
    if n_tri.sum() == 0:
        return None
    start = np.repeat(offsets[:-1], n_tri)
    return start, np.arange(n_tri.sum()) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)


def _fan(offsets: np.ndarray, conn: np.ndarray) -> np.ndarray:
    """Polygons as triangle fans from their first vertex (vtkOpenGLIndexBufferObject's order)."""
    cells = _cell_triangles(offsets)
    if cells is None:
        return np.zeros((0, 3), np.int64)
    start, i = cells
    return np.stack([conn[start], conn[start + i + 1], conn[start + i + 2]], axis=1)


def _strips(offsets: np.ndarray, conn: np.ndarray) -> np.ndarray:
    """Triangle strips: triangle i is (s_i, s_{i+1+i%2}, s_{i+1+(i+1)%2}), VTK's winding."""
    cells = _cell_triangles(offsets)
    if cells is None:
        return np.zeros((0, 3), np.int64)
    start, i = cells
    odd = i % 2
    return np.stack([conn[start + i], conn[start + i + 1 + odd], conn[start + i + 2 - odd]], axis=1)


def _surface(data, label: str):
    """The dataset as vtkPolyData (composite datasets combined, volumes' outer surface)."""
    import pyvista as pv
    import vtk

    ds = pv.wrap(data)
    if isinstance(ds, pv.MultiBlock):
        ds = ds.combine()
    if not isinstance(ds, pv.PolyData):
        ds = ds.extract_surface(algorithm="dataset_surface") if _has_algorithm_kw() else ds.extract_surface()
    if not isinstance(ds, vtk.vtkPolyData):
        raise SceneError(f"{label}: cannot read its dataset ({type(data).__name__}) as a surface")
    return ds


def _has_algorithm_kw() -> bool:
    import inspect

    import pyvista as pv

    return "algorithm" in inspect.signature(pv.DataSet.extract_surface).parameters


def _triangles(poly, with_cells: bool = False):
    """The surface's triangles (polygons fanned, then strips); with ``with_cells`` also each
    triangle's cell id (VTK numbers verts, lines, polys, strips in that order)."""
    polys, strips = _cell_array(poly.GetPolys()), _cell_array(poly.GetStrips())
    tris = np.concatenate([_fan(*polys), _strips(*strips)]).astype(np.int64)
    if not with_cells:
        return tris
    first = poly.GetNumberOfVerts() + poly.GetNumberOfLines()
    ids = []
    for (offsets, _), base in ((polys, first), (strips, first + poly.GetNumberOfPolys())):
        n_tri = np.maximum(np.diff(offsets) - 2, 0)
        ids.append(base + np.repeat(np.arange(n_tri.size), n_tri))
    return tris, np.concatenate(ids).astype(np.int64)


def _actor_matrix(actor) -> Optional[np.ndarray]:
    m = np.array([[actor.GetMatrix().GetElement(i, j) for j in range(4)] for i in range(4)])
    return None if np.allclose(m, np.eye(4), rtol=0, atol=0) else m


def _face_normals(v: np.ndarray, faces: np.ndarray) -> np.ndarray:
    n = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])


def _unit_normals(normals: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    ok = (length > 0) & np.isfinite(length)
    return np.where(ok, normals / np.where(ok, length, 1.0), fallback)


class NoSurface(Exception):
    """An actor's dataset has no polygons or strips (points, lines, edges): skipped."""


def actor_mesh(actor, label: str, data=None, ignored: Optional[list] = None):
    """(the actor's surface as a clrender Mesh in world coordinates, its ColorData or None);
    ``data`` one block of a composite input (default: the mapper's input).  A texture
    (clrender/plotter/texture.py) is its ColorData; what of it is not rendered is warned about
    and listed in ``ignored``."""
    from vtk.util.numpy_support import vtk_to_numpy

    ignored = [] if ignored is None else ignored
    mapper = actor.GetMapper()
    poly = _surface(_input_of(mapper) if data is None else data, label)
    faces, cells = _triangles(poly, with_cells=True)
    if faces.shape[0] == 0:
        raise NoSurface(label)
    try:
        mapped = map_scalars(mapper, poly)
    except ValueError as err:
        _warn(f"{label}: VTK colours it by {err}; clrender uses the property colour")
        mapped = None
    texture = read_texture(actor, poly)
    for what, why in texture.issues:
        _ignore(label, what, why, ignored)
    if texture.colors is not None:
        if mapped is not None:  # PyVista's add_mesh turns scalars off with a texture; raw VTK may not
            _ignore(label, "scalars", "VTK colours it by scalars under its texture: the texture alone is shown",
                    ignored)
        mapped = MappedColors(texture.colors, False)  # its alpha is one of texture.issues
    points = vtk_to_numpy(poly.GetPoints().GetData()).astype(np.float64)
    vtk_normals = poly.GetPointData().GetNormals()
    smooth = actor.GetProperty().GetInterpolation() != VTK_FLAT and vtk_normals is not None
    normals = vtk_to_numpy(vtk_normals).astype(np.float64) if smooth else None
    matrix = _actor_matrix(actor)
    if matrix is not None:
        points = points @ matrix[:3, :3].T + matrix[:3, 3]
        if normals is not None:
            normals = normals @ np.linalg.inv(matrix[:3, :3])  # inverse transpose, row vectors
    used = np.unique(faces)
    per_cell = mapped is not None and mapped.per_cell
    colors = None
    if smooth and not per_cell:
        # keep only the points the triangles use (lines and vertices are not drawn as surfaces)
        remap = np.full(points.shape[0], -1, np.int64)
        remap[used] = np.arange(used.size)
        v, f = points[used], remap[faces]

        n = _unit_normals(normals[used], angle_weighted_normals(v, f))
        info = {"normals": "point normals"}
        corner = used
    else:
        # three vertices of its own per triangle: VTK's flat look (one face normal) or cell colours
        v = points[faces.reshape(-1)]
        f = np.arange(v.shape[0], dtype=np.int64).reshape(-1, 3)
        if smooth:
            n = _unit_normals(normals[faces.reshape(-1)], np.repeat(_face_normals(points, faces), 3, axis=0))
            info = {"normals": "point normals"}
        else:
            n = np.repeat(_face_normals(points, faces), 3, axis=0)
            info = {"normals": "face normals (flat interpolation)" if vtk_normals is not None
                    else "face normals (the dataset has no point normals)"}
        corner = faces.reshape(-1)
    if mapped is not None:
        values = mapped.data.values[np.repeat(cells, 3)] if per_cell else mapped.data.values[corner]
        colors = replace(mapped.data, values=values)
        info["colors"] = "cell colours" if per_cell else {
            "table": "scalars interpolated, then mapped", "texture": "texture"}.get(mapped.data.kind, "point colours")
        if mapped.translucent:
            info["translucent colours"] = True
    return Mesh(v, f.astype(np.int32), n, name=label, info=info), colors


# ---------------------------------------------------------------- properties, lights, camera

VTK_PBR = 3


def _ignore(label: str, what: str, why: str, ignored: list) -> None:
    _warn(f"{label}: {why}; clrender does not render it ({what} ignored)")
    ignored.append(f"{label}: {what}")


def actor_material(actor, label: str, lit: bool = True, ignored: Optional[list] = None) -> Material:
    """The actor's property as a Material (VTK's ambient, diffuse and specular colours, lighting,
    culling); what it cannot render is warned about and listed in ``ignored``."""
    ignored = [] if ignored is None else ignored
    prop = actor.GetProperty()
    if prop.GetBackfaceCulling() and prop.GetFrontfaceCulling():
        _ignore(label, "culling", "VTK culls both its front and back faces", ignored)
    culling = "back" if prop.GetBackfaceCulling() else ("front" if prop.GetFrontfaceCulling() else "none")
    if prop.GetEdgeVisibility():
        _ignore(label, "edges", "VTK draws its edges", ignored)
    if prop.GetOpacity() < 1.0:
        _ignore(label, "opacity", f"opacity {prop.GetOpacity():g}: rendered opaque", ignored)
    if prop.GetInterpolation() == VTK_PBR:
        _ignore(label, "pbr", "physically based rendering (pbr=True): shaded by Blinn-Phong", ignored)
    if prop.GetNumberOfTextures() > 0:
        _ignore(label, "property textures", "VTK maps the property's textures (albedo, normal, ...) on it",
                ignored)
    back = actor.GetBackfaceProperty()
    lighting = bool(prop.GetLighting()) and lit
    backface = None if back is None else _property_material(back, lighting)
    return replace(_property_material(prop, lighting), culling=culling, backface=backface)


def _property_material(prop, lighting: bool) -> Material:
    """A vtkProperty's colours and coefficients (the ambient and specular colours where they
    differ from the diffuse one)."""
    color = tuple(float(c) for c in prop.GetDiffuseColor())

    def own(other):
        other = tuple(float(c) for c in other)
        return None if np.allclose(other, color, rtol=0, atol=0) else other

    return Material(color=color, ka=float(prop.GetAmbient()), kd=float(prop.GetDiffuse()),
                    ks=float(prop.GetSpecular()), n=float(prop.GetSpecularPower()),
                    ambient_color=own(prop.GetAmbientColor()), specular_color=own(prop.GetSpecularColor()),
                    lighting=lighting)


def renderer_ignored(ren, ignored: list) -> None:
    """Render passes (shadows, SSAO, eye-dome lighting): warned about, listed in ``ignored``."""
    passes = getattr(ren, "_render_passes", None)
    named = []
    for attr, what in (("_shadow_map_pass", "shadows"), ("_ssao_pass", "SSAO"), ("_edl_pass", "eye-dome lighting"),
                       ("_dof_pass", "depth of field"), ("_ssaa_pass", "SSAA"), ("_fxaa_pass", "FXAA")):
        if passes is not None and getattr(passes, attr, None) is not None:
            named.append(what)
    if getattr(ren, "GetUseShadows", lambda: False)() and "shadows" not in named:
        named.append("shadows")
    if getattr(ren, "GetUseSSAO", lambda: False)() and "SSAO" not in named:
        named.append("SSAO")
    if not named and ren.GetPass() is not None:
        named.append(f"render pass {ren.GetPass().GetClassName()}")
    for what in named:
        _ignore("the renderer", what, f"VTK renders {what}", ignored)


def _any_light_on(ren) -> bool:
    lights = ren.GetLights()
    lights.InitTraversal()
    return any(lights.GetNextItem().GetSwitch() for _ in range(lights.GetNumberOfItems()))


def lights_from_renderer(ren) -> list[Light]:
    """Every switched-on light of ``ren``: scene lights where they are, camera lights (the light
    kit's) in camera-light coordinates (``Light.camera_light``), headlights as headlights."""
    ren.UpdateLightsGeometryToFollowCamera()
    out = []
    lights = ren.GetLights()
    lights.InitTraversal()
    for _ in range(lights.GetNumberOfItems()):
        light = lights.GetNextItem()
        if not light.GetSwitch():
            continue
        camera_light = bool(light.LightTypeIsCameraLight())
        if camera_light:  # its own coordinates, which VTK moves with the camera
            pos, focal = np.array(light.GetPosition(), float), np.array(light.GetFocalPoint(), float)
        else:
            pos = np.array(light.GetTransformedPosition(), float)
            focal = np.array(light.GetTransformedFocalPoint(), float)
        axis = focal - pos
        if not np.linalg.norm(axis) > 0:
            axis = np.array([0.0, 0.0, -1.0])
        axis = tuple(float(c) for c in axis / np.linalg.norm(axis))
        common = dict(color=tuple(float(c) for c in light.GetDiffuseColor()),
                      intensity=float(light.GetIntensity()), camera_light=camera_light)
        if light.GetPositional():
            out.append(Light(type="point", position=tuple(float(c) for c in pos), direction=axis,
                             attenuation=tuple(float(a) for a in light.GetAttenuationValues()),
                             cone_angle=float(light.GetConeAngle()),
                             spot_exponent=float(light.GetExponent()), **common))
        elif light.LightTypeIsHeadlight():
            common["camera_light"] = False
            out.append(Light(type="headlight", direction=axis, **common))
        else:
            out.append(Light(type="directional", direction=axis, **common))
    return out


def camera_from_vtk(cam, aspect: float = 1.0) -> Camera:
    """A vtkCamera as a clrender Camera (vertical view angle, VTK's conventions)."""
    angle = float(cam.GetViewAngle())
    if cam.GetUseHorizontalViewAngle():
        angle = float(np.degrees(2.0 * np.arctan(np.tan(np.radians(angle) / 2.0) / aspect)))
    if any(abs(c) > 0 for c in cam.GetWindowCenter()) or cam.GetUseOffAxisProjection():
        _warn("the camera is off-axis (window center or off-axis projection); clrender ignores that")
    return Camera(position=tuple(float(c) for c in cam.GetPosition()),
                  focal_point=tuple(float(c) for c in cam.GetFocalPoint()),
                  view_up=tuple(float(c) for c in cam.GetViewUp()),
                  view_angle=angle,
                  projection="parallel" if cam.GetParallelProjection() else "perspective",
                  parallel_scale=float(cam.GetParallelScale()),
                  clipping_range=tuple(float(c) for c in cam.GetClippingRange()))


@contextmanager
def _first_show_camera(plotter, ren):
    """The camera as the plotter shows it: before its first show or screenshot PyVista
    has yet to place the default camera (Plotter._on_first_render_request), so place
    it, read, and put everything back."""
    cam = ren.GetActiveCamera()
    pending = getattr(plotter, "_first_time", False) and hasattr(ren, "get_default_cam_pos") \
        and not getattr(ren, "camera_set", True)
    if not pending:
        yield cam
        return
    import vtk

    saved = vtk.vtkCamera()
    saved.DeepCopy(cam)
    try:
        ren.camera_position = ren.get_default_cam_pos()
        ren.ResetCamera()
        yield cam
    finally:
        cam.DeepCopy(saved)
        ren.camera_set = False
        ren.UpdateLightsGeometryToFollowCamera()


def from_plotter(plotter, renderer=None, shading: Optional[ShadingOptions] = None) -> Scene:
    """The scene a PyVista plotter shows, in VTK's lighting model.

    Parameters
    ----------
    plotter : pyvista.Plotter, pyvistaqt.QtInteractor or vtkRenderer
    renderer : int or vtkRenderer, optional
        Which subplot's renderer (default: the active one).
    shading : ShadingOptions, optional
        The scene's shading options (default: ShadingOptions()).

    Returns
    -------
    Scene
        ``lighting_model == "vtk"``, ``ambient == 1``, the renderer's size and
        background.  Things a clrender scene cannot hold (scalar colouring,
        edges, transparency) raise a :class:`PlotterWarning`.

    Examples
    --------
    >>> import pyvista as pv, clrender
    >>> pl = pv.Plotter(off_screen=True, window_size=(96, 96))
    >>> _ = pl.add_mesh(pv.Sphere(), smooth_shading=True, specular=0.5)
    >>> scene = clrender.Scene.from_plotter(pl)
    >>> result = clrender.render(scene, mode="phong")
    """
    if getattr(plotter, "_closed", False) or getattr(plotter, "renderers", True) is None:
        raise SceneError("the plotter was closed; call from_plotter before show()")
    ren = vtk_renderer(plotter, renderer)
    names = _actor_names(ren)
    objects, skipped, ignored = [], [], []
    lit = _any_light_on(ren)  # VTK shades every actor unlit in a renderer without a light on
    for k, actor in enumerate(mesh_actors(ren, skipped)):
        label = names.get(_vtk_key(actor), f"actor {k}")
        rep = actor.GetProperty().GetRepresentation()
        if rep != VTK_SURFACE:
            skipped.append(f"{label} ({actor.GetProperty().GetRepresentationAsString().lower()})")
            continue
        material = actor_material(actor, label, lit, ignored)
        for suffix, block, block_color in actor_blocks(actor):
            try:
                mesh, colors = actor_mesh(actor, label + suffix, block, ignored)
            except NoSurface:
                skipped.append(f"{label + suffix} (points or lines)")
                continue
            m = material if block_color is None else replace(material, color=block_color, ambient_color=None,
                                                             specular_color=None)
            if mesh.info.get("translucent colours") and f"{label}: opacity" not in ignored:
                _ignore(label + suffix, "opacity", "its colours' alpha is below 1 (an opacity transfer function, "
                        "nan_opacity or RGBA scalars): rendered opaque", ignored)
            objects.append(SceneObject(mesh, m, label + suffix, colors))
    if skipped:
        _warn(f"not rendered, no surface: {', '.join(skipped)}")
    renderer_ignored(ren, ignored)
    if not objects:
        raise SceneError("the plotter shows no surface to render"
                         + (f" (skipped: {', '.join(skipped)})" if skipped else ""))
    W, H = (int(s) for s in ren.GetSize())
    if W < 1 or H < 1:
        raise SceneError(f"the renderer has size {W}x{H}; show or render the plotter first")
    if ren.GetGradientBackground():
        _warn("the renderer has a gradient background; clrender uses its first colour")
    with _first_show_camera(plotter, ren) as cam:
        camera = camera_from_vtk(cam, W / H)
        lights = lights_from_renderer(ren)
    return Scene(objects=objects, lights=lights, camera=camera, ambient=1.0,
                 render=RenderSettings(W, H, tuple(float(c) for c in ren.GetBackground())),
                 shading=shading or ShadingOptions(), lighting_model="vtk", ignored=ignored)


# ---------------------------------------------------------------- scene -> plotter

def mesh_polydata(mesh: Mesh):
    """A clrender Mesh as pyvista.PolyData with its normals as the active point normals."""
    import pyvista as pv

    faces = np.hstack([np.full((mesh.n_faces, 1), 3, np.int64), np.asarray(mesh.faces, np.int64)])
    poly = pv.PolyData(np.asarray(mesh.vertices, float), faces.ravel())
    poly.point_data["Normals"] = np.asarray(mesh.normals, float)
    poly.point_data.active_normals_name = "Normals"
    return poly


def vtk_light(light: Light):
    """A clrender Light as a pyvista.Light (a scene light; a headlight, a camera light as themselves)."""
    import pyvista as pv

    d = np.asarray(light.direction, float)
    d = d / np.linalg.norm(d) if np.linalg.norm(d) > 0 else np.array([0.0, 0.0, -1.0])
    kind = "camera light" if light.camera_light else "scene light"
    if light.type == "headlight":
        out = pv.Light(light_type="headlight")
    elif light.type == "point":
        pos = np.asarray(light.position, float)
        out = pv.Light(position=tuple(pos), focal_point=tuple(pos + d), light_type=kind,
                       positional=True, cone_angle=float(light.cone_angle),
                       exponent=float(light.spot_exponent),
                       attenuation_values=tuple(float(a) for a in light.attenuation))
    else:
        out = pv.Light(position=tuple(-d), focal_point=(0.0, 0.0, 0.0), light_type=kind)
    out.diffuse_color = tuple(light.color)
    out.specular_color = tuple(light.color)
    out.intensity = float(light.intensity)
    return out


def set_vtk_camera(ren, camera: Camera, scene: Optional[Scene] = None) -> None:
    """Point ``ren``'s camera as ``camera`` says (clipping range from ``scene`` when None)."""
    cam = ren.GetActiveCamera()
    cam.SetPosition(*camera.position)
    cam.SetFocalPoint(*camera.focal_point)
    cam.SetViewUp(*camera.view_up)
    cam.SetViewAngle(float(camera.view_angle))
    cam.SetUseHorizontalViewAngle(False)
    cam.SetParallelProjection(camera.projection == "parallel")
    cam.SetParallelScale(float(camera.parallel_scale))
    if camera.clipping_range is not None:
        cam.SetClippingRange(*camera.clipping_range)
    elif scene is not None:
        cam.SetClippingRange(*clipping_range(scene))
    else:
        ren.ResetCameraClippingRange()
    if hasattr(ren, "camera_set"):
        ren.camera_set = True  # or PyVista's first render resets the camera


def add_scene_lights(ren, scene: Scene) -> None:
    """Replace ``ren``'s lights by the scene's."""
    ren.RemoveAllLights()
    for light in scene.lights:
        ren.AddLight(vtk_light(light))


VTK_MAX_SPECULAR_POWER = 128.0
"""vtkProperty::SetSpecularPower clamps the exponent to [0, 128]."""


def _warn_specular_power(name: str, m) -> None:
    """VTK cannot show an exponent above 128: say so rather than differ silently."""
    for what, mat in (("", m), ("back face ", m.backface)):
        if mat is not None and mat.n > VTK_MAX_SPECULAR_POWER:
            _warn(f"{name}: VTK clamps the {what}specular exponent n = {mat.n:g} to "
                  f"{VTK_MAX_SPECULAR_POWER:g}; its image differs from clrender's there")


DATA_RGB = "clrender colours"
"""The point array to_plotter gives VTK an object's colours from data in (uint8 RGB)."""


def _file_key_kwargs(poly, obj: SceneObject, name: str) -> Optional[dict]:
    """For an object a scene file coloured by its mesh file's data (``scalars``, ``cmap``,
    ``clim``...): the same add_mesh keywords, the file's array added to ``poly`` as point or cell
    data, so that VTK maps the same data as datacolors.file_colors did (either kind, "table"
    included).  None where the colours did not come from such keys; warned about and None where
    the file no longer holds what the object was read from."""
    spec = obj.mesh.info.get("spec") or {}
    raw = spec.get("colors")
    if obj.colors is None or not isinstance(raw, dict) or "scalars" not in raw or "path" not in spec:
        return None
    try:
        options = add_mesh_options(raw, spec["path"])
        array, per_cell, extra = file_array(obj.mesh, spec["path"], options)
    except (ColorKeyError, SceneError, OSError) as err:
        _warn(f"{name}: the colour keys cannot be given to VTK ({err})")
        return None
    if per_cell and array.shape[0] != poly.n_cells or not per_cell and array.shape[0] != poly.n_points:
        _warn(f"{name}: the mesh no longer matches its file's array {options['scalars']!r}")
        return None
    (poly.cell_data if per_cell else poly.point_data)[options["scalars"]] = array
    return {**options, **extra, "show_scalar_bar": False}


def data_color_kwargs(poly, obj: SceneObject, name: str) -> dict:
    """add_mesh keywords that show ``obj``'s colour from data in VTK, its array added to ``poly``:
    a scene file's colour keys as themselves on the file's array (:func:`_file_key_kwargs`);
    otherwise kind "rgb" as uint8 RGB point scalars (colours VTK mapped are uint8, so they come
    back exactly).  Kind "table" (a colour texture looked up per sample) without such keys has no
    way back: warned about, VTK then draws the property colour."""
    colors = obj.colors
    if colors is None or colors.kind == "texture":  # a texture goes back as one (add_scene_objects)
        return {}
    keyed = _file_key_kwargs(poly, obj, name)
    if keyed is not None:
        return keyed
    if colors.kind != "rgb":
        _warn(f"{name}: its colours from data are a colour texture (scalars mapped per sample), which "
              "to_plotter does not give VTK; VTK draws it in the property colour")
        return {}
    poly.point_data[DATA_RGB] = np.round(np.clip(colors.values, 0.0, 1.0) * 255.0).astype(np.uint8)
    return {"scalars": DATA_RGB, "rgb": True, "show_scalar_bar": False}


def add_scene_objects(plotter, scene: Scene, **mesh_kwargs) -> list:
    """add_mesh for every object (Phong interpolation, the object's normals); returns the actors.

    VTK's ambient term is ambient x colour without a light, so ``ambient = Ia ka``.
    In the clrender model the specular is white (eq. (1)), so the specular
    colour is set white there; the VTK model keeps VTK's default, the colour.
    """
    actors = []
    for k, obj in enumerate(scene.objects):
        m = obj.material
        kwargs = dict(color=tuple(m.color), ambient=float(scene.ambient * m.ka), diffuse=float(m.kd),
                      specular=float(m.ks), smooth_shading=True, name=obj.name or f"object {k}")
        poly = mesh_polydata(obj.mesh)
        kwargs.update(data_color_kwargs(poly, obj, obj.name or f"object {k}"))
        kwargs.update(mesh_kwargs)
        colors = getattr(obj, "colors", None)
        if colors is not None and colors.kind == "texture":
            poly.active_texture_coordinates = np.asarray(colors.values, float)[:, :2]
            kwargs.setdefault("texture", vtk_texture(colors))
        actor = plotter.add_mesh(poly, **kwargs)
        actor.GetProperty().SetSpecularPower(float(m.n))  # PyVista's add_mesh refuses n > 128
        _warn_specular_power(obj.name or f"object {k}", m)
        prop = actor.GetProperty()
        if m.specular_color is not None:
            prop.SetSpecularColor(*m.specular_color)
        elif getattr(scene, "lighting_model", "clrender") == "clrender":
            prop.SetSpecularColor(1.0, 1.0, 1.0)
        if m.ambient_color is not None:
            prop.SetAmbientColor(*m.ambient_color)
        prop.SetLighting(bool(m.lighting))
        prop.SetBackfaceCulling(m.culling == "back")
        prop.SetFrontfaceCulling(m.culling == "front")
        if m.backface is not None:
            import vtk

            back = vtk.vtkProperty()
            b = m.backface
            back.SetColor(*b.color)
            back.SetAmbient(float(scene.ambient * b.ka))
            back.SetDiffuse(float(b.kd))
            back.SetSpecular(float(b.ks))
            back.SetSpecularPower(float(b.n))
            if b.specular_color is not None:
                back.SetSpecularColor(*b.specular_color)
            actor.SetBackfaceProperty(back)
        actors.append(actor)
    return actors


def to_plotter(scene: Scene, plotter=None, off_screen: Optional[bool] = None,
               anti_aliasing: bool = False, **mesh_kwargs):
    """A PyVista plotter showing ``scene``: its meshes and normals, materials, lights, camera, size.

    Parameters
    ----------
    scene : Scene
    plotter : pyvista.Plotter, optional
        Add to this plotter's active renderer (its lights are replaced); default a new one.
    off_screen : bool, optional
        For a new plotter (default: PyVista's default).
    anti_aliasing : bool, default False
        Keep MSAA; off by default so pixels compare one to one with clrender's.
    **mesh_kwargs
        Passed to every ``add_mesh``.

    Returns
    -------
    pyvista.Plotter

    Notes
    -----
    VTK always lights with its own model (R.V specular, specular tinted by the
    colour unless set white); a scene in the clrender model therefore looks
    close to, not equal to, clrender's render.  ``Scene.from_plotter`` of the
    result is the scene again, in the VTK model.
    """
    import pyvista as pv

    W, H = scene.render.width, scene.render.height
    if plotter is None:
        kwargs = {} if off_screen is None else {"off_screen": off_screen}
        plotter = pv.Plotter(window_size=(W, H), lighting="none", **kwargs)
    if not anti_aliasing:
        plotter.disable_anti_aliasing()
    plotter.set_background(tuple(scene.render.background))
    add_scene_objects(plotter, scene, **mesh_kwargs)
    add_scene_lights(plotter.renderer, scene)
    set_vtk_camera(plotter.renderer, scene.camera, scene)
    return plotter


def camera_state(ren) -> tuple:
    """Everything of ``ren``'s camera a render depends on, for change detection."""
    cam = ren.GetActiveCamera()
    return (tuple(cam.GetPosition()), tuple(cam.GetFocalPoint()), tuple(cam.GetViewUp()),
            float(cam.GetViewAngle()), bool(cam.GetParallelProjection()), float(cam.GetParallelScale()))


register_scene_io("from_plotter", from_plotter)
register_scene_io("to_plotter", to_plotter)
