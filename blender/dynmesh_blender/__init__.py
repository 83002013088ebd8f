"""dynmesh for Blender: import a .dmc as an animated mesh, export an animated object to .dmc.

Import (File > Import > dynmesh (.dmc)) makes a mesh object from the stream's faces;
a frame-change handler decodes the frame the timeline asks for (seeking from the nearest
key frame, so scrubbing and jumping work) and writes it into the mesh. Export (File >
Export > dynmesh (.dmc)) bakes the active object's evaluated mesh (armatures, shape keys,
modifiers, simulations) at every frame of the scene's range and encodes it with the
options of ``dynmesh encode``.

Needs the ``dynmesh`` Python package in Blender's Python (see docs/pipelines.md).
"""

bl_info = {
    "name": "dynmesh",
    "author": "dynmesh contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import / Export > dynmesh (.dmc)",
    "description": "Compressed vertex animation: import .dmc streams, export animated objects",
    "category": "Import-Export",
}

import os

import bpy
from bpy.app.handlers import persistent
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

INSTALL_HINT = (
    "the dynmesh Python package is not installed in Blender's Python: install its wheel with "
    "`pip install --no-deps --target ~/.config/blender/3.4/scripts/addons/modules dynmesh-*.whl` (docs/pipelines.md)"
)

# path -> (mtime, size, Decoder): one seeking decoder per file, shared by its objects
_decoders = {}


def _dynmesh():
    try:
        import dynmesh
    except ImportError as e:
        raise RuntimeError(f"{INSTALL_HINT} ({e})") from e
    return dynmesh


def _decoder(path):
    st = os.stat(path)
    cached = _decoders.get(path)
    if cached and cached[0] == st.st_mtime_ns and cached[1] == st.st_size:
        return cached[2]
    dynmesh = _dynmesh()
    with open(path, "rb") as f:
        decoder = dynmesh.Decoder(f.read())
    _decoders[path] = (st.st_mtime_ns, st.st_size, decoder)
    return decoder


def stream_frame(obj, scene_frame):
    """The stream frame an imported object shows at ``scene_frame`` (clamped to the stream)."""
    count = int(obj["dynmesh_frames"])
    return min(max(int(round(scene_frame - obj["dynmesh_offset"])), 0), count - 1)


def apply_frame(obj, scene_frame):
    """Decodes the frame for ``scene_frame`` into ``obj``'s mesh; returns the stream frame."""
    path = bpy.path.abspath(obj["dynmesh_path"])
    decoder = _decoder(path)
    i = stream_frame(obj, scene_frame)
    if obj.get("dynmesh_shown") == i and obj.data.get("dynmesh_shown") == i:
        return i
    frame = decoder[i]
    mesh = obj.data
    if len(mesh.vertices) != frame.shape[0]:
        raise RuntimeError(
            f"{path}: {frame.shape[0]} vertices, the mesh of {obj.name} has {len(mesh.vertices)}"
        )
    mesh.vertices.foreach_set("co", frame.reshape(-1))
    mesh.update()
    obj["dynmesh_shown"] = i
    mesh["dynmesh_shown"] = i
    return i


@persistent
def _on_frame_change(scene, depsgraph=None):
    for obj in scene.objects:
        if obj.type == "MESH" and "dynmesh_path" in obj:
            try:
                apply_frame(obj, scene.frame_current + scene.frame_subframe)
            except Exception as e:  # a missing or broken file must not stop playback of the rest
                print(f"dynmesh: {obj.name}: {e}")


def import_dmc(context, path, name=None):
    """Creates a mesh object playing the stream at ``path``; returns it."""
    path = os.path.abspath(path)
    decoder = _decoder(path)
    first = decoder[0]
    faces = decoder.faces
    faces = [list(map(int, f)) for f in faces]
    name = name or os.path.splitext(os.path.basename(path))[0]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(map(float, v)) for v in first], [], faces)
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    context.collection.objects.link(obj)
    scene = context.scene
    timing = decoder.timing
    start = int(round(timing[0])) if timing else scene.frame_start
    obj["dynmesh_path"] = path
    obj["dynmesh_frames"] = decoder.frame_count
    obj["dynmesh_offset"] = start
    obj["dynmesh_step"] = float(decoder.step)
    scene.frame_start = start
    scene.frame_end = start + decoder.frame_count - 1
    if decoder.frame_rate:
        fps = float(decoder.frame_rate)
        scene.render.fps = max(1, int(round(fps)))
        scene.render.fps_base = scene.render.fps / fps
    apply_frame(obj, scene.frame_current)
    return obj


def bake(context, obj, frame_start, frame_end, world_space=True):
    """The evaluated mesh of ``obj`` at every frame: (positions (F, V, 3), faces)."""
    import numpy as np

    scene = context.scene
    frames, faces = [], None
    current = scene.frame_current
    try:
        for f in range(frame_start, frame_end + 1):
            scene.frame_set(f)
            depsgraph = context.evaluated_depsgraph_get()
            ev = obj.evaluated_get(depsgraph)
            mesh = ev.to_mesh()
            try:
                co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
                mesh.vertices.foreach_get("co", co)
                co = co.reshape(-1, 3)
                if world_space:
                    m = np.array(ev.matrix_world, dtype=np.float64)
                    co = (co @ m[:3, :3].T + m[:3, 3]).astype(np.float32)
                polys = [tuple(p.vertices) for p in mesh.polygons]
            finally:
                ev.to_mesh_clear()
            if faces is None:
                faces = polys
            elif polys != faces or co.shape[0] != frames[0].shape[0]:
                raise RuntimeError(
                    f"{obj.name}: the mesh changes at frame {f} ({co.shape[0]} vertices, {len(polys)} faces; "
                    f"{frames[0].shape[0]} and {len(faces)} at frame {frame_start}): dynmesh needs fixed connectivity"
                )
            frames.append(co)
    finally:
        scene.frame_set(current)
    return np.stack(frames), [list(p) for p in faces]


