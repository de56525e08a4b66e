//! Tests of the mesh loaders: the sample meshes under `meshes/`, hand-written OBJ and glTF files
//! (temp files), clean-up and errors.

use super::*;
use std::collections::HashMap;
use std::fs::File;
use std::io::Write as _;

fn sample(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("meshes")
        .join(name)
}

/// Asserts `|a - b| <= tol`, printing the difference.
#[track_caller]
fn assert_close(a: DVec3, b: DVec3, tol: f64, what: &str) {
    let d = (a - b).length();
    assert!(
        d <= tol,
        "{what}: {a} vs {b}, |difference| = {d:e} > {tol:e}"
    );
}

fn write_temp(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    let mut f = File::create(&p).unwrap();
    f.write_all(text.as_bytes()).unwrap();
    p
}

// --- sample meshes ------------------------------------------------------------------------

/// The point of meshes/screen.obj at grid (i, j): cylinder radius 4, phi = 60..120 deg in 40
/// steps, z = 0.5..2.75 in 20 steps (see meshes/README.md).
fn screen_point(i: usize, j: usize) -> DVec3 {
    let phi = (60.0 + 60.0 * i as f64 / 40.0).to_radians();
    DVec3::new(
        4.0 * phi.cos(),
        4.0 * phi.sin(),
        0.5 + 2.25 * j as f64 / 20.0,
    )
}

#[test]
fn screen_obj_counts_positions_and_connectivity() {
    let m = load_mesh(&sample("screen.obj")).unwrap();
    assert_eq!(m.positions.len(), 41 * 21);
    assert_eq!(m.triangles.len(), 2 * 40 * 20);
    assert_eq!(m.dropped_degenerate, 0);
    assert_eq!(m.repaired_normals, 0);
    // The file has 9 decimals: positions within 5e-10 m of the formula (plus rounding).
    let tol = 5.1e-10 * 3f64.sqrt();
    // Quads are written j-major, corners (i,j) (i,j+1) (i+1,j+1) (i+1,j) and split as a fan.
    for j in 0..20 {
        for i in 0..40 {
            let q = 2 * (j * 40 + i);
            let t0 = m.triangle_corners(q).unwrap();
            let t1 = m.triangle_corners(q + 1).unwrap();
            let (p00, p01, p11, p10) = (
                screen_point(i, j),
                screen_point(i, j + 1),
                screen_point(i + 1, j + 1),
                screen_point(i + 1, j),
            );
            for (got, want) in t0.iter().zip([p00, p01, p11]) {
                assert_close(*got, want, tol, &format!("quad ({i},{j}) triangle 0"));
            }
            for (got, want) in t1.iter().zip([p00, p11, p10]) {
                assert_close(*got, want, tol, &format!("quad ({i},{j}) triangle 1"));
            }
        }
    }
    // Exactly representable vertices come back exactly: the first corner and phi = 90 deg.
    assert_eq!(m.positions[0], DVec3::new(2.0, 3.464101615, 0.5));
    assert!(m.positions.contains(&DVec3::new(0.0, 4.0, 0.5)));
    assert!(m.positions.contains(&DVec3::new(0.0, 4.0, 2.75)));
}

#[test]
fn screen_obj_normals_point_to_the_axis_and_match_windings() {
    let m = load_mesh(&sample("screen.obj")).unwrap();
    let normals = m.normals.as_ref().expect("screen.obj has normals");
    assert_eq!(normals.len(), m.positions.len());
    for (p, n) in m.positions.iter().zip(normals) {
        let want = -DVec3::new(p.x, p.y, 0.0).normalize();
        assert_close(*n, want, 1e-9, "inward normal");
        assert!((n.length() - 1.0).abs() < 1e-15, "not unit: {}", n.length());
    }
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let g = (b - a).cross(c - a).normalize();
        let n = normals[t[0] as usize];
        assert!(g.dot(n) > 0.99, "winding disagrees with normal: {g} vs {n}");
    }
}

