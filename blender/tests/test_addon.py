"""Headless test of the dynmesh add-on: blender -b --factory-startup --python-exit-code 1 --python this.

Builds a rigged scene (a tube skinned to a two-bone armature, a shape key, a subdivision
surface modifier, keyframes), exports the tube with the add-on, imports the stream and
checks that every frame the timeline shows (in order, then jumping around) is within the
stream's error bound of the evaluated mesh. Writes into the folder in $DYNMESH_TEST_TMP.
Prints 'N passed, N failed' and exits non-zero on a failure.
"""

import math
import os
import sys
import traceback

import addon_utils
import bpy
import numpy as np

OUT = os.environ.get("DYNMESH_TEST_TMP") or "/tmp"
results = []


def check(name, fn):
    try:
        fn()
        results.append((name, None))
        print(f"PASS {name}")
    except Exception:
        results.append((name, traceback.format_exc()))
        print(f"FAIL {name}\n{traceback.format_exc()}")


def build_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 24
    scene.render.fps = 24
    # a tube along z: 12 vertices a ring, 9 rings from z = 0 to z = 4, quads
    ring, rings = 12, 9
    verts = [
        (
            math.cos(2 * math.pi * k / ring) * 0.5,
            math.sin(2 * math.pi * k / ring) * 0.5,
            4.0 * r / (rings - 1),
        )
        for r in range(rings)
        for k in range(ring)
    ]
    faces = [
        (
            r * ring + k,
            r * ring + (k + 1) % ring,
            (r + 1) * ring + (k + 1) % ring,
            (r + 1) * ring + k,
        )
        for r in range(rings - 1)
        for k in range(ring)
    ]
    mesh = bpy.data.meshes.new("Tube")
    mesh.from_pydata(verts, [], faces)
    tube = bpy.data.objects.new("Tube", mesh)
    scene.collection.objects.link(tube)
    tube.location = (0.5, 0.0, 0.0)
    # a two-bone armature, the tube's vertices weighted by height
    arm_data = bpy.data.armatures.new("Rig")
    rig = bpy.data.objects.new("Rig", arm_data)
    scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    lower = arm_data.edit_bones.new("lower")
    lower.head, lower.tail = (0, 0, 0), (0, 0, 2)
    upper = arm_data.edit_bones.new("upper")
    upper.head, upper.tail = (0, 0, 2), (0, 0, 4)
    upper.parent = lower
    bpy.ops.object.mode_set(mode="OBJECT")
    tube.parent = rig
    g_lower, g_upper = tube.vertex_groups.new(name="lower"), tube.vertex_groups.new(name="upper")
    for i, v in enumerate(verts):
        w = min(max((v[2] - 1.5) / 1.0, 0.0), 1.0)
        g_lower.add([i], 1.0 - w, "REPLACE")
        g_upper.add([i], w, "REPLACE")
    # a shape key that bulges the middle, animated
    tube.shape_key_add(name="Basis")
    bulge = tube.shape_key_add(name="Bulge")
    for i, v in enumerate(verts):
        s = 1.0 + 0.4 * math.exp(-((v[2] - 2.0) ** 2))
        bulge.data[i].co = (v[0] * s, v[1] * s, v[2])
    for f, value in ((1, 0.0), (12, 1.0), (24, 0.2)):
        bulge.value = value
        bulge.keyframe_insert("value", frame=f)
    tube.modifiers.new("Armature", "ARMATURE").object = rig
    tube.modifiers.new("Subsurf", "SUBSURF").levels = 1
    # keyframes: the lower bone sways, the upper one bends
    pose = rig.pose.bones
    for b in pose:
        b.rotation_mode = "XYZ"
    for f, a, b in ((1, 0.0, 0.0), (8, 0.3, -0.9), (16, -0.2, 1.2), (24, 0.1, 0.0)):
        pose["lower"].rotation_euler = (a, 0, 0)
        pose["upper"].rotation_euler = (b, 0.3 * b, 0)
        pose["lower"].keyframe_insert("rotation_euler", frame=f)
        pose["upper"].keyframe_insert("rotation_euler", frame=f)
    rig.location = (0, 0, 0)
    rig.keyframe_insert("location", frame=1)
    rig.location = (1.0, 0.5, 0)
    rig.keyframe_insert("location", frame=24)
    return scene, tube


