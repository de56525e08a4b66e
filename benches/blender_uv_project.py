"""Blender's UV Project modifier on the grid of `examples/surface_method_1m.rs`, for the README's
comparison (vertices per second of evaluating the modifier).

    blender -b --factory-startup -t 1 --python benches/blender_uv_project.py -- [RUNS] [CELLS]

Builds the same 1000 x 1000-cell grid over [-1, 1]^2 at z = 0.05 sin(3x) cos(2y) (the same
alternating-diagonal triangles, 2 000 000 faces, 1 002 001 vertices; `--quads` after `--` builds
the 1 000 000 quads instead), adds a perspective camera at the lamp (0.2, -0.15, 3) looking at
the slide centre with the slide's field of view (0.6 x 0.6 at a third of the way to the origin),
and a UV Project modifier with that camera as its projector (aspect 1 x 1). Then, RUNS times
(default 7), tags the object and times `depsgraph.update()` with the modifier on and with it off
(the cost of evaluating the object without it), interleaved, and prints medians of the wall
time and of the process's CPU time (`time.process_time`, less disturbed by a loaded machine).
The first UVs are checked against slidecast's map (u = (S - M).r / a + 1/2,
v = 1/2 - (S - M).w / b, glTF's v down; Blender's v is up) so both sides compute the same
projection.
"""

import math
import statistics
import sys
import time

import bpy
import numpy as np
from mathutils import Matrix, Vector

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
quads = "--quads" in argv
argv = [a for a in argv if not a.startswith("--")]
RUNS = int(argv[0]) if len(argv) > 0 else 7
CELLS = int(argv[1]) if len(argv) > 1 else 1000

LIGHT = np.array([0.2, -0.15, 3.0])
CENTER = LIGHT + (np.zeros(3) - LIGHT) / 3.0
SLIDE = 0.6


def build_grid(n):
    s = np.linspace(-1.0, 1.0, n + 1)
    x, y = np.meshgrid(s, s)  # row j = y index, column i = x index: vertex j * (n + 1) + i
    z = 0.05 * np.sin(3.0 * x) * np.cos(2.0 * y)
    co = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    i, j = i.ravel(), j.ravel()
    v = lambda a, b: b * (n + 1) + a
    if quads:
        faces = np.stack([v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)], axis=1)
    else:
        even = (i + j) % 2 == 0
        t1 = np.where(even[:, None],
                      np.stack([v(i, j), v(i + 1, j), v(i + 1, j + 1)], axis=1),
                      np.stack([v(i, j), v(i + 1, j), v(i, j + 1)], axis=1))
        t2 = np.where(even[:, None],
                      np.stack([v(i, j), v(i + 1, j + 1), v(i, j + 1)], axis=1),
                      np.stack([v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)], axis=1))
        faces = np.stack([t1, t2], axis=1).reshape(-1, 3)
    k = faces.shape[1]
    me = bpy.data.meshes.new("grid")
    me.vertices.add(len(co))
    me.vertices.foreach_set("co", co.astype(np.float32).ravel())
    me.loops.add(faces.size)
    me.loops.foreach_set("vertex_index", faces.astype(np.int32).ravel())
    me.polygons.add(len(faces))
    me.polygons.foreach_set("loop_start", (np.arange(len(faces)) * k).astype(np.int32))
    me.polygons.foreach_set("loop_total", np.full(len(faces), k, dtype=np.int32))
    me.update(calc_edges=True)
    me.uv_layers.new(name="UVMap")
    return me


