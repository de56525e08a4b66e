//! Tests of [`load_asset`]: bit-exact round trips of hand-written OBJ (+ `.mtl`) and glTF files,
//! parts, names, materials, errors with file and line, and the agreement with [`load_mesh`] on
//! every sample mesh.

use super::gltf_asset::decode_base64;
use super::tests::test_gltf;
use super::*;
use crate::surface::asset::{AssetPart, ImageSource};
use glam::{DMat4, DVec2};
use serde_json::json;

fn write(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// The world-space triangles of an asset, degenerate ones dropped, in order.
fn asset_world_triangles(asset: &MeshAsset) -> Vec<[DVec3; 3]> {
    asset
        .parts
        .iter()
        .flat_map(|p| (0..p.triangles.len()).map(move |t| p.world_triangle(t)))
        .filter(|&[a, b, c]| !is_degenerate(a, b, c))
        .collect()
}

/// `load_asset`'s world triangles are `load_mesh`'s, corner for corner, equal as f64 values.
#[track_caller]
fn assert_consistent(path: &Path) {
    let mesh = load_mesh(path).unwrap();
    let asset = load_asset(path).unwrap();
    let want: Vec<[DVec3; 3]> = (0..mesh.triangles.len())
        .map(|t| mesh.triangle_corners(t).unwrap())
        .collect();
    let got = asset_world_triangles(&asset);
    assert_eq!(got.len(), want.len(), "{}: triangle count", path.display());
    for (t, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!(g == w, "{}: triangle {t}: {g:?} vs {w:?}", path.display());
    }
    assert_eq!(
        asset.degenerate_triangles,
        mesh.dropped_degenerate,
        "{}",
        path.display()
    );
}

#[test]
fn every_sample_mesh_agrees_with_load_mesh() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ["obj", "gltf", "glb"].contains(&ext) {
            assert_consistent(&path);
            n += 1;
        }
    }
    assert!(n >= 5, "expected the sample meshes, found {n}");
}

#[test]
fn hand_written_files_agree_with_load_mesh() {
    let dir = tempfile::tempdir().unwrap();
    // Node rotation, non-uniform scale, a mirroring matrix, strip, fan (tests.rs's file).
    let g = write(&dir, "t.gltf", test_gltf(&[0, 1, 2, 0, 2, 3]).as_bytes());
    assert_consistent(&g);
    let asset = load_asset(&g).unwrap();
    assert_eq!(
        asset.parts.len(),
        4,
        "three primitives of node 1, one of node 2"
    );
    assert!(!asset.parts[0].mirrored() && asset.parts[3].mirrored());
    // Polygons, negative indices, w, degenerate triangles, usemtl and o/g runs.
    let o = write(
        &dir,
        "t.obj",
        b"o a\nv 0 0 0\nv 1 0 0 2\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\nf 1 2 3 4 5\nusemtl x\n\
          f -1 -2 -2\ng b\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf 6 7 8\nf 6 7 7\n",
    );
    assert_consistent(&o);
    let asset = load_asset(&o).unwrap();
    assert_eq!(asset.parts.len(), 3);
    assert_eq!(asset.degenerate_triangles, 2);
}