def evaluated(obj):
    dg = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(dg)
    m = ev.to_mesh()
    co = np.empty(len(m.vertices) * 3, dtype=np.float64)
    m.vertices.foreach_get("co", co)
    ev.to_mesh_clear()
    mw = np.array(ev.matrix_world)
    return co.reshape(-1, 3) @ mw[:3, :3].T + mw[:3, 3]


def main():
    scene, tube = build_scene()  # (loading the factory settings disables add-ons: enable it after)
    addon_utils.enable("dynmesh_blender", default_set=True)
    assert "dynmesh_blender" in bpy.context.preferences.addons, "the add-on did not enable"
    import dynmesh

    expected = {}
    for f in range(scene.frame_start, scene.frame_end + 1):
        scene.frame_set(f)
        expected[f] = evaluated(tube)
    v = expected[1].shape[0]
    assert v > 108, f"the subdivision surface was not evaluated ({v} vertices)"
    moved = max(np.abs(expected[f] - expected[1]).max() for f in expected)
    assert moved > 0.5, f"the rig hardly moves ({moved})"
    path = os.path.join(OUT, "tube.dmc")
    stream = {}

    def export():
        for o in bpy.context.selected_objects:
            o.select_set(False)
        tube.select_set(True)
        bpy.context.view_layer.objects.active = tube
        assert bpy.ops.export_scene.dynmesh(filepath=path, bits=12) == {"FINISHED"}
        data = open(path, "rb").read()
        d = dynmesh.Decoder(data)
        assert d.frame_count == 24 and d.vertex_count == v, (d.frame_count, d.vertex_count, v)
        assert abs(d.frame_rate - 24.0) < 1e-6 and d.timing == (1.0, 1.0), (d.frame_rate, d.timing)
        stream["step"] = d.step
        positions, _ = dynmesh.decode(data)
        bound = d.step * 1.001 + 1e-6
        for i, f in enumerate(range(1, 25)):
            err = np.abs(positions[i] - expected[f]).max()
            assert err <= bound, f"frame {f}: error {err} over the bound {bound}"

    def import_and_play():
        before = set(bpy.data.objects)
        assert bpy.ops.import_scene.dynmesh(filepath=path) == {"FINISHED"}
        (obj,) = set(bpy.data.objects) - before
        bound = stream["step"] * 1.001 + 1e-6
        # the timeline in order, then jumping backwards and forwards (each a seek)
        for f in list(range(1, 25)) + [20, 3, 17, 1, 24, 9]:
            scene.frame_set(f)
            co = np.empty(v * 3, dtype=np.float64)
            obj.data.vertices.foreach_get("co", co)
            err = np.abs(co.reshape(-1, 3) - expected[f]).max()
            assert err <= bound, f"frame {f}: the imported mesh is {err} away (bound {bound})"
        assert len(obj.data.polygons) == len(
            tube.evaluated_get(bpy.context.evaluated_depsgraph_get()).data.polygons
        )

    def broken_file_is_refused():
        bad = os.path.join(OUT, "broken.dmc")
        with open(bad, "wb") as f:
            f.write(open(path, "rb").read()[:40])
        try:
            bpy.ops.import_scene.dynmesh(filepath=bad)
        except RuntimeError as e:  # the operator's ERROR report raises in background mode
            assert "broken.dmc" in str(e), str(e)
        else:
            raise AssertionError("a truncated stream was imported")

    check("export the rigged tube", export)
    check("import and play the stream on the timeline", import_and_play)
    check("a truncated stream is refused with its name", broken_file_is_refused)


try:
    main()
except Exception:
    results.append(("setup", traceback.format_exc()))
    print(f"FAIL setup\n{traceback.format_exc()}")
failed = [n for n, e in results if e]
print(f"{len(results) - len(failed)} passed, {len(failed)} failed")
sys.exit(1 if failed else 0)