def export_dmc(context, obj, path, frame_start=None, frame_end=None, world_space=True, **options):
    """Bakes ``obj`` and writes the stream to ``path``; returns its size in bytes."""
    dynmesh = _dynmesh()
    scene = context.scene
    frame_start = scene.frame_start if frame_start is None else frame_start
    frame_end = scene.frame_end if frame_end is None else frame_end
    if frame_end < frame_start:
        raise RuntimeError(f"the frame range {frame_start}..{frame_end} is empty")
    positions, faces = bake(context, obj, frame_start, frame_end, world_space)
    options.setdefault("frame_rate", scene.render.fps / scene.render.fps_base)
    options.setdefault("timing", (float(frame_start), 1.0))
    data = dynmesh.encode(positions, faces, **options)
    with open(path, "wb") as f:
        f.write(data)
    return len(data)


class IMPORT_OT_dynmesh(bpy.types.Operator, ImportHelper):
    """Import a dynmesh stream (.dmc) as an animated mesh"""

    bl_idname = "import_scene.dynmesh"
    bl_label = "Import dynmesh"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".dmc"
    filter_glob: StringProperty(default="*.dmc", options={"HIDDEN"})

    def execute(self, context):
        try:
            obj = import_dmc(context, self.filepath)
        except Exception as e:
            self.report({"ERROR"}, f"{self.filepath}: {e}")
            return {"CANCELLED"}
        for o in context.selected_objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {"FINISHED"}


class EXPORT_OT_dynmesh(bpy.types.Operator, ExportHelper):
    """Export the active object's animation (evaluated mesh of every frame) to a dynmesh stream"""

    bl_idname = "export_scene.dynmesh"
    bl_label = "Export dynmesh"
    filename_ext = ".dmc"
    filter_glob: StringProperty(default="*.dmc", options={"HIDDEN"})

    bits: IntProperty(
        name="Bits", default=12, min=1, max=24, description="step = bounding-box diagonal / 2^bits"
    )
    step: FloatProperty(
        name="Step", default=0.0, min=0.0, description="quantisation step (0: use Bits)"
    )
    lossless: BoolProperty(name="Lossless", default=False, description="store raw float32")
    profile: EnumProperty(
        name="Profile",
        items=[("default", "Default", "smallest"), ("paper", "Paper", "the paper's setup")],
    )
    keyframe_interval: StringProperty(
        name="Key frames", default="", description="'none', N frames or Ns seconds (empty: 5s)"
    )
    order: EnumProperty(
        name="Order",
        items=[
            ("full", "Full", "keep vertex and face order"),
            ("vertices", "Vertices", "keep the vertex order only"),
        ],
    )
    world_space: BoolProperty(
        name="World space", default=True, description="apply the object's transform"
    )
    use_scene_range: BoolProperty(name="Scene frame range", default=True)
    frame_start: IntProperty(name="Start", default=1)
    frame_end: IntProperty(name="End", default=250)

    def execute(self, context):
        obj = context.active_object
        if obj is None or obj.type not in {"MESH", "CURVE", "SURFACE", "META", "FONT"}:
            self.report({"ERROR"}, "select an object with geometry to export")
            return {"CANCELLED"}
        options = {"profile": self.profile, "order": self.order}
        if self.lossless:
            options["lossless"] = True
        elif self.step > 0:
            options["step"] = self.step
        else:
            options["bits"] = self.bits
        if self.keyframe_interval:
            options["keyframe_interval"] = self.keyframe_interval
        start, end = (None, None) if self.use_scene_range else (self.frame_start, self.frame_end)
        try:
            size = export_dmc(context, obj, self.filepath, start, end, self.world_space, **options)
        except Exception as e:
            self.report({"ERROR"}, f"{self.filepath}: {e}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"{self.filepath}: {size} bytes")
        return {"FINISHED"}


def _menu_import(self, context):
    self.layout.operator(IMPORT_OT_dynmesh.bl_idname, text="dynmesh (.dmc)")


def _menu_export(self, context):
    self.layout.operator(EXPORT_OT_dynmesh.bl_idname, text="dynmesh (.dmc)")


def register():
    bpy.utils.register_class(IMPORT_OT_dynmesh)
    bpy.utils.register_class(EXPORT_OT_dynmesh)
    bpy.types.TOPBAR_MT_file_import.append(_menu_import)
    bpy.types.TOPBAR_MT_file_export.append(_menu_export)
    if _on_frame_change not in bpy.app.handlers.frame_change_post:
        bpy.app.handlers.frame_change_post.append(_on_frame_change)


def unregister():
    if _on_frame_change in bpy.app.handlers.frame_change_post:
        bpy.app.handlers.frame_change_post.remove(_on_frame_change)
    bpy.types.TOPBAR_MT_file_export.remove(_menu_export)
    bpy.types.TOPBAR_MT_file_import.remove(_menu_import)
    bpy.utils.unregister_class(EXPORT_OT_dynmesh)
    bpy.utils.unregister_class(IMPORT_OT_dynmesh)
    _decoders.clear()