#[test]
fn obj_round_trip_with_mtl() {
    let dir = tempfile::tempdir().unwrap();
    write(&dir, "my canvas.png", b"not decoded");
    write(
        &dir,
        "lib.mtl",
        b"# materials\nnewmtl canvas\nKd 0.5 0.25 1\nd 0.75\n\
          map_Kd -s 1 1 1 -bm 0.5 -clamp on my canvas.png\n\
          newmtl plain\nKd 0.1 0.2 0.3\nTr 0.25\n",
    );
    let obj = "mtllib lib.mtl\n\
        v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0.1\n\
        vt 0 0\nvt 1 0\nvt 1 0.25\nvt 0.125 1\n\
        vn 0 0 1\nvn 0 0.6 0.8\n\
        o screen\nusemtl canvas\n\
        f 1/1/1 2/2/1 3/3/2 4/4/2\n\
        f -4/-4/-1 -2/-2/-1 -1/-1/-1\n\
        g back\nusemtl plain\n\
        f 1//1 3//1 2//1\n\
        usemtl nowhere\nf 1 2 3\n";
    let path = write(&dir, "s.obj", obj.as_bytes());
    let a = load_asset(&path).unwrap();
    assert_eq!(a.path, path);
    assert_eq!(a.parts.len(), 3);
    let v = DVec3::new;
    let p0 = &a.parts[0];
    assert_eq!(p0.node_name.as_deref(), Some("screen"));
    assert_eq!(p0.material_name.as_deref(), Some("canvas"));
    assert_eq!(p0.mesh_name, None);
    // Distinct triples in order of first use: 1/1/1 2/2/1 3/3/2 4/4/2, then 1/1/2 (new), 3/3/2
    // and 4/4/2 (known: -2/-2/-1 and -1/-1/-1).
    assert_eq!(
        p0.positions,
        vec![
            v(0., 0., 0.),
            v(1., 0., 0.),
            v(1., 1., 0.),
            v(0., 1., 0.1),
            v(0., 0., 0.)
        ]
    );
    let uv = DVec2::new;
    assert_eq!(
        p0.uvs.as_ref().unwrap(),
        &vec![
            uv(0., 1.),
            uv(1., 1.),
            uv(1., 0.75),
            uv(0.125, 0.),
            uv(0., 1.)
        ]
    );
    let (z, s) = (v(0., 0., 1.), v(0., 0.6, 0.8));
    assert_eq!(p0.normals.as_ref().unwrap(), &vec![z, z, s, s, s]);
    assert_eq!(p0.triangles, vec![[0, 1, 2], [0, 2, 3], [4, 2, 3]]);
    assert_eq!(p0.to_world, DMat4::IDENTITY);
    assert_eq!(p0.base_color_factor, [0.5, 0.25, 1.0, 0.75]);
    assert_eq!(
        p0.base_color_texture,
        Some(ImageSource::File(dir.path().join("my canvas.png")))
    );
    let p1 = &a.parts[1];
    assert_eq!(p1.node_name.as_deref(), Some("back"));
    assert_eq!(p1.uvs, None, "no vt: no UVs");
    assert_eq!(p1.normals.as_ref().unwrap(), &vec![z; 3]);
    assert_eq!(p1.triangles, vec![[0, 1, 2]]);
    assert_eq!(p1.base_color_factor, [0.1, 0.2, 0.3, 0.75]);
    assert_eq!(p1.base_color_texture, None);
    let p2 = &a.parts[2];
    assert_eq!(p2.material_name.as_deref(), Some("nowhere"));
    assert_eq!((p2.uvs.clone(), p2.normals.clone()), (None, None));
    assert_eq!(p2.base_color_factor, [1.0; 4]);
    let w = a.warnings.join("\n");
    assert!(w.contains("-s") && !w.contains("-bm"), "{w}");
    assert!(w.contains("usemtl nowhere"), "{w}");
    assert_eq!(a.warnings.len(), 2, "{w}");
}

#[test]
fn obj_part_with_some_uvs_has_none_and_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        &dir,
        "m.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3\n",
    );
    let a = load_asset(&path).unwrap();
    assert_eq!(a.parts.len(), 1);
    assert_eq!(a.parts[0].node_name, None);
    assert_eq!(a.parts[0].uvs, None);
    assert!(
        a.warnings[0].contains("only 2 of its 3 vertices have UVs"),
        "{:?}",
        a.warnings
    );
}

/// The error's text and line.
fn parse_error_at(path: &Path) -> (String, Option<usize>, PathBuf) {
    match load_asset(path) {
        Err(e @ MeshError::Parse { .. }) => {
            let MeshError::Parse { line, path, .. } = &e else {
                unreachable!()
            };
            (e.to_string(), *line, path.clone())
        }
        other => panic!("{}: expected a parse error, got {other:?}", path.display()),
    }
}