#[test]
fn icosphere_obj_is_a_closed_outward_unit_sphere() {
    let m = load_mesh(&sample("icosphere.obj")).unwrap();
    assert_eq!(m.positions.len(), 162);
    assert_eq!(m.triangles.len(), 320);
    assert!(m.normals.is_none());
    for p in &m.positions {
        assert!(
            (p.length() - 1.0).abs() < 4e-16,
            "|p| - 1 = {:e}",
            p.length() - 1.0
        );
    }
    // Every directed edge once, and its reverse once: closed, consistently oriented.
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    assert_eq!(edges.len(), 960);
    for (&(a, b), &n) in &edges {
        assert_eq!(n, 1, "edge {a}-{b} used {n} times");
        assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} has no twin");
    }
    // Outward: positive volume, a bit below the ball's 4/3 pi.
    let vol: f64 = m
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    let ball = 4.0 / 3.0 * std::f64::consts::PI;
    assert!(
        vol > 0.9 * ball && vol < ball,
        "volume {vol} vs ball {ball}"
    );
}

/// meshes/screen.gltf, recomputed independently of the loader: local point
/// (sin th, s, -cos th), scale (4, 2.25, 3), rotation 30 deg about glTF +Y, translation
/// (0.5, 0.25, -1), then (X, Y, Z) -> (X, -Z, Y).
#[test]
fn screen_gltf_world_positions_and_normals() {
    let m = load_mesh(&sample("screen.gltf")).unwrap();
    assert_eq!(m.positions.len(), 25 * 13);
    assert_eq!(m.triangles.len(), 2 * 24 * 12);
    assert_eq!(m.dropped_degenerate, 0);
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let world = |th: f64, h: f64| {
        let (x, y, z) = (4.0 * th.sin(), 2.25 * h, -3.0 * th.cos());
        let (x, z) = (c * x + s * z, -s * x + c * z);
        let (x, y, z) = (x + 0.5, y + 0.25, z - 1.0);
        DVec3::new(x, -z, y)
    };
    let normals = m.normals.as_ref().unwrap();
    for j in 0..=12 {
        for i in 0..=24 {
            let th = (-30.0 + 60.0 * i as f64 / 24.0f64).to_radians();
            let h = j as f64 / 12.0;
            let k = j * 25 + i;
            // f32 data in the file: a few 1e-7 m.
            assert_close(m.positions[k], world(th, h), 2e-6, &format!("vertex {k}"));
            // Normal from the surface's tangents, not from a normal matrix.
            let dth = world(th + 1e-6, h) - world(th - 1e-6, h);
            let dh = world(th, h + 1e-6) - world(th, h - 1e-6);
            let want = dth.cross(dh).normalize();
            assert_close(normals[k], want, 1e-5, &format!("normal {k}"));
        }
    }
    // Windings agree with the normals (front faces toward the audience).
    for t in &m.triangles {
        let [a, b, cc] = t.map(|i| m.positions[i as usize]);
        let g = (b - a).cross(cc - a).normalize();
        assert!(g.dot(normals[t[0] as usize]) > 0.99);
    }
}

// --- hand-written glTF -------------------------------------------------------------------

fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            out.push(if k <= c.len() {
                A[(n >> (18 - 6 * k) & 63) as usize] as char
            } else {
                '='
            });
        }
    }
    out
}

