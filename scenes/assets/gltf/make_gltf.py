# Builds the glTF test assets with Blender's own glTF exporter:
#
#   blender -b --factory-startup --python scenes/assets/gltf/make_gltf.py
#
# (Debian's `blender` package; its exporter needs `python3-numpy`.) It writes, next to
# this script:
#
# - rig.glb: a car (an empty) driving along a curved path with its body, four wheels
#   spinning about their axles and a glowing tail light parented to it; a ground with
#   an image texture (../bricks.png); a glass ball (transmission, IOR); a gold ball
#   (metallic, rough); a point and a sun light; a camera whose focal length is keyed
#   from 35 to 50 mm. 24 fps, frames 1-25, sampled by the exporter into LINEAR keys at
#   every frame: one animation, "Animation". glTF 2.0 itself keys only node TRS, and
#   Blender 3.4's exporter keeps the lens at frame 1's value; this script then adds the
#   lens keys as a KHR_animation_pointer channel on the camera's yfov, as Blender 4.2's
#   exporter writes them.
# - keys.glb: three cubes keyed on x from 0 to 2 over frames 1-25 (and back at 49),
#   with Blender's CONSTANT, LINEAR and BEZIER interpolation, exported unsampled: STEP,
#   LINEAR and CUBICSPLINE channels; a fourth cube turns about y with LINEAR keys.
#
# The files are committed; rerun the script only to change them.

import math
import os

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
ASSETS = os.path.dirname(HERE)


def reset():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = 24
    scene.frame_start = 1
    scene.frame_end = 25
    return scene


def material(name, color, metallic=0.0, roughness=0.5, transmission=0.0, ior=1.45):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes["Principled BSDF"]
    p.inputs["Base Color"].default_value = (*color, 1.0)
    p.inputs["Metallic"].default_value = metallic
    p.inputs["Roughness"].default_value = roughness
    p.inputs["Transmission"].default_value = transmission
    p.inputs["IOR"].default_value = ior
    return m


def textured(name, image_path):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nodes = m.node_tree.nodes
    p = nodes["Principled BSDF"]
    p.inputs["Roughness"].default_value = 0.9
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = bpy.data.images.load(image_path)
    m.node_tree.links.new(tex.outputs["Color"], p.inputs["Base Color"])
    return m


def key_linear(obj):
    if obj.animation_data and obj.animation_data.action:
        for fc in obj.animation_data.action.fcurves:
            for k in fc.keyframe_points:
                k.interpolation = "LINEAR"


def rig():
    scene = reset()
    # Ground: a 12 x 12 plane, its uvs tiled 3 times.
    bpy.ops.mesh.primitive_plane_add(size=12.0, location=(0, 0, 0))
    ground = bpy.context.object
    ground.name = "Ground"
    for loop in ground.data.uv_layers.active.data:
        loop.uv = (loop.uv[0] * 3.0, loop.uv[1] * 3.0)
    ground.data.materials.append(textured("Bricks", os.path.join(ASSETS, "bricks.png")))

    # Car: an empty driving from x = -3 to x = 3 while swinging 1 unit in y (Blender's
    # z-up coordinates), carrying the body (a box 2 long, 1 wide, 0.6 tall), the wheels
    # and the tail light. (The rig's root is unscaled: a non-uniform scale on a parent
    # would shear its spinning children.)
    car = bpy.data.objects.new("Car", None)
    scene.collection.objects.link(car)
    for frame, x, y in [(1, -3.0, 0.0), (13, 0.0, 1.0), (25, 3.0, 0.0)]:
        car.location = (x, y, 0.7)
        car.keyframe_insert("location", frame=frame)
    key_linear(car)
    bpy.ops.mesh.primitive_cube_add(size=1.0)
    body = bpy.context.object
    body.name = "Body"
    body.parent = car
    body.scale = (2.0, 1.0, 0.6)
    body.data.materials.append(material("Paint", (0.8, 0.1, 0.05), roughness=0.4))

    # Wheels: radius 0.35, spinning two turns over the shot about their axles.
    black = material("Rubber", (0.02, 0.02, 0.02), roughness=0.8)
    for i, (x, y) in enumerate([(-0.6, -0.55), (0.6, -0.55), (-0.6, 0.55), (0.6, 0.55)]):
        bpy.ops.mesh.primitive_cylinder_add(radius=0.35, depth=0.2, vertices=24)
        w = bpy.context.object
        w.name = f"Wheel{i}"
        w.data.materials.append(black)
        w.parent = car
        w.location = (x, y, -0.35)
        w.rotation_euler = (math.pi / 2, 0.0, 0.0)
        w.keyframe_insert("rotation_euler", frame=1)
        w.rotation_euler = (math.pi / 2, 4.0 * math.pi, 0.0)
        w.keyframe_insert("rotation_euler", frame=25)
        key_linear(w)

    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(-1.5, 2.5, 0.6), segments=48, ring_count=24)
    glass = bpy.context.object
    glass.name = "GlassBall"
    bpy.ops.object.shade_smooth()
    glass.data.materials.append(material("Glass", (1.0, 1.0, 1.0), roughness=0.0, transmission=1.0, ior=1.45))

    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(1.5, 2.5, 0.6), segments=48, ring_count=24)
    gold = bpy.context.object
    gold.name = "GoldBall"
    bpy.ops.object.shade_smooth()
    gold.data.materials.append(material("Gold", (1.0, 0.71, 0.29), metallic=1.0, roughness=0.2))

    # A glowing tail light on the body (emission with a strength above 1).
    bpy.ops.mesh.primitive_cube_add(size=1.0)
    tail = bpy.context.object
    tail.name = "TailLight"
    tail.parent = car
    tail.location = (-1.0, 0.0, 0.06)
    tail.scale = (0.04, 0.6, 0.12)
    glow = material("Glow", (0.0, 0.0, 0.0))
    p = glow.node_tree.nodes["Principled BSDF"]
    p.inputs["Emission"].default_value = (1.0, 0.2, 0.05, 1.0)
    p.inputs["Emission Strength"].default_value = 4.0
    tail.data.materials.append(glow)

    lamp = bpy.data.lights.new("Lamp", "POINT")
    lamp.energy = 800.0
    lamp.color = (1.0, 0.9, 0.8)
    lamp_obj = bpy.data.objects.new("Lamp", lamp)
    lamp_obj.location = (2.0, -2.0, 4.0)
    scene.collection.objects.link(lamp_obj)

    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy = 2.0
    sun_obj = bpy.data.objects.new("Sun", sun)
    sun_obj.rotation_euler = (math.radians(40.0), 0.0, math.radians(30.0))
    scene.collection.objects.link(sun_obj)

    cam = bpy.data.cameras.new("Camera")
    cam.lens = 35.0
    cam.keyframe_insert("lens", frame=1)
    cam.lens = 50.0
    cam.keyframe_insert("lens", frame=25)
    cam_obj = bpy.data.objects.new("Camera", cam)
    cam_obj.location = (0.0, -9.0, 3.5)
    cam_obj.rotation_euler = (math.radians(72.0), 0.0, 0.0)
    scene.collection.objects.link(cam_obj)
    scene.camera = cam_obj
    scene.render.resolution_x = 640
    scene.render.resolution_y = 360

    # The vertical field of view at every frame (sensor fit AUTO: the 36 mm sensor
    # spans the wider side, here the width).
    aspect = scene.render.resolution_x / scene.render.resolution_y
    yfovs = []
    for frame in range(scene.frame_start, scene.frame_end + 1):
        scene.frame_set(frame)
        yfovs.append((frame / scene.render.fps, 2.0 * math.atan(18.0 / (cam.lens * aspect))))
    scene.frame_set(scene.frame_start)

    bpy.ops.export_scene.gltf(
        filepath=os.path.join(HERE, "rig.glb"),
        export_format="GLB",
        export_cameras=True,
        export_lights=True,
        export_apply=True,
        export_nla_strips=False,
        export_force_sampling=True,
    )
    add_yfov_keys(os.path.join(HERE, "rig.glb"), yfovs)