#[test]
fn obj_and_mtl_errors_name_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let quad = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let obj = |name: &str, text: String| write(&dir, name, text.as_bytes());

    let p = obj(
        "nomtl.obj",
        format!("# x\n{quad}mtllib missing.mtl\nf 1 2 3\n"),
    );
    let (msg, line, at) = parse_error_at(&p);
    assert_eq!((line, at), (Some(5), p.clone()));
    assert!(
        msg.contains("nomtl.obj:5") && msg.contains("missing.mtl"),
        "{msg}"
    );

    write(
        &dir,
        "nomap.mtl",
        b"newmtl a\nKd 1 1 1\n\nmap_Kd -o 0.5 gone.png\n",
    );
    let p = obj("nomap.obj", format!("mtllib nomap.mtl\n{quad}f 1 2 3\n"));
    let (msg, line, at) = parse_error_at(&p);
    assert_eq!((line, at), (Some(4), dir.path().join("nomap.mtl")));
    assert!(
        msg.contains("nomap.mtl:4") && msg.contains("gone.png"),
        "{msg}"
    );

    write(&dir, "badkd.mtl", b"newmtl a\nKd 1 x 1\n");
    let p = obj("badkd.obj", format!("{quad}mtllib badkd.mtl\n"));
    let (msg, line, _) = parse_error_at(&p);
    assert_eq!(line, Some(2), "{msg}");
    write(&dir, "early.mtl", b"Kd 1 1 1\n");
    let p = obj("early.obj", format!("mtllib early.mtl\n{quad}"));
    let (msg, line, _) = parse_error_at(&p);
    assert!(
        line == Some(1) && msg.contains("before any newmtl"),
        "{msg}"
    );

    for (name, text, want_line) in [
        ("range.obj", format!("{quad}f 1 2 4\n"), 4),
        ("zero.obj", format!("{quad}f 0 1 2\n"), 4),
        ("neg.obj", format!("{quad}f -1 -2 -4\n"), 4),
        ("vt.obj", format!("{quad}vt 0 0\nf 1/1 2/2 3/1\n"), 5),
        ("vn.obj", format!("{quad}f 1//1 2//1 3//1\n"), 4),
        ("nan.obj", format!("v 0 0 0\nv NaN 0 0\n{quad}"), 2),
        ("inf.obj", format!("{quad}vn 0 0 inf\n"), 4),
        ("vtnan.obj", format!("{quad}\nvt nan 0\n"), 5),
        ("w0.obj", format!("{quad}v 1 1 1 0\n"), 4),
        ("face.obj", format!("{quad}f 1 2 q"), 4),
        ("slash.obj", format!("{quad}f 1/1/1/1 2 3\n"), 4),
        ("usemtl.obj", format!("{quad}usemtl\n"), 4),
    ] {
        let p = obj(name, text);
        let (msg, line, at) = parse_error_at(&p);
        assert_eq!((line, &at), (Some(want_line), &p), "{name}: {msg}");
        assert!(msg.contains(&format!("{name}:{want_line}")), "{msg}");
    }
    let p = write(&dir, "utf.obj", b"v 0 0 0\nv \xff 0 0\n");
    assert_eq!(parse_error_at(&p).1, Some(2));
    let p = obj("none.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n".into());
    assert!(matches!(
        load_asset(&p),
        Err(MeshError::NoTriangles {
            dropped_degenerate: 1,
            ..
        })
    ));
    let p = obj("mesh.stl", "solid".into());
    assert!(matches!(
        load_asset(&p),
        Err(MeshError::UnsupportedExtension { .. })
    ));
    assert!(matches!(
        load_asset(&dir.path().join("missing.obj")),
        Err(MeshError::Unreadable { .. })
    ));
}

#[test]
fn mtllib_may_list_several_files_and_map_kd_backslashes() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("tex")).unwrap();
    write(&dir, "tex/a.png", b"");
    write(&dir, "one.mtl", b"newmtl a\nmap_Kd tex\\a.png\n");
    write(&dir, "two.mtl", b"newmtl b\nKd 0 1 0\n");
    let p = write(
        &dir,
        "m.obj",
        b"mtllib one.mtl two.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 1 3 2\n",
    );
    let a = load_asset(&p).unwrap();
    assert_eq!(
        a.parts[0].base_color_texture,
        Some(ImageSource::File(dir.path().join("tex/a.png")))
    );
    assert_eq!(a.parts[1].base_color_factor, [0.0, 1.0, 0.0, 1.0]);
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
}

/// Little-endian bytes of `f32`s, `u16`s or `u8`s.
fn le<T: Copy, const N: usize>(xs: &[T], f: impl Fn(T) -> [u8; N]) -> Vec<u8> {
    xs.iter().flat_map(|&x| f(x)).collect()
}