/// Buffer of the hand-written test glTF, and the byte offset of each accessor's data.
fn test_buffer(indices: &[u16]) -> (String, Vec<usize>) {
    let r = std::f32::consts::FRAC_1_SQRT_2;
    let quad_a: [[f32; 3]; 4] = [[0., 0., 0.], [1., 0., -1.], [1., 1., -1.], [0., 1., 0.]];
    let quad_a_n = [[r, 0., r]; 4];
    let strip: [[f32; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [1., 1., 0.]];
    let fan: [[f32; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
    let xy_n = [[0f32, 0., 1.]; 4];
    let line: [[f32; 3]; 2] = [[0., 0., 0.], [5., 5., 5.]];
    let mut buf = Vec::new();
    let mut offsets = Vec::new();
    for block in [
        &quad_a[..],
        &quad_a_n[..],
        &strip[..],
        &fan[..],
        &xy_n[..],
        &line[..],
    ] {
        offsets.push(buf.len());
        for v in block {
            for x in v {
                buf.extend(x.to_le_bytes());
            }
        }
    }
    offsets.push(buf.len());
    for i in indices {
        buf.extend(i.to_le_bytes());
    }
    while buf.len() % 4 != 0 {
        buf.push(0);
    }
    (base64(&buf), offsets)
}

/// The test glTF: scene 1 is the default; node 0 (T = (1,2,3), R = quaternion (0,.6,0,.8))
/// has children node 1 (scale (2,3,.5), mesh 0) and node 2 (matrix: mirror x, then +5 in z;
/// mesh 1). Node 3 (mesh 0) is only in scene 0. Mesh 0: an indexed tilted quad with normals,
/// a 4-vertex strip, a 4-vertex fan (both non-indexed, +z normals) and a line. Mesh 1: the
/// tilted quad again.
pub(super) fn test_gltf(indices: &[u16]) -> String {
    let (b64, off) = test_buffer(indices);
    let n_idx = indices.len();
    let len = off[6] + 2 * n_idx;
    let blen = len.div_ceil(4) * 4;
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 1,
  "scenes": [{{"nodes": [3]}}, {{"nodes": [0]}}],
  "nodes": [
    {{"translation": [1, 2, 3], "rotation": [0, 0.6, 0, 0.8], "children": [1, 2]}},
    {{"scale": [2, 3, 0.5], "mesh": 0}},
    {{"matrix": [-1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,5,1], "mesh": 1}},
    {{"mesh": 0}}
  ],
  "meshes": [
    {{"primitives": [
      {{"attributes": {{"POSITION": 0, "NORMAL": 1}}, "indices": 6}},
      {{"attributes": {{"POSITION": 2, "NORMAL": 4}}, "mode": 5}},
      {{"attributes": {{"POSITION": 3, "NORMAL": 4}}, "mode": 6}},
      {{"attributes": {{"POSITION": 5}}, "mode": 1}}
    ]}},
    {{"primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1}}, "indices": 6, "mode": 4}}]}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, -1], "max": [1, 1, 0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"}},
    {{"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
    {{"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
    {{"bufferView": 4, "componentType": 5126, "count": 4, "type": "VEC3"}},
    {{"bufferView": 5, "componentType": 5126, "count": 2, "type": "VEC3", "min": [0, 0, 0], "max": [5, 5, 5]}},
    {{"bufferView": 6, "componentType": 5123, "count": {n_idx}, "type": "SCALAR"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": {o0}, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": {o1}, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": {o2}, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": {o3}, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": {o4}, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": {o5}, "byteLength": 24}},
    {{"buffer": 0, "byteOffset": {o6}, "byteLength": {ilen}}}
  ],
  "buffers": [{{"byteLength": {blen}, "uri": "data:application/octet-stream;base64,{b64}"}}]
}}"#,
        o0 = off[0],
        o1 = off[1],
        o2 = off[2],
        o3 = off[3],
        o4 = off[4],
        o5 = off[5],
        o6 = off[6],
        ilen = 2 * n_idx,
    )
}

#[test]
fn gltf_node_transforms_modes_and_axis_conversion() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "t.gltf", &test_gltf(&[0, 1, 2, 0, 2, 3]));
    let m = load_mesh(&path).unwrap();

    // Independent expectation: rotation about glTF +Y by theta with cos = 0.8^2 - 0.6^2,
    // sin = 2 * 0.6 * 0.8; then glTF (X, Y, Z) -> slidecast (X, -Z, Y).
    let (c, s) = (0.28, 0.96);
    let parent = |p: DVec3| {
        let (x, z) = (c * p.x + s * p.z, -s * p.x + c * p.z);
        let w = DVec3::new(x + 1.0, p.y + 2.0, z + 3.0);
        DVec3::new(w.x, -w.z, w.y)
    };
    let child = |p: DVec3| parent(p * DVec3::new(2.0, 3.0, 0.5));
    let mirror = |p: DVec3| parent(DVec3::new(-p.x, p.y, p.z + 5.0));
    let v = DVec3::new;
    let quad_a = [v(0., 0., 0.), v(1., 0., -1.), v(1., 1., -1.), v(0., 1., 0.)];
    let strip = [v(0., 0., 0.), v(1., 0., 0.), v(0., 1., 0.), v(1., 1., 0.)];
    let fan = [v(0., 0., 0.), v(1., 0., 0.), v(1., 1., 0.), v(0., 1., 0.)];
    let want: Vec<DVec3> = quad_a
        .iter()
        .chain(&strip)
        .chain(&fan)
        .map(|&p| child(p))
        .chain(quad_a.iter().map(|&p| mirror(p)))
        .collect();
    // Node 3 (scene 0 only) and the line primitive are not read.
    assert_eq!(m.positions.len(), want.len());
    for (k, (got, w)) in m.positions.iter().zip(&want).enumerate() {
        // f32 quaternion (0.6, 0.8) renormalised: rotation off by ~1e-8 rad.
        assert_close(*got, *w, 1e-6, &format!("vertex {k}"));
    }
    assert_eq!(
        m.triangles,
        vec![
            [0, 1, 2],
            [0, 2, 3],
            [4, 5, 6],    // strip: v0 v1 v2
            [5, 7, 6],    // strip: v1 v3 v2
            [9, 10, 8],   // fan: v1 v2 v0
            [10, 11, 8],  // fan: v2 v3 v0
            [12, 14, 13], // mirrored node: winding flipped
            [12, 15, 14],
        ]
    );
    // Normals: parallel to the transformed triangles' own normals (the inverse transpose,
    // not the matrix itself, does that under the non-uniform scale) and on their front side.
    let normals = m.normals.as_ref().unwrap();
    for t in &m.triangles {
        let [a, b, cc] = t.map(|i| m.positions[i as usize]);
        let g = (b - a).cross(cc - a).normalize();
        for &i in t {
            let d = 1.0 - g.dot(normals[i as usize]);
            assert!(
                d < 1e-6,
                "triangle {t:?}: vertex normal off by 1 - cos = {d:e}"
            );
        }
    }
}

#[test]
fn gltf_round_trip_of_writer_convention() {
    // A Z-up mesh written the way slidecast's writer does ((x, y, z) -> (x, z, -y), f32)
    // loads back at the original points, up to f32 rounding.
    let src = load_mesh(&sample("icosphere.obj")).unwrap();
    let offset = DVec3::new(10.0, -20.0, 3.0);
    let mut buf = Vec::new();
    for p in &src.positions {
        let q = *p + offset;
        for x in [q.x, q.z, -q.y] {
            buf.extend((x as f32).to_le_bytes());
        }
    }
    let pos_len = buf.len();
    let (lo, hi) = src.bounds().unwrap();
    let (lo, hi) = ((lo + offset).to_array(), (hi + offset).to_array());
    // Written (x, z, -y): min/max of -y is -max/-min of y.
    let (mn, mx) = ([lo[0], lo[2], -hi[1]], [hi[0], hi[2], -lo[1]]);
    let (mn, mx) = (mn.map(|x| x as f32), mx.map(|x| x as f32));
    for t in &src.triangles {
        for i in t {
            buf.extend(i.to_le_bytes());
        }
    }
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scenes": [{{"nodes": [0]}}], "nodes": [{{"mesh": 0}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}}]}}],
  "accessors": [{{"bufferView": 0, "componentType": 5126, "count": {nv}, "type": "VEC3", "min": {mn:?}, "max": {mx:?}}},
                {{"bufferView": 1, "componentType": 5125, "count": {ni}, "type": "SCALAR"}}],
  "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": {pos_len}}},
                  {{"buffer": 0, "byteOffset": {pos_len}, "byteLength": {il}}}],
  "buffers": [{{"byteLength": {bl}, "uri": "rt.bin"}}]}}"#,
        nv = src.positions.len(),
        ni = 3 * src.triangles.len(),
        il = buf.len() - pos_len,
        bl = buf.len(),
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("rt.bin"), &buf).unwrap();
    // No default scene: scene 0 is used. External .bin beside the .gltf.
    let path = write_temp(&dir, "rt.gltf", &json);
    let m = load_mesh(&path).unwrap();
    assert_eq!(m.triangles, src.triangles);
    for (a, b) in m.positions.iter().zip(&src.positions) {
        assert_close(*a, *b + offset, 2e-6, "round trip");
    }
    // The same as one .glb: JSON chunk (space-padded) and BIN chunk (the buffer has no uri).
    let glb_json = json
        .replace(r#", "uri": "rt.bin""#, "")
        .replace("rt.gltf", "");
    let mut j = glb_json.into_bytes();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut bin = buf.clone();
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let mut glb = Vec::new();
    glb.extend(b"glTF");
    glb.extend(2u32.to_le_bytes());
    glb.extend(((12 + 8 + j.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend((j.len() as u32).to_le_bytes());
    glb.extend(0x4E4F_534Au32.to_le_bytes());
    glb.extend(&j);
    glb.extend((bin.len() as u32).to_le_bytes());
    glb.extend(0x004E_4942u32.to_le_bytes());
    glb.extend(&bin);
    let glb_path = dir.path().join("rt.GLB");
    std::fs::write(&glb_path, glb).unwrap();
    let g = load_mesh(&glb_path).unwrap();
    assert_eq!(g, m, "the .glb loads the same mesh as the .gltf + .bin");

    // A missing .bin is an unreadable file.
    std::fs::remove_file(dir.path().join("rt.bin")).unwrap();
    assert!(matches!(
        load_mesh(&path),
        Err(MeshError::Unreadable { .. })
    ));
}

#[test]
fn gltf_errors() {
    let dir = tempfile::tempdir().unwrap();
    let bad = write_temp(&dir, "bad.gltf", &test_gltf(&[0, 1, 2, 0, 2, 4]));
    let e = load_mesh(&bad).unwrap_err();
    assert!(matches!(e, MeshError::IndexOutOfRange { .. }), "{e}");
    assert!(
        e.to_string().contains("bad.gltf") && e.to_string().contains("vertex 4"),
        "{e}"
    );

    let none = write_temp(&dir, "noscene.gltf", r#"{"asset": {"version": "2.0"}}"#);
    assert!(matches!(load_mesh(&none), Err(MeshError::NoScene { .. })));

    let empty = write_temp(
        &dir,
        "empty.gltf",
        r#"{"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{}]}"#,
    );
    assert!(matches!(
        load_mesh(&empty),
        Err(MeshError::NoTriangles { .. })
    ));

    let cyclic = write_temp(
        &dir,
        "cycle.gltf",
        r#"{"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}],
                "nodes": [{"children": [1]}, {"children": [0]}]}"#,
    );
    let e = load_mesh(&cyclic).unwrap_err();
    assert!(matches!(e, MeshError::Parse { .. }), "{e}");
    let shared = write_temp(
        &dir,
        "shared.gltf",
        r#"{"asset": {"version": "2.0"}, "scenes": [{"nodes": [0, 1]}],
                "nodes": [{"children": [2]}, {"children": [2]}, {}]}"#,
    );
    let e = load_mesh(&shared).unwrap_err();
    assert!(e.to_string().contains("not a tree"), "{e}");

    let json = write_temp(&dir, "broken.glb", "{ not json");
    assert!(matches!(load_mesh(&json), Err(MeshError::Parse { .. })));

    let draco = write_temp(
        &dir,
        "draco.gltf",
        r#"{"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_draco_mesh_compression"],
                "extensionsRequired": ["KHR_draco_mesh_compression"]}"#,
    );
    let e = load_mesh(&draco).unwrap_err();
    assert!(e.to_string().contains("KHR_draco_mesh_compression"), "{e}");
}

// --- OBJ clean-up and errors -------------------------------------------------------------

#[test]
fn obj_degenerate_triangles_are_dropped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    // Triangle 2 repeats a vertex, triangle 3 is collinear; triangle 1 is kept.
    let p = write_temp(
        &dir,
        "d.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 2\nf 1 2 4\n",
    );
    let m = load_mesh(&p).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
    assert_eq!(m.dropped_degenerate, 2);

    let p = write_temp(&dir, "all.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    match load_mesh(&p) {
        Err(MeshError::NoTriangles {
            dropped_degenerate: 1,
            ..
        }) => {}
        other => panic!("expected NoTriangles with 1 dropped, got {other:?}"),
    }
    // A thin but non-degenerate sliver (height 1e-9 of its length) is kept.
    let p = write_temp(
        &dir,
        "thin.obj",
        "v 0 0 0\nv 1 0 0\nv 0.5 1e-9 0\nf 1 2 3\n",
    );
    assert_eq!(load_mesh(&p).unwrap().dropped_degenerate, 0);
}

