# Installs blender/slidecast_import.py the way a user does (Preferences > Add-ons > Install, then
# enable), imports one file through its operator (File > Import > slidecast) and prints what the
# scene then is as one line "SLIDECAST_ADDON_REPORT {json}".
# Usage: BLENDER_USER_SCRIPTS=DIR blender -b --factory-startup --python viewer_blender.py -- \
#          ADDON FILE SLIDECAST_PROGRAM
# (FILE: a .glb/.gltf bake or a .toml scene, baked by SLIDECAST_PROGRAM set in the add-on's
# preferences.) Exit status 1 with "SLIDECAST_ADDON_FAILED reason" when anything fails.
import json
import sys

import addon_utils
import bpy


def fail(reason):
    print("SLIDECAST_ADDON_FAILED " + str(reason))
    sys.stdout.flush()
    sys.exit(1)


def main():
    argv = sys.argv
    if "--" not in argv or len(argv) < argv.index("--") + 4:
        fail("usage: blender -b --python viewer_blender.py -- ADDON FILE SLIDECAST_PROGRAM")
    addon, path, program = argv[argv.index("--") + 1 :][:3]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if "FINISHED" not in bpy.ops.preferences.addon_install(filepath=addon, overwrite=True):
        fail("addon_install did not finish")
    mod = addon_utils.enable("slidecast_import", default_set=True)
    if mod is None:
        fail("the add-on did not enable")
    prefs = bpy.context.preferences.addons["slidecast_import"].preferences
    prefs.slidecast_path = program
    registered = hasattr(bpy.types, "IMPORT_SCENE_OT_slidecast")
    menu = [f.__name__ for f in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()]
    try:
        result = bpy.ops.import_scene.slidecast(filepath=path)
    except Exception as e:  # the operator reports errors; an exception is a failure to report
        result = {"EXCEPTION: " + repr(e)}
    scene = bpy.context.scene
    # which meshes show (world scale > 0) at each frame of the range
    visible = []
    for f in range(scene.frame_start, scene.frame_end + 1):
        scene.frame_set(f)
        visible.append(
            sorted(o.name for o in bpy.data.objects if o.type == "MESH" and o.matrix_world.to_scale()[0] > 0.5)
        )
    lights = {o.name: o.data.energy for o in bpy.data.objects if o.type == "LIGHT"}
    report = {
        "registered": registered,
        "menu": menu,
        "result": sorted(result),
        "fps": scene.render.fps,
        "fps_base": scene.render.fps_base,
        "frame_start": scene.frame_start,
        "frame_end": scene.frame_end,
        "resolution": [scene.render.resolution_x, scene.render.resolution_y],
        "camera": scene.camera.name if scene.camera else None,
        "view_transform": scene.view_settings.view_transform,
        "objects": sorted(o.name for o in bpy.data.objects),
        "visible": visible,
        "light_energy": lights,
    }
    print("SLIDECAST_ADDON_REPORT " + json.dumps(report))
    sys.stdout.flush()


main()
