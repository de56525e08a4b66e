# slidecast for Blender: File > Import > slidecast (.glb/.gltf/.toml).
#
# Install: Edit > Preferences > Add-ons > Install..., pick this file, tick "Import-Export:
# slidecast". It imports a slidecast bake with Blender's own glTF importer and then sets what
# the bake says (the asset's extras "slidecast": fps, frames, aspect):
#   - the scene's frame rate (before the import, which places key t at frame t * fps),
#   - the frame range 0 .. frames - 1,
#   - the render resolution to the eye's aspect (height kept, 1080 by default),
#   - the active camera: the object "eye",
#   - the Standard view transform (Filmic, Blender's default, changes the baked colours),
#   - for a fractional fps (23.976), the imported keys moved to frame t * fps (the importer
#     places them at t * round(fps)),
#   - the projectors' spot lights (`projector:*`) to the power at which Blender renders them as
#     bright as three.js does (the importer divides candela by 683 lm/W: a light of I cd becomes
#     4 pi I W here, 683 times what the importer gives).
# Given a scene file (.toml), it first runs `slidecast bake SCENE -o <temporary>.glb` with the
# slidecast program named in the add-on's preferences (default: `slidecast` on the PATH; the
# environment variable SLIDECAST_BIN overrides both).
#
# The functions below the operator work without the UI too (tests/viewer_blender.py uses them).
import json
import os
import shutil
import struct
import subprocess
import tempfile

import bpy
from bpy.props import StringProperty
from bpy_extras.io_utils import ImportHelper

bl_info = {
    "name": "slidecast",
    "author": "slidecast",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import > slidecast (.glb/.gltf/.toml)",
    "description": "Import a slidecast bake (or bake a scene file) with its frame rate, range, "
    "resolution, camera and the Standard view transform",
    "category": "Import-Export",
}

GLB_MAGIC = 0x46546C67  # "glTF"
JSON_CHUNK = 0x4E4F534A  # "JSON"


def read_gltf_json(path):
    """The glTF JSON of a .glb or .gltf file, as a dict."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) >= 20 and struct.unpack_from("<I", data, 0)[0] == GLB_MAGIC:
        length, kind = struct.unpack_from("<II", data, 12)
        if kind != JSON_CHUNK:
            raise ValueError(f"{path}: the first GLB chunk is not JSON")
        return json.loads(data[20 : 20 + length].decode("utf-8"))
    return json.loads(data.decode("utf-8"))


def slidecast_settings(path):
    """The asset's extras "slidecast" ({"fps", "frames", "aspect", ...}) or {} for a file
    slidecast did not write."""
    return settings_of(read_gltf_json(path))


def settings_of(doc):
    """The asset's extras "slidecast" of a glTF document, or {}."""
    extras = doc.get("asset", {}).get("extras") or {}
    settings = extras.get("slidecast") if isinstance(extras, dict) else None
    return settings if isinstance(settings, dict) else {}


def set_frame_rate(scene, fps):
    """fps as Blender's integer fps and fps_base (fps = render.fps / render.fps_base)."""
    whole = max(1, round(fps))
    scene.render.fps = whole
    scene.render.fps_base = whole / fps


def retime_actions(actions, factor):
    """Multiplies the frame of every key (and its handles) of `actions` by `factor`."""
    for action in actions:
        for fc in action.fcurves:
            for k in fc.keyframe_points:
                k.co.x *= factor
                k.handle_left.x *= factor
                k.handle_right.x *= factor
            fc.update()


def light_as_in_threejs(doc):
    """Sets each imported `projector:*` spot light to 4 pi I W, I its candela in the file."""
    lights = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    for node in doc.get("nodes", []):
        ext = node.get("extensions", {}).get("KHR_lights_punctual")
        name = node.get("name", "")
        if ext is None or not name.startswith("projector:"):
            continue
        ob = bpy.data.objects.get(name)
        if ob is not None and ob.type == "LIGHT" and ext.get("light", -1) < len(lights):
            ob.data.energy = 4.0 * 3.141592653589793 * float(lights[ext["light"]].get("intensity", 1.0))


def apply_settings(scene, settings, height=None):
    """Frame range, resolution, active camera and view transform from `settings`; the frame rate
    is set before the import (set_frame_rate)."""
    frames = int(settings.get("frames", 1))
    scene.frame_start = 0
    scene.frame_end = max(0, frames - 1)
    scene.frame_set(0)
    aspect = settings.get("aspect")
    if aspect:
        h = height or scene.render.resolution_y or 1080
        scene.render.resolution_y = h
        scene.render.resolution_x = max(1, round(h * float(aspect)))
        scene.render.resolution_percentage = 100
    eye = bpy.data.objects.get("eye")
    if eye is not None and eye.type == "CAMERA":
        scene.camera = eye
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"


