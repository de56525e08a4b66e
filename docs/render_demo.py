# Renders a baked glTF from its `eye` camera with Cycles (CPU), for the README picture:
#   blender -b --factory-startup --python docs/render_demo.py -- out/demo.glb docs/demo.png [FRAME]
# FRAME (default: the frame Blender shows after the import) picks the frame of an animation.
import bpy, sys, numpy
if not hasattr(numpy, "bool") or numpy.bool is not bool:
    numpy.bool = bool
argv = sys.argv[sys.argv.index("--") + 1:]
src, out = argv[0], argv[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=src)
sc = bpy.context.scene
cam = [o for o in bpy.data.objects if o.type == 'CAMERA'][0]
sc.camera = cam
if len(argv) > 2:
    sc.frame_set(int(argv[2]))
sc.render.engine = 'CYCLES'
sc.cycles.samples = 16
sc.cycles.device = 'CPU'
sc.cycles.use_denoising = False
sc.view_layers[0].cycles.use_denoising = False
sc.render.resolution_x = 900
sc.render.resolution_y = 600
sc.render.filepath = out
world = bpy.data.worlds.new("w"); sc.world = world
world.use_nodes = True
world.node_tree.nodes["Background"].inputs[1].default_value = 1.5
bpy.ops.render.render(write_still=True)