def add_yfov_keys(path, keys):
    """Appends a KHR_animation_pointer channel keying camera 0's yfov to the GLB."""
    import json
    import struct

    data = open(path, "rb").read()
    json_len = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + json_len])
    bin_off = 20 + json_len
    bin_len = struct.unpack_from("<I", data, bin_off)[0]
    blob = bytearray(data[bin_off + 8 : bin_off + 8 + bin_len])

    def accessor(values, ty):
        while len(blob) % 4:
            blob.append(0)
        offset = len(blob)
        blob.extend(struct.pack(f"<{len(values)}f", *values))
        doc["bufferViews"].append({"buffer": 0, "byteOffset": offset, "byteLength": 4 * len(values)})
        a = {"bufferView": len(doc["bufferViews"]) - 1, "componentType": 5126,
             "count": len(values), "type": ty}
        if ty == "SCALAR":
            a["min"], a["max"] = [min(values)], [max(values)]
        doc["accessors"].append(a)
        return len(doc["accessors"]) - 1

    times = accessor([t for t, _ in keys], "SCALAR")
    fovs = accessor([v for _, v in keys], "SCALAR")
    anim = doc["animations"][0]
    anim["samplers"].append({"input": times, "output": fovs, "interpolation": "LINEAR"})
    anim["channels"].append({
        "sampler": len(anim["samplers"]) - 1,
        "target": {"path": "pointer", "extensions": {
            "KHR_animation_pointer": {"pointer": "/cameras/0/perspective/yfov"}}},
    })
    doc.setdefault("extensionsUsed", []).append("KHR_animation_pointer")
    while len(blob) % 4:
        blob.append(0)
    doc["buffers"][0]["byteLength"] = len(blob)
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    out = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + 8 + len(blob))
    out += struct.pack("<I4s", len(text), b"JSON") + text
    out += struct.pack("<I4s", len(blob), b"BIN\0") + bytes(blob)
    open(path, "wb").write(out)


def keys():
    reset()
    for i, kind in enumerate(["CONSTANT", "LINEAR", "BEZIER"]):
        bpy.ops.mesh.primitive_cube_add(size=0.5, location=(0, 0, 0))
        cube = bpy.context.object
        cube.name = kind.capitalize()
        for frame, x in [(1, 0.0), (25, 2.0), (49, 0.0)]:
            cube.location = (x, i * 1.0, 0.0)
            cube.keyframe_insert("location", frame=frame)
        for fc in cube.animation_data.action.fcurves:
            for k in fc.keyframe_points:
                k.interpolation = kind
    bpy.ops.mesh.primitive_cube_add(size=0.5, location=(0, 3.0, 0))
    turn = bpy.context.object
    turn.name = "Turn"
    turn.rotation_euler = (0.0, 0.0, 0.0)
    turn.keyframe_insert("rotation_euler", frame=1)
    turn.rotation_euler = (0.0, 0.0, math.radians(90.0))
    turn.keyframe_insert("rotation_euler", frame=25)
    key_linear(turn)
    bpy.context.scene.frame_end = 49
    bpy.ops.export_scene.gltf(
        filepath=os.path.join(HERE, "keys.glb"),
        export_format="GLB",
        export_nla_strips=False,
        export_force_sampling=False,
        export_optimize_animation_size=False,
    )


rig()
keys()
