# Blender 3.4 Cycles bake of a projector's slide into a 200 x 200-quad sheet's UV texture:
# UV Project modifier onto a second UV map, an emission material through it, EMIT bake into a
# same-size image, one thread, 1 sample, no denoising. Prints BAKE_SECONDS (wall) and BAKE_CPU_SECONDS (the
# process's user + sys time over the bake alone).
#   blender -b --factory-startup --python benches/blender_texture_bake.py -- SIZE \
#       [--quads N] [--slide PNG] [--out PNG]
# --quads: the grid's quads per side (default 200); --slide: the picture (default Blender's
# 1024 x 768 colour grid); --out: save the baked image there (8-bit sRGB PNG).
import array, bpy, sys, time, math
args = sys.argv[sys.argv.index("--") + 1:]
size = int(args[0])
def opt(name, default):
    return args[args.index(name) + 1] if name in args else default
quads = int(opt("--quads", 200))
slide_path = opt("--slide", None)
out_path = opt("--out", None)
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.mesh.primitive_grid_add(x_subdivisions=quads, y_subdivisions=quads, size=14)
obj = bpy.context.active_object
me = obj.data
print("FACES", len(me.polygons))
me.uv_layers.new(name="proj")
cam = bpy.data.objects.new("proj", bpy.data.cameras.new("proj"))
bpy.context.scene.collection.objects.link(cam)
cam.location = (0, -11, 10)
d = (0, 4.95, -4.5)
cam.rotation_euler = (math.atan2(math.hypot(d[0], d[1]), -d[2]), 0, 0)
# the slide of scenes/plane.toml: 4 m wide at |LM| = |d| from the lamp (36 mm sensor)
cam.data.sensor_fit = 'HORIZONTAL'
cam.data.lens = 36.0 / 2 * math.sqrt(sum(x * x for x in d)) / 2.0
mod = obj.modifiers.new("uvp", 'UV_PROJECT')
mod.uv_layer = "proj"
mod.projector_count = 1
mod.projectors[0].object = cam
mod.aspect_x, mod.aspect_y = 4.0, 3.0
if slide_path:
    slide = bpy.data.images.load(slide_path)