def main():
    scene = bpy.context.scene
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    t = time.perf_counter()
    me = build_grid(CELLS)
    obj = bpy.data.objects.new("grid", me)
    scene.collection.objects.link(obj)
    build_s = time.perf_counter() - t

    f = CENTER - LIGHT
    d = np.linalg.norm(f)
    f = f / d
    up = np.array([0.0, 1.0, 0.0])
    w = up - f * up.dot(f)
    w /= np.linalg.norm(w)
    r = np.cross(f, w)
    cam_data = bpy.data.cameras.new("projector")
    cam_data.type = "PERSP"
    cam_data.sensor_fit = "HORIZONTAL"
    cam_data.angle = 2.0 * math.atan(0.5 * SLIDE / d)
    cam = bpy.data.objects.new("projector", cam_data)
    rot = Matrix([list(r), list(w), list(-f)]).transposed()  # camera X = r, Y = w, Z = -f
    cam.matrix_world = Matrix.Translation(Vector(LIGHT)) @ rot.to_4x4()
    scene.collection.objects.link(cam)

    mod = obj.modifiers.new("UVProject", "UV_PROJECT")
    mod.uv_layer = "UVMap"
    mod.projector_count = 1
    mod.projectors[0].object = cam
    mod.aspect_x = mod.aspect_y = 1.0
    mod.scale_x = mod.scale_y = 1.0

    dg = bpy.context.evaluated_depsgraph_get()
    dg.update()

    # Same projection as slidecast's? Compare the first faces' UVs with the slide map.
    ev = obj.evaluated_get(dg)
    em = ev.data
    uvs = em.uv_layers["UVMap"].data
    worst = 0.0
    checked = 0
    for li in range(0, min(len(em.loops), 3_000_000), 997):
        p = np.array(em.vertices[em.loops[li].vertex_index].co)
        q = p - LIGHT
        s = d / q.dot(f)
        if s <= 0.0 or s > 1.0:
            continue
        sp = LIGHT + q * s - CENTER
        u, v = sp.dot(r) / SLIDE + 0.5, 0.5 - sp.dot(w) / SLIDE
        bu, bv = uvs[li].uv
        worst = max(worst, abs(bu - u), abs((1.0 - bv) - v))
        checked += 1
    n_v, n_f, n_l = len(me.vertices), len(me.polygons), len(me.loops)

    on, off = [], []
    cpu_on, cpu_off = [], []
    for run in range(RUNS):
        for enabled in ([True, False] if run % 2 == 0 else [False, True]):
            mod.show_viewport = enabled
            dg.update()
            obj.update_tag(refresh={"DATA"})
            t, c = time.perf_counter(), time.process_time()
            dg.update()
            s, c = time.perf_counter() - t, time.process_time() - c
            (on if enabled else off).append(s)
            (cpu_on if enabled else cpu_off).append(c)
    mod.show_viewport = True
    dg.update()
    t = time.perf_counter()
    tm = obj.evaluated_get(dg).to_mesh()
    to_mesh_s = time.perf_counter() - t
    assert len(tm.uv_layers) >= 1
    obj.evaluated_get(dg).to_mesh_clear()

    threads = sys.argv[sys.argv.index("-t") + 1] if "-t" in sys.argv else "default"
    print(f"BLENDER {bpy.app.version_string}, -t {threads}, "
          f"{'quads' if quads else 'triangles'}: {n_v} vertices, {n_f} faces, {n_l} loops, build {build_s:.2f} s")
    print(f"UV check: {checked} face corners inside the slide, largest |UV - slidecast's| = {worst:.2e}")
    m_on, m_off = statistics.median(on), statistics.median(off)
    print(f"| Blender UV Project ({'quads' if quads else 'triangles'}, median of {RUNS}) | seconds | M vertices/s |")
    print("|---|---|---|")
    print(f"| depsgraph update, modifier on | {m_on:.4f} | {n_v / m_on / 1e6:.2f} |")
    print(f"| depsgraph update, modifier off | {m_off:.4f} | - |")
    print(f"| difference (the modifier alone) | {m_on - m_off:.4f} | {n_v / max(m_on - m_off, 1e-9) / 1e6:.2f} |")
    print(f"| to_mesh() of the evaluated mesh (once) | {to_mesh_s:.4f} | - |")
    c_on, c_off = statistics.median(cpu_on), statistics.median(cpu_off)
    print(f"| CPU (process_time): update, modifier on | {c_on:.4f} | {n_v / c_on / 1e6:.2f} |")
    print(f"| CPU (process_time): update, modifier off | {c_off:.4f} | - |")
    print(f"| CPU (process_time): the modifier alone | {c_on - c_off:.4f} | {n_v / max(c_on - c_off, 1e-9) / 1e6:.2f} |")
    print("all on :", " ".join(f"{x:.4f}" for x in on))
    print("all off:", " ".join(f"{x:.4f}" for x in off))


main()