/// A glTF with two mesh nodes (one translated, one mirrored), float / u16 / u8 TEXCOORD_0, a
/// strip, names, materials with a data: URI image and a file image; the buffer and the extra
/// `image_bytes` (a buffer view image, for the .glb) as one blob.
fn asset_gltf(image_bytes: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let pos: [f32; 12] = [0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.1];
    let nrm: [f32; 12] = [0., 0., 1., 0., 0., 1., 0., 0.6, 0.8, 0., 0.6, 0.8];
    let uvf: [f32; 8] = [0.0, 0.0, 1.0, 0.0, 1.0, 0.1, 0.3, 1.0];
    let uv16: [u16; 8] = [0, 0, 65535, 0, 65535, 1, 3, 65535];
    // u8 VEC2 with byteStride 4 (vertex attributes are 4-byte aligned).
    let uv8: [u8; 16] = [0, 0, 0, 0, 255, 0, 0, 0, 255, 7, 0, 0, 1, 255, 0, 0];
    let idx: [u16; 6] = [0, 1, 2, 0, 2, 3];
    let views: Vec<Vec<u8>> = vec![
        le(&pos, f32::to_le_bytes),
        le(&nrm, f32::to_le_bytes),
        le(&uvf, f32::to_le_bytes),
        le(&uv16, u16::to_le_bytes),
        uv8.to_vec(),
        le(&idx, u16::to_le_bytes),
        image_bytes.to_vec(),
    ];
    let (mut blob, mut offsets) = (Vec::new(), Vec::new());
    for v in &views {
        offsets.push(blob.len());
        blob.extend(v);
        while blob.len() % 4 != 0 {
            blob.push(0);
        }
    }
    let view =
        |i: usize| json!({"buffer": 0, "byteOffset": offsets[i], "byteLength": views[i].len()});
    let mut buffer_views: Vec<_> = (0..7).map(view).collect();
    buffer_views[4]["byteStride"] = json!(4);
    let png = "data:image/png;base64,iVBORw0KGgo=";
    let root = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_texture_transform"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"name": "left", "translation": [1.0, 2.0, 3.0], "mesh": 0},
            {"name": "mirror", "scale": [-1.0, 1.0, 1.0], "mesh": 1},
            {"name": "unused", "mesh": 1}
        ],
        "meshes": [
            {"name": "sheet", "primitives": [
                {"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 5, "material": 0},
                {"attributes": {"POSITION": 0, "TEXCOORD_0": 3}, "mode": 5, "material": 1}
            ]},
            {"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 4}, "indices": 5}]}
        ],
        "materials": [
            {"name": "canvas", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1.0, 0.75],
                "baseColorTexture": {"index": 0}}},
            {"name": "other", "pbrMetallicRoughness": {"baseColorTexture": {"index": 1, "texCoord": 1,
                "extensions": {"KHR_texture_transform": {"offset": [0.5, 0.0]}}}}}
        ],
        "textures": [{"source": 0}, {"source": 1}],
        "images": [{"uri": png}, {"uri": "tex%20a.png"}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.1f32]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "normalized": true, "count": 4, "type": "VEC2"},
            {"bufferView": 4, "componentType": 5121, "normalized": true, "count": 4, "type": "VEC2"},
            {"bufferView": 5, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ],
        "bufferViews": buffer_views,
        "buffers": [{"byteLength": blob.len()}]
    });
    (root, blob)
}