#[test]
fn obj_zero_normal_is_repaired_from_adjacent_triangles() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_temp(
        &dir,
        "n.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 2\nvn 0 0 0\nf 1//1 2//2 3//1\n",
    );
    let m = load_mesh(&p).unwrap();
    assert_eq!(m.repaired_normals, 1);
    let n = m.normals.unwrap();
    assert_eq!(n, vec![DVec3::Z; 3]);
}

#[test]
fn obj_errors_name_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_temp(
        &dir,
        "bad.obj",
        "# comment\nv 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n",
    );
    match load_mesh(&p) {
        Err(e @ MeshError::Parse { line: Some(3), .. }) => {
            assert!(e.to_string().contains("bad.obj:3"), "{e}")
        }
        other => panic!("expected a parse error on line 3, got {other:?}"),
    }
    // A bad face on the last line, without a final newline.
    let p = write_temp(&dir, "face.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 q");
    assert!(matches!(
        load_mesh(&p),
        Err(MeshError::Parse { line: Some(4), .. })
    ));

    let p = write_temp(&dir, "nan.obj", "v 0 0 0\nv NaN 0 0\nv 0 1 0\nf 1 2 3\n");
    match load_mesh(&p) {
        Err(MeshError::NonFinite {
            index: 1,
            what: "vertex position",
            ..
        }) => {}
        other => panic!("expected NonFinite vertex 1, got {other:?}"),
    }
    let p = write_temp(
        &dir,
        "inf.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 inf\nf 1//1 2//1 3//1\n",
    );
    assert!(matches!(
        load_mesh(&p),
        Err(MeshError::NonFinite {
            what: "vertex normal",
            ..
        })
    ));

    let p = write_temp(&dir, "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
    assert!(matches!(
        load_mesh(&p),
        Err(MeshError::IndexOutOfRange { .. })
    ));

    let p = write_temp(&dir, "lines.obj", "v 0 0 0\nv 1 0 0\nl 1 2\n");
    assert!(matches!(load_mesh(&p), Err(MeshError::NoTriangles { .. })));

    let p = write_temp(&dir, "bin.obj", "v 0 0 0\n\u{0}\u{ff}");
    let bytes: Vec<u8> = b"v 0 0 0\nv \xff\xfe 0 0\n".to_vec();
    std::fs::write(&p, bytes).unwrap();
    assert!(matches!(
        load_mesh(&p),
        Err(MeshError::Parse { line: Some(2), .. })
    ));

    let p = write_temp(&dir, "mesh.stl", "solid");
    assert!(matches!(
        load_mesh(&p),
        Err(MeshError::UnsupportedExtension { .. })
    ));

    let missing = dir.path().join("missing.OBJ");
    let e = load_mesh(&missing).unwrap_err();
    assert!(matches!(e, MeshError::Unreadable { .. }), "{e}");
    assert!(e.to_string().contains("missing.OBJ"), "{e}");
}

#[test]
fn obj_polygons_are_triangulated_and_models_merged() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_temp(
        &dir,
        "multi.obj",
        "o a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\nf 1 2 3 4 5\n\
             o b\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf 6 7 8\n",
    );
    let m = load_mesh(&p).unwrap();
    assert_eq!(m.triangles.len(), 4);
    assert_eq!(m.positions.len(), 8);
    assert_eq!(
        m.triangle_corners(3).unwrap(),
        [DVec3::Z, DVec3::new(1., 0., 1.), DVec3::new(0., 1., 1.)]
    );
    assert_eq!(
        m.bounds(),
        Some((DVec3::new(-1.0, 0.0, 0.0), DVec3::new(1.0, 1.0, 1.0)))
    );
}