def slidecast_program(context=None):
    """The slidecast program: $SLIDECAST_BIN, else the add-on's preference, else `slidecast`."""
    env = os.environ.get("SLIDECAST_BIN")
    if env:
        return env
    if context is not None:
        addon = context.preferences.addons.get(__name__)
        if addon is not None and addon.preferences.slidecast_path:
            return addon.preferences.slidecast_path
    return "slidecast"


def bake_scene(program, scene_file, out_dir):
    """Runs `program bake scene_file -o out_dir/<stem>.glb`; returns the .glb's path. Raises
    RuntimeError with slidecast's messages when the bake fails."""
    stem = os.path.splitext(os.path.basename(scene_file))[0]
    out = os.path.join(out_dir, stem + ".glb")
    if shutil.which(program) is None and not os.path.isfile(program):
        raise RuntimeError(f"slidecast program {program!r} not found (set it in the add-on's preferences)")
    run = subprocess.run([program, "bake", scene_file, "-o", out], capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"slidecast bake failed (exit {run.returncode}):\n{run.stderr.strip()}")
    return out


def _numpy_bool_for_old_importers():
    """Blender 3.4's glTF importer uses numpy.bool, which numpy 1.24 removed (Debian 12 ships
    Blender 3.4 with numpy 1.24): give it back as the builtin it was."""
    try:
        import numpy

        if getattr(numpy, "bool", None) is not bool:
            numpy.bool = bool
    except Exception:
        pass


def import_slidecast(context, path, program=None):
    """Imports a .glb/.gltf bake, or bakes a .toml scene first; returns the settings applied."""
    scene = context.scene
    tmp = None
    try:
        if path.lower().endswith(".toml"):
            tmp = tempfile.mkdtemp(prefix="slidecast-")
            path = bake_scene(program or slidecast_program(context), path, tmp)
        doc = read_gltf_json(path)
        settings = settings_of(doc)
        _numpy_bool_for_old_importers()
        if "fps" in settings:
            set_frame_rate(scene, float(settings["fps"]))
        before = set(bpy.data.actions)
        result = bpy.ops.import_scene.gltf(filepath=path)
        if "FINISHED" not in result:
            raise RuntimeError(f"Blender's glTF importer did not finish: {result}")
        if "fps" in settings and float(settings["fps"]) != scene.render.fps:
            new = [a for a in bpy.data.actions if a not in before]
            retime_actions(new, float(settings["fps"]) / scene.render.fps)
        if settings:
            light_as_in_threejs(doc)
        apply_settings(scene, settings)
        return settings
    finally:
        # the importer packs the images into the .blend, so the temporary bake may go
        if tmp is not None:
            for im in bpy.data.images:
                if im.filepath and os.path.abspath(bpy.path.abspath(im.filepath)).startswith(tmp):
                    im.pack()
            shutil.rmtree(tmp, ignore_errors=True)


class SlidecastPreferences(bpy.types.AddonPreferences):
    bl_idname = __name__

    slidecast_path: StringProperty(
        name="slidecast program",
        description="The slidecast executable that bakes scene files (empty: slidecast on the PATH)",
        subtype="FILE_PATH",
        default="",
    )

    def draw(self, context):
        self.layout.prop(self, "slidecast_path")


class IMPORT_SCENE_OT_slidecast(bpy.types.Operator, ImportHelper):
    """Import a slidecast bake (.glb/.gltf), or bake a slidecast scene (.toml) and import it"""

    bl_idname = "import_scene.slidecast"
    bl_label = "Import slidecast"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.glb;*.gltf;*.toml", options={"HIDDEN"})

    def execute(self, context):
        try:
            settings = import_slidecast(context, self.filepath)
        except Exception as e:  # shown to the user, not a traceback
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if not settings:
            self.report({"WARNING"}, "no slidecast settings in the file: imported as plain glTF")
        return {"FINISHED"}


def menu_import(self, context):
    self.layout.operator(IMPORT_SCENE_OT_slidecast.bl_idname, text="slidecast (.glb/.gltf/.toml)")


CLASSES = (SlidecastPreferences, IMPORT_SCENE_OT_slidecast)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.TOPBAR_MT_file_import.append(menu_import)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)


if __name__ == "__main__":
    register()