fn check_asset_gltf(a: &MeshAsset, dir: &Path) {
    assert_eq!(
        a.parts.len(),
        3,
        "two primitives of node left, one of node mirror"
    );
    let f = |x: f32| f64::from(x);
    let pos = [
        DVec3::ZERO,
        DVec3::X,
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(0.0, 1.0, f(0.1)),
    ];
    let p0: &AssetPart = &a.parts[0];
    assert_eq!(
        (p0.node_name.as_deref(), p0.mesh_name.as_deref()),
        (Some("left"), Some("sheet"))
    );
    assert_eq!(p0.material_name.as_deref(), Some("canvas"));
    assert_eq!(p0.positions, pos);
    let n = p0.normals.as_ref().unwrap();
    assert_eq!(n[2], DVec3::new(0.0, f(0.6), f(0.8)));
    let uv = DVec2::new;
    assert_eq!(
        p0.uvs.as_ref().unwrap(),
        &vec![uv(0., 0.), uv(1., 0.), uv(1., f(0.1)), uv(f(0.3), 1.)]
    );
    assert_eq!(p0.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(p0.base_color_factor, [0.5, 0.25, 1.0, 0.75]);
    assert_eq!(
        p0.base_color_texture,
        Some(ImageSource::Embedded {
            mime_type: Some("image/png".into()),
            bytes: b"\x89PNG\r\n\x1a\n".to_vec()
        })
    );
    // glTF (x, y, z) + (1, 2, 3) -> slidecast (x + 1, -(z + 3), y + 2).
    assert_eq!(p0.world_position(3), DVec3::new(1.0, -(f(0.1) + 3.0), 3.0));
    assert!(!p0.mirrored());

    let p1 = &a.parts[1];
    assert_eq!(p1.normals, None);
    assert_eq!(
        p1.triangles,
        vec![[0, 1, 2], [1, 3, 2]],
        "strip in file order"
    );
    assert_eq!(
        p1.uvs.as_ref().unwrap(),
        &vec![
            uv(0., 0.),
            uv(1., 0.),
            uv(1., 1. / 65535.),
            uv(3. / 65535., 1.)
        ]
    );
    assert_eq!(p1.base_color_factor, [1.0; 4]);
    assert_eq!(
        p1.base_color_texture,
        Some(ImageSource::File(dir.join("tex a.png")))
    );

    let p2 = &a.parts[2];
    assert_eq!(
        (
            p2.node_name.as_deref(),
            p2.mesh_name.as_deref(),
            p2.material_name.as_deref()
        ),
        (Some("mirror"), None, None)
    );
    assert_eq!(
        p2.uvs.as_ref().unwrap(),
        &vec![uv(0., 0.), uv(1., 0.), uv(1., 7. / 255.), uv(1. / 255., 1.)]
    );
    assert!(p2.mirrored());
    assert_eq!(p2.world_position(1), DVec3::new(-1.0, 0.0, 0.0));
    // Mirrored: the file's [0, 1, 2] faces the other way; world_triangle flips it.
    assert_eq!(
        p2.world_triangle(0),
        [0, 2, 1].map(|i| p2.world_position(i))
    );
    assert_eq!(p2.base_color_texture, None);
    let w = a.warnings.join("\n");
    assert!(
        w.contains("TEXCOORD_1") && w.contains("KHR_texture_transform"),
        "{w}"
    );
    assert!(w.contains("\"other\"") && !w.contains("\"canvas\""), "{w}");
}

#[test]
fn gltf_round_trip_of_parts_uvs_names_and_images() {
    let dir = tempfile::tempdir().unwrap();
    write(&dir, "tex a.png", b"");
    let (mut root, blob) = asset_gltf(b"unused");
    root["buffers"][0]["uri"] = json!(format!(
        "data:application/octet-stream;base64,{}",
        encode_base64(&blob)
    ));
    let path = write(&dir, "a.gltf", root.to_string().as_bytes());
    let a = load_asset(&path).unwrap();
    check_asset_gltf(&a, dir.path());
    assert_consistent(&path);

    // The same as a .glb whose first image is a buffer view.
    let jpeg = b"\xff\xd8\xff\xe0 a jpeg";
    let (mut root, mut blob) = asset_gltf(jpeg);
    root["images"][0] = json!({"bufferView": 6, "mimeType": "image/jpeg"});
    let mut j = root.to_string().into_bytes();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    while blob.len() % 4 != 0 {
        blob.push(0);
    }
    let mut glb = Vec::new();
    glb.extend(b"glTF");
    glb.extend(2u32.to_le_bytes());
    glb.extend(((12 + 8 + j.len() + 8 + blob.len()) as u32).to_le_bytes());
    glb.extend((j.len() as u32).to_le_bytes());
    glb.extend(0x4E4F_534Au32.to_le_bytes());
    glb.extend(&j);
    glb.extend((blob.len() as u32).to_le_bytes());
    glb.extend(0x004E_4942u32.to_le_bytes());
    glb.extend(&blob);
    let glb_path = write(&dir, "a.glb", &glb);
    let mut b = load_asset(&glb_path).unwrap();
    assert_eq!(
        b.parts[0].base_color_texture,
        Some(ImageSource::Embedded {
            mime_type: Some("image/jpeg".into()),
            bytes: jpeg.to_vec()
        })
    );
    b.parts[0].base_color_texture = a.parts[0].base_color_texture.clone();
    assert_eq!((b.parts, b.warnings), (a.parts, a.warnings));

    // A missing image file is bad input naming it.
    std::fs::remove_file(dir.path().join("tex a.png")).unwrap();
    let e = load_asset(&path).unwrap_err();
    assert!(
        matches!(e, MeshError::Parse { .. }) && e.to_string().contains("tex a.png"),
        "{e}"
    );
}

#[test]
fn gltf_without_uvs_loads_with_none() {
    let dir = tempfile::tempdir().unwrap();
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes/screen.gltf");
    let a = load_asset(&p).unwrap();
    assert_eq!(a.parts.len(), 1);
    assert_eq!(a.parts[0].uvs, None);
    assert_eq!(a.parts[0].node_name.as_deref(), Some("screen"));
    assert!(a.parts[0].normals.is_some());
    let o = write(&dir, "n.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_eq!(load_asset(&o).unwrap().parts[0].uvs, None);
}

#[test]
fn z_up_world_matches_load_mesh_math() {
    let w = DMat4::from_cols_array(&[
        0.3, -1.7, 2.9, 0.0, 1.1, 0.2, -0.4, 0.0, -2.3, 0.7, 0.05, 0.0, 4.0, -5.5, 6.25, 1.0,
    ]);
    let m = z_up_world(&w);
    for p in [DVec3::new(0.1, 0.2, 0.3), DVec3::new(-7.0, 1e-3, 12.5)] {
        assert_eq!(m.transform_point3(p), gltf_to_z_up(w.transform_point3(p)));
    }
}

/// Standard base64 with padding, for the tests.
fn encode_base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in data.chunks(3) {
        let n = u32::from(c[0]) << 16
            | u32::from(*c.get(1).unwrap_or(&0)) << 8
            | u32::from(*c.get(2).unwrap_or(&0));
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

#[test]
fn base64_decodes_rfc_4648_vectors() {
    for (plain, enc) in [
        ("", ""),
        ("f", "Zg=="),
        ("fo", "Zm8="),
        ("foo", "Zm9v"),
        ("foob", "Zm9vYg=="),
        ("fooba", "Zm9vYmE="),
        ("foobar", "Zm9vYmFy"),
    ] {
        assert_eq!(decode_base64(enc).unwrap(), plain.as_bytes(), "{enc}");
        assert_eq!(encode_base64(plain.as_bytes()), enc);
    }
    let bytes: Vec<u8> = (0..=255).collect();
    assert_eq!(decode_base64(&encode_base64(&bytes)).unwrap(), bytes);
    assert_eq!(decode_base64("Zm9v!"), None);
    assert_eq!(decode_base64("Z"), None);
}

fn sample(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("meshes")
        .join(name)
}

/// meshes/screen_uv.obj, recomputed from its description in meshes/README.md: the fold at
/// x = 0, y = 4.5, panels to (-+2.5, 3.5), z = 0.5..2.5; the left chart upright in u 0.02..0.48,
/// the right one turned (height along u) in u 0.52..0.98; v = 1 - t.
#[test]
fn screen_uv_obj_has_two_charts_with_a_seam_at_the_fold() {
    let a = load_asset(&sample("screen_uv.obj")).unwrap();
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    assert_eq!(a.parts.len(), 2);
    let l = (2.5f64 * 2.5 + 1.0).sqrt();
    for (k, (p, name)) in a.parts.iter().zip(["left", "right"]).enumerate() {
        assert_eq!(p.node_name.as_deref(), Some(name));
        assert_eq!(p.material_name.as_deref(), Some("canvas"));
        assert_eq!(p.base_color_factor, [1.0; 4]);
        assert_eq!(
            p.base_color_texture,
            Some(ImageSource::File(sample("screen_canvas.png")))
        );
        assert_eq!((p.positions.len(), p.triangles.len()), (63, 96));
        let uvs = p.uvs.as_ref().unwrap();
        let normals = p.normals.as_ref().unwrap();
        let want_n = DVec3::new(if k == 0 { 1.0 } else { -1.0 } / l, -2.5 / l, 0.0);
        for (i, q) in p.positions.iter().enumerate() {
            let s = q.x / 2.5; // -1..0 on the left panel, 0..1 on the right
            assert!((q.y - (4.5 - s.abs())).abs() < 1e-12, "{name} {i}: {q}");
            let (a, b) = (if k == 0 { s + 1.0 } else { s }, (q.z - 0.5) / 2.0);
            assert!((0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b), "{q}");
            let want = if k == 0 {
                DVec2::new(0.02 + 0.46 * a, 1.0 - (0.05 + 0.9 * b))
            } else {
                DVec2::new(0.52 + 0.46 * b, 1.0 - (0.95 - 0.9 * a))
            };
            assert!(
                (uvs[i] - want).length() < 1e-12,
                "{name} {i}: {} vs {want}",
                uvs[i]
            );
            assert!((normals[i] - want_n).length() < 1e-9, "{name} {i}");
        }
        // Counter-clockwise seen from the origin: the geometric normals face it.
        for t in 0..p.triangles.len() {
            let [a, b, c] = p.world_triangle(t);
            let g = (b - a).cross(c - a);
            assert!(g.dot(-a) > 0.0, "{name} triangle {t} faces away");
        }
    }
    // The seam: the fold's 7 positions are in both parts, with different UVs.
    let fold = |p: &AssetPart| -> Vec<(DVec3, DVec2)> {
        let uvs = p.uvs.as_ref().unwrap();
        (0..p.positions.len())
            .filter(|&i| p.positions[i].x == 0.0)
            .map(|i| (p.positions[i], uvs[i]))
            .collect()
    };
    let (fl, fr) = (fold(&a.parts[0]), fold(&a.parts[1]));
    assert_eq!(fl.len(), 7);
    assert_eq!(
        fl.iter().map(|f| f.0).collect::<Vec<_>>(),
        fr.iter().map(|f| f.0).collect::<Vec<_>>()
    );
    assert!(fl.iter().zip(&fr).all(|(l, r)| (l.1 - r.1).length() > 0.04));
}

/// meshes/screen_uv.gltf, recomputed: local (2.5 sin th, 0.5 + 2 s, -4 cos th), UV
/// (0.05 + 0.9 s, 0.05 + 0.9 (th + 35 deg) / 70 deg).
#[test]
fn screen_uv_gltf_uvs_follow_the_arc() {
    let a = load_asset(&sample("screen_uv.gltf")).unwrap();
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    assert_eq!(a.parts.len(), 1);
    let p = &a.parts[0];
    assert_eq!(
        (
            p.node_name.as_deref(),
            p.mesh_name.as_deref(),
            p.material_name.as_deref()
        ),
        (Some("screen_uv"), Some("screen_uv"), Some("canvas"))
    );
    assert_eq!(
        p.base_color_factor,
        [1.0, f64::from(0.9f32), f64::from(0.8f32), 1.0]
    );
    assert_eq!(
        p.base_color_texture,
        Some(ImageSource::File(sample("screen_canvas.png")))
    );
    assert_eq!((p.positions.len(), p.triangles.len()), (153, 256));
    let uvs = p.uvs.as_ref().unwrap();
    for (i, q) in p.positions.iter().enumerate() {
        let th = (q.x / 2.5).atan2(-q.z / 4.0).to_degrees();
        let s = (q.y - 0.5) / 2.0;
        let want = DVec2::new(0.05 + 0.9 * s, 0.05 + 0.9 * (th + 35.0) / 70.0);
        assert!(
            (uvs[i] - want).length() < 1e-6,
            "vertex {i}: {} vs {want}",
            uvs[i]
        );
        // In the world (Z up): y 2.98..3.96, z 0.5..2.5 (meshes/README.md).
        let w = p.world_position(i);
        assert!(
            (2.97..3.97).contains(&w.y) && (0.5..=2.5).contains(&w.z),
            "{w}"
        );
    }
    assert!(!p.mirrored());
}
