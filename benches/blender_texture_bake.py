# Blender 3.4 Cycles bake of a projector's slide into a 200 x 200-quad sheet's UV texture:
# UV Project modifier onto a second UV map, an emission material through it, EMIT bake into a
# same-size image, one thread, 1 sample. Prints BAKE_SECONDS.
import bpy, sys, time, math
size = int(sys.argv[sys.argv.index("--") + 1])
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.mesh.primitive_grid_add(x_subdivisions=200, y_subdivisions=200, size=14)
obj = bpy.context.active_object
me = obj.data
print("FACES", len(me.polygons))
me.uv_layers.new(name="proj")
cam = bpy.data.objects.new("proj", bpy.data.cameras.new("proj"))
bpy.context.scene.collection.objects.link(cam)
cam.location = (0, -11, 10)
d = (0, 4.95, -4.5)
cam.rotation_euler = (math.atan2(math.hypot(d[0], d[1]), -d[2]), 0, 0)
mod = obj.modifiers.new("uvp", 'UV_PROJECT')
mod.uv_layer = "proj"
mod.projector_count = 1
mod.projectors[0].object = cam
mod.aspect_x, mod.aspect_y = 4.0, 3.0
slide = bpy.data.images.new("slide", 1024, 768)
slide.generated_type = 'COLOR_GRID'
mat = bpy.data.materials.new("m"); mat.use_nodes = True
nt = mat.node_tree; nodes = nt.nodes
for n in list(nodes):
    nodes.remove(n)
out = nodes.new('ShaderNodeOutputMaterial')
em = nodes.new('ShaderNodeEmission')
tex = nodes.new('ShaderNodeTexImage'); tex.image = slide; tex.extension = 'CLIP'
uv = nodes.new('ShaderNodeUVMap'); uv.uv_map = "proj"
nt.links.new(uv.outputs['UV'], tex.inputs['Vector'])
nt.links.new(tex.outputs['Color'], em.inputs['Color'])
nt.links.new(em.outputs['Emission'], out.inputs['Surface'])
target = nodes.new('ShaderNodeTexImage')
target.image = bpy.data.images.new("bake", size, size)
nodes.active = target
me.materials.append(mat)
me.uv_layers.active = me.uv_layers["UVMap"]
sc = bpy.context.scene
sc.render.engine = 'CYCLES'
sc.cycles.device = 'CPU'
sc.cycles.samples = 1
sc.render.threads_mode = 'FIXED'
sc.render.threads = 1
bpy.context.view_layer.objects.active = obj
obj.select_set(True)
t = time.time()
bpy.ops.object.bake(type='EMIT')
print("BAKE_SECONDS", time.time() - t)