else:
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
# Cycles denoises by default; this Blender is built without OpenImageDenoiser, and with
# denoising on the bake "succeeds" but leaves the image black (seen in earlier runs).
sc.cycles.use_denoising = False
bpy.context.view_layer.cycles.use_denoising = False
sc.render.threads_mode = 'FIXED'
sc.render.threads = 1
bpy.context.view_layer.objects.active = obj
obj.select_set(True)
t, c = time.time(), time.process_time()
bpy.ops.object.bake(type='EMIT')
print("BAKE_SECONDS", time.time() - t)
print("BAKE_CPU_SECONDS", time.process_time() - c)
# fail loudly on a bake that did not happen: the slide must light part of the sheet
# (read with foreach_get; counted over every k-th texel, some 10^5 of them, so a 4096^2 image
# takes no longer to check than to bake)
npx = size * size
baked = array.array('f', bytes(16 * npx))
target.image.pixels.foreach_get(baked)
stride = max(1, npx // 100003)
seen = range(0, npx, stride)
lit = sum(1 for k in seen if max(baked[4 * k], baked[4 * k + 1], baked[4 * k + 2]) > 0.0)
mean = 255.0 * sum(baked[4 * k] for k in seen) / len(seen)
print("BLENDER_IMAGE lit %d of %d texels seen (every %d-th), mean red %.2f (8-bit)" % (lit, len(seen), stride, mean))
if lit < len(seen) // 50:
    print("BLENDER_BAKE_BLACK: the baked image is (nearly) black", file=sys.stderr)
    sys.exit(1)
if out_path:
    img = target.image
    img.filepath_raw = out_path
    img.file_format = 'PNG'
    img.save()
# --compare OURS.png (with --out): the texture error of Blender's per-vertex UV projection.
# 1. In slide texels, analytically: at each texel centre of the sheet (its own UVs: x, y over
#    -7..7), the slide UV Blender interpolates linearly over the triangle (the UV Project
#    modifier's per-vertex UVs, read back from the evaluated mesh; each quad split along its
#    first diagonal) against the exact central projection from the lamp; max and mean over the
#    texels whose exact UV lies inside the slide.
# 2. In 8-bit units, Blender's baked image against ours (slidecast's PNG of the same job):
#    mean and max absolute difference over the same texels, all three channels.
ours_path = opt("--compare", None)
if ours_path:
    L = (0.0, -11.0, 10.0)
    dn = math.sqrt(sum(x * x for x in d))
    fw = tuple(x / dn for x in d)
    M = tuple(L[k] + d[k] for k in range(3))
    # up: world Z made orthogonal to forward; right = forward x up
    z = (0.0, 0.0, 1.0)
    zf = sum(z[k] * fw[k] for k in range(3))
    up = tuple(z[k] - fw[k] * zf for k in range(3))
    un = math.sqrt(sum(x * x for x in up))
    up = tuple(x / un for x in up)
    right = (fw[1] * up[2] - fw[2] * up[1], fw[2] * up[0] - fw[0] * up[2], fw[0] * up[1] - fw[1] * up[0])
    W, H = 4.0, 3.0
    def exact(p):
        dd = tuple(p[k] - L[k] for k in range(3))
        den = sum(dd[k] * fw[k] for k in range(3))
        num = sum((M[k] - L[k]) * fw[k] for k in range(3))
        s = num / den
        q = tuple(L[k] + dd[k] * s - M[k] for k in range(3))
        u = sum(q[k] * right[k] for k in range(3)) / W + 0.5
        v = sum(q[k] * up[k] for k in range(3)) / H + 0.5  # Blender's v: up
        return u, v
    dg = bpy.context.evaluated_depsgraph_get()
    em = obj.evaluated_get(dg).data
    proj = em.uv_layers["proj"].data
    own = em.uv_layers["UVMap"].data
    # per grid vertex (i, j): Blender's projected UV, keyed by its own UV
    vuv = {}
    for poly in em.polygons:
        for li in poly.loop_indices:
            o = own[li].uv
            vuv[(round(o[0] * quads), round(o[1] * quads))] = tuple(proj[li].uv)
    sw, sh = slide.size
    ours = bpy.data.images.load(ours_path)
    op = list(ours.pixels)
    bp = baked
    errs, diffs = [], []
    for j in range(size):
        for i in range(size):
            u, v = (i + 0.5) / size, (j + 0.5) / size  # Blender's image: row 0 at the bottom
            p = (-7.0 + 14.0 * u, -7.0 + 14.0 * v, 0.0)
            eu, ev = exact(p)
            if not (0.0 <= eu <= 1.0 and 0.0 <= ev <= 1.0):
                continue
            gx, gy = u * quads, v * quads
            qi, qj = min(int(gx), quads - 1), min(int(gy), quads - 1)
            fx, fy = gx - qi, gy - qj
            a, b, c, e = vuv[(qi, qj)], vuv[(qi + 1, qj)], vuv[(qi + 1, qj + 1)], vuv[(qi, qj + 1)]
            if fx >= fy:  # triangle a b c
                w = (1 - fx, fx - fy, fy); t = (a, b, c)
            else:  # triangle a c e
                w = (1 - fy, fx, fy - fx); t = (a, c, e)
            bu = sum(w[k] * t[k][0] for k in range(3))
            bv = sum(w[k] * t[k][1] for k in range(3))
            errs.append(math.hypot((bu - eu) * sw, (bv - ev) * sh))
            k = 4 * (j * size + i)
            for ch in range(3):
                diffs.append(abs(bp[k + ch] - op[k + ch]) * 255.0)
    print("UV_ERROR_SLIDE_TEXELS max %.3f mean %.3f over %d lit texels" % (max(errs), sum(errs) / len(errs), len(errs)))
    print("IMAGE_DIFF_8BIT max %.1f mean %.2f" % (max(diffs), sum(diffs) / len(diffs)))
