//! The texture bake end to end (issue 10): the real binary bakes a UV-mapped OBJ screen into
//! its own texture, and the node `texture:screen` read back is the user's mesh as it came
//! (vertices, UVs, normals, index order, names) with the baked PNG, which is also beside the
//! glTF; a mesh without UVs is refused with exit 2, naming the mesh and `uv`.

mod common;

use slidecast::surface::mesh_io::load_asset;

fn obj_scene(dir: &common::Dir, mesh: &str) -> std::path::PathBuf {
    let root = common::repo_root();
    let text = std::fs::read_to_string(root.join("scenes/texture_obj.toml"))
        .unwrap()
        .replace(
            "../meshes/screen_uv.obj",
            &root.join("meshes").join(mesh).display().to_string(),
        );
    dir.write("scene.toml", text)
}

#[test]
fn the_texture_node_is_the_user_s_mesh_as_it_came() {
    let dir = common::Dir::new();
    let scene = obj_scene(&dir, "screen_uv.obj");
    let out = dir.slidecast(["bake", scene.to_str().unwrap(), "-o", "out/t.glb"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("texture:screen:") && stdout.contains("slide texels per texel"),
        "{stdout}"
    );
    // the PNG beside the glTF, the same bytes as the embedded image
    let png = std::fs::read(dir.join("out/t.screen.png")).unwrap();
    let (doc, buffers, _) = gltf::import(dir.join("out/t.glb")).unwrap();
    let names: Vec<&str> = doc.nodes().filter_map(|n| n.name()).collect();
    assert!(names.contains(&"texture:screen"), "{names:?}");
    // the texture replaces the grey copy and the decal
    assert!(
        !names
            .iter()
            .any(|n| *n == "surface:screen" || n.starts_with("projection:")),
        "{names:?}"
    );
    let node = doc
        .nodes()
        .find(|n| n.name() == Some("texture:screen"))
        .unwrap();
    let prim = node.mesh().unwrap().primitives().next().unwrap();
    let image = prim
        .material()
        .pbr_metallic_roughness()
        .base_color_texture()
        .unwrap()
        .texture()
        .source();
    let gltf::image::Source::View { view, .. } = image.source() else {
        panic!("not embedded")
    };
    let b = &buffers[view.buffer().index()];
    assert_eq!(&b[view.offset()..view.offset() + view.length()], &png[..]);
    assert!(prim.material().unlit());
    // vertices, UVs, normals and indices: the asset's, part after part, bit for bit as f32; the
    // node is not moved (translation 0, no rotation or scale), so POSITION holds the file's own
    // f32 values, not offsets from a centre
    let asset = load_asset(&common::repo_root().join("meshes/screen_uv.obj")).unwrap();
    let r = prim.reader(|b| Some(&buffers[b.index()]));
    let (t, rot, scale) = node.transform().decomposed();
    assert_eq!((t, rot, scale), ([0.0; 3], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
    let positions: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
    // the POSITION accessor's bytes are the values' own little-endian bytes
    let acc = prim.get(&gltf::Semantic::Positions).unwrap();
    let view = acc.view().unwrap();
    let start = view.offset() + acc.offset();
    let stride = view.stride().unwrap_or(12);
    let bytes: Vec<u8> = (0..acc.count())
        .flat_map(|k| buffers[view.buffer().index()][start + k * stride..][..12].to_vec())
        .collect();

    let uvs: Vec<[f32; 2]> = r.read_tex_coords(0).unwrap().into_f32().collect();
    let normals: Vec<[f32; 3]> = r.read_normals().unwrap().collect();
    let indices: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
    let (mut want_p, mut want_uv, mut want_n, mut want_i) = (vec![], vec![], vec![], vec![]);
    for part in &asset.parts {
        let first = want_p.len() as u32;
        for (k, uv) in part.uvs.as_ref().unwrap().iter().enumerate() {
            let p = part.world_position(k);
            // glTF is Y up: (x, y, z) is written (x, z, -y)
            want_p.push([p.x as f32, p.z as f32, -p.y as f32]);
            want_uv.push([uv.x as f32, uv.y as f32]);
            let n = part.normals.as_ref().unwrap()[k].normalize();
            want_n.push([n.x as f32, n.z as f32, -n.y as f32]);
        }
        want_i.extend(part.triangles.iter().flat_map(|t| t.map(|i| i + first)));
    }
    assert_eq!(positions, want_p);
    let want_bytes: Vec<u8> = want_p
        .iter()
        .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()))
        .collect();
    assert_eq!(bytes, want_bytes);
    assert_eq!(uvs, want_uv);
    assert_eq!(indices, want_i);
    for (got, want) in normals.iter().zip(&want_n) {
        assert!(
            (0..3).all(|c| (got[c] - want[c]).abs() <= 1e-6),
            "{got:?} {want:?}"
        );
    }
    // names in the extras
    let extras: serde_json::Value =
        serde_json::from_str(node.extras().as_ref().unwrap().get()).unwrap();
    let parts = extras["slidecast"]["parts"].as_array().unwrap();
    assert_eq!(parts.len(), asset.parts.len());
    for (p, part) in parts.iter().zip(&asset.parts) {
        assert_eq!(p["node"].as_str(), part.node_name.as_deref());
        assert_eq!(p["material"].as_str(), part.material_name.as_deref());
    }
}

#[test]
fn a_mesh_without_uvs_is_refused_naming_the_mesh_and_uv() {
    let dir = common::Dir::new();
    let scene = obj_scene(&dir, "screen.obj");
    let out = dir.slidecast(["bake", scene.to_str().unwrap(), "-o", "out/t.glb"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("texture[0].uv")
            && stderr.contains("screen.obj")
            && stderr.contains("no UVs"),
        "{stderr}"
    );
    assert!(!dir.join("out/t.glb").exists());
}

/// A lamp onto surface `surface` (its `[[surface]]` lines after the name) with a 128 x 64
/// `[[texture]]`.
fn analytic_scene(dir: &common::Dir, name: &str, surface: &str) -> std::path::PathBuf {
    dir.write(
        format!("{name}.toml"),
        format!(
            "[eye]\nposition = [15, -19, 10]\ntarget = [0, 0, 1]\n\
             [[slide]]\nname = \"card\"\nsize = [4, 3]\ncenter = [0, -6.05, 5.5]\n\
             [[projector]]\nname = \"lamp\"\nlight = [0, -11, 10]\nslide = \"card\"\n\
             [[surface]]\nname = \"{name}\"\n{surface}\n\
             [[projection]]\nprojector = \"lamp\"\nsurface = \"{name}\"\n\
             [[texture]]\nsurface = \"{name}\"\nsize = [128, 64]\n"
        ),
    )
}

/// The sphere, torus and quartic bake into their own (u, v): the validator finds nothing, the
/// node's UVs cover 0..1, the sphere's and torus's seam is two columns of vertices at the same
/// points with u = 0 and u = 1, and no triangle's UVs wrap across it.
#[test]
fn a_sphere_torus_and_quartic_bake_into_their_angles_and_ranges() {
    let dir = common::Dir::new();
    let validator = common::tools::require_validator();
    let cases = [
        (
            "ball",
            "kind = \"sphere\"\ncenter = [0, -1, 1.5]\nradius = 2.2\nresolution = [48, 24]",
            true,
        ),
        (
            "ring",
            "kind = \"torus\"\ncenter = [0, 0, 1]\naxis = [0, -1, 1]\nmajor = 2.5\nminor = 0.8\nresolution = [48, 24]",
            true,
        ),
        (
            "bowl",
            "kind = \"quartic\"\ncx = [0.01, 0, -0.1, 0]\ncy = [0.01, 0, -0.1, 0]\nd = 1\nx = [-4, 4]\ny = [-3, 3]\nresolution = [32, 24]",
            false,
        ),
    ];
    for (name, surface, seam) in cases {
        let scene = analytic_scene(&dir, name, surface);
        let out = format!("out/{name}.glb");
        let o = dir.slidecast(["bake", scene.to_str().unwrap(), "-o", &out]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{name}: {stderr}");
        assert!(
            dir.join(format!("out/{name}.{name}.png")).exists(),
            "{name}"
        );
        if let Some(v) = &validator {
            v.validate(&dir.join(&out)).assert_clean(name);
        }
        let (doc, buffers, _) = gltf::import(dir.join(&out)).unwrap();
        let node = doc
            .nodes()
            .find(|n| n.name() == Some(&format!("texture:{name}")))
            .unwrap_or_else(|| panic!("{name}: no texture node"));
        let prim = node.mesh().unwrap().primitives().next().unwrap();
        let r = prim.reader(|b| Some(&buffers[b.index()]));
        let p: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
        let uv: Vec<[f32; 2]> = r.read_tex_coords(0).unwrap().into_f32().collect();
        let idx: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
        let (lo, hi) = uv.iter().fold((f32::MAX, f32::MIN), |(lo, hi), w| {
            (lo.min(w[0].min(w[1])), hi.max(w[0].max(w[1])))
        });
        assert!((lo, hi) == (0.0, 1.0), "{name}: UVs over {lo}..{hi}");
        for t in idx.chunks(3) {
            let us = t.iter().map(|&k| uv[k as usize][0]);
            let (a, b) = us.fold((f32::MAX, f32::MIN), |(a, b), u| (a.min(u), b.max(u)));
            assert!(b - a < 0.25, "{name}: a triangle's UVs span {a}..{b}");
        }
        if seam {
            let at = |u: f32| -> Vec<[u32; 3]> {
                let mut v: Vec<[u32; 3]> = (0..p.len())
                    .filter(|&k| uv[k][0] == u)
                    .map(|k| p[k].map(|c| (c * 1e4).round() as i64 as u32))
                    .collect();
                v.sort();
                v
            };
            assert!(
                !at(0.0).is_empty() && at(0.0) == at(1.0),
                "{name}: the seam"
            );
        }
    }
}

#[test]
fn a_box_texture_is_refused_naming_the_surface_and_what_to_use_instead() {
    let dir = common::Dir::new();
    let scene = analytic_scene(
        &dir,
        "crate",
        "kind = \"box\"\ncenter = [0, 0, 1]\nsize = [2, 2, 2]",
    );
    let o = dir.slidecast(["bake", scene.to_str().unwrap(), "-o", "out/c.glb"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("texture[0].surface") && stderr.contains("\"crate\" is a box"),
        "{stderr}"
    );
    assert!(stderr.contains("as a mesh"), "{stderr}");
}

/// `render --diff` on texture scenes: a plane's `texture:*` node is compared (its UVs are
/// linear on the plane: no error), a sphere's is compared against its exact longitude and
/// latitude (the chords' linear UVs are off by a bounded amount, and more on a coarser
/// tessellation), a mesh's is not compared but counted apart; no pixel sees different items.
#[test]
fn render_diff_measures_texture_nodes_of_analytic_surfaces_and_counts_mesh_ones_apart() {
    use slidecast::render::{RenderMode, RenderOptions, render};
    let options = RenderOptions {
        frame: 0,
        width: 192,
        height: 128,
        no_refine: false,
    };
    let diff = |scene: &slidecast::scene::Scene| {
        render(scene, RenderMode::Diff, &options)
            .expect("render")
            .diff
            .expect("diff stats")
    };
    let root = common::repo_root();
    let two = slidecast::scene::load_scene(&root.join("scenes/texture_two.toml")).unwrap();
    let d = diff(&two);
    assert!(
        d.compared > 3000 && d.mismatched == 0 && d.excluded == 0,
        "{d:?}"
    );
    assert!(d.max < 1e-3, "a plane's texture UVs are exact: {d:?}");
    let obj = slidecast::scene::load_scene(&root.join("scenes/texture_obj.toml")).unwrap();
    let d = diff(&obj);
    assert!(
        d.compared == 0 && d.mismatched == 0 && d.excluded > 1000,
        "{d:?}"
    );
    let dir = common::Dir::new();
    let ball = |res: &str| {
        let surface =
            format!("kind = \"sphere\"\ncenter = [0, -1, 1.5]\nradius = 2.2\nresolution = {res}");
        slidecast::scene::load_scene(&analytic_scene(&dir, "ball", &surface)).unwrap()
    };
    let (fine, coarse) = (diff(&ball("[96, 48]")), diff(&ball("[12, 6]")));
    assert!(
        fine.compared > 500 && fine.mismatched < fine.compared / 50,
        "{fine:?}"
    );
    eprintln!("sphere texture diff: fine {fine:?}\ncoarse {coarse:?}");
    assert!(
        fine.p99 > 0.0 && fine.p99 < 0.5 && coarse.p99 > 4.0 * fine.p99,
        "fine {fine:?}, coarse {coarse:?}"
    );
}

/// A glTF quad (4 m, in the ground plane, facing up, counter-clockwise seen from above) under
/// two nodes: `plain` at x = -5 and `mirror` at x = +5 with scale (-1, 1, 1).
fn mirrored_quad(dir: &common::Dir) -> std::path::PathBuf {
    let p: [[f32; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [4.0, 0.0, 0.0],
        [4.0, 0.0, -4.0],
        [0.0, 0.0, -4.0],
    ];
    let uv: [[f32; 2]; 4] = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let mut bin: Vec<u8> = Vec::new();
    p.iter().flatten().for_each(|x| bin.extend(x.to_le_bytes()));
    (0..4).for_each(|_| {
        [0f32, 1.0, 0.0]
            .iter()
            .for_each(|x| bin.extend(x.to_le_bytes()))
    });
    uv.iter()
        .flatten()
        .for_each(|x| bin.extend(x.to_le_bytes()));
    [0u16, 1, 2, 0, 2, 3]
        .iter()
        .for_each(|i| bin.extend(i.to_le_bytes()));
    dir.write("quad.bin", &bin);
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0, 1]}}],
"nodes": [{{"name": "plain", "mesh": 0, "translation": [-5, 0, 2]}},
          {{"name": "mirror", "mesh": 0, "translation": [5, 0, 2], "scale": [-1, 1, 1]}}],
"meshes": [{{"name": "quad", "primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}}, "indices": 3}}]}}],
"buffers": [{{"uri": "quad.bin", "byteLength": {}}}],
"bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 48}}, {{"buffer": 0, "byteOffset": 48, "byteLength": 48}},
                {{"buffer": 0, "byteOffset": 96, "byteLength": 32}}, {{"buffer": 0, "byteOffset": 128, "byteLength": 12}}],
"accessors": [{{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, -4], "max": [4, 0, 0]}},
              {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"}},
              {{"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"}},
              {{"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}}]}}"#,
        bin.len()
    );
    dir.write("quad.gltf", json)
}

/// A part under a mirroring node is written with its windings turned over (`[a, c, b]`), so its
/// written triangles face where its normals point, as the unmirrored part's do; the unmirrored
/// part keeps the file's index order.
#[test]
fn a_mirrored_part_is_written_facing_its_front() {
    let dir = common::Dir::new();
    let quad = mirrored_quad(&dir);
    let scene = analytic_scene(
        &dir,
        "quads",
        &format!("kind = \"mesh\"\nfile = \"{}\"", quad.display()),
    );
    let o = dir.slidecast(["bake", scene.to_str().unwrap(), "-o", "out/q.glb"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    if let Some(v) = common::tools::require_validator() {
        v.validate(&dir.join("out/q.glb"))
            .assert_clean("mirrored quad");
    }
    let (doc, buffers, _) = gltf::import(dir.join("out/q.glb")).unwrap();
    let node = doc
        .nodes()
        .find(|n| n.name() == Some("texture:quads"))
        .unwrap();
    assert!(
        node.transform().decomposed().2.iter().all(|&s| s > 0.0),
        "no mirror"
    );
    let prim = node.mesh().unwrap().primitives().next().unwrap();
    let r = prim.reader(|b| Some(&buffers[b.index()]));
    let p: Vec<glam::Vec3> = r.read_positions().unwrap().map(glam::Vec3::from).collect();
    let n: Vec<glam::Vec3> = r.read_normals().unwrap().map(glam::Vec3::from).collect();
    let idx: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
    // part 0 (plain): vertices 0..4, the file's order; part 1 (mirror): 4..8, turned over
    assert_eq!(idx, [0, 1, 2, 0, 2, 3, 4, 6, 5, 4, 7, 6]);
    for t in idx.chunks(3) {
        let [a, b, c] = [0, 1, 2].map(|k| t[k] as usize);
        let face = (p[b] - p[a]).cross(p[c] - p[a]);
        assert!(
            face.dot(n[a]) > 0.0,
            "triangle {t:?} faces away from its normal"
        );
    }
    // the mirror part's vertices are the file's, mirrored in x about the node
    assert!(
        (p[5].x - 1.0).abs() < 1e-6 && (p[1].x + 1.0).abs() < 1e-6,
        "{p:?}"
    );
    let extras: serde_json::Value =
        serde_json::from_str(node.extras().as_ref().unwrap().get()).unwrap();
    let parts = extras["slidecast"]["parts"].as_array().unwrap();
    assert_eq!(parts[0]["winding_flipped"], false);
    assert_eq!(parts[1]["winding_flipped"], true);
    assert_eq!(parts[1]["node"], "mirror");
}

/// A texture PNG that would replace the mesh's own base colour picture (`map_Kd`) is refused
/// with exit 2 naming the picture; the picture is untouched and nothing is written.
#[test]
fn a_texture_png_onto_the_mesh_s_own_picture_is_refused() {
    let dir = common::Dir::new();
    let meshes = common::repo_root().join("meshes");
    for f in ["screen_uv.obj", "screen_uv.mtl", "screen_canvas.png"] {
        std::fs::copy(meshes.join(f), dir.join(f)).unwrap();
    }
    let before = std::fs::read(dir.join("screen_canvas.png")).unwrap();
    let text = std::fs::read_to_string(common::sample("texture_obj.toml"))
        .unwrap()
        .replace("../meshes/screen_uv.obj", "screen_uv.obj")
        .replace(
            "ambient = 0.3",
            "ambient = 0.3\nfile = \"screen_canvas.png\"",
        );
    let scene = dir.write("scene.toml", text);
    let o = dir.slidecast(["bake", scene.to_str().unwrap(), "-o", "out/t.glb"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("texture[0]") && stderr.contains("screen_canvas.png"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(dir.join("screen_canvas.png")).unwrap(),
        before
    );
    assert!(!dir.join("out").exists());
    // the listed inputs hold the picture
    let parsed = slidecast::scene::load_scene(&scene).unwrap();
    assert!(
        parsed
            .input_files()
            .iter()
            .any(|p| p.ends_with("screen_canvas.png")),
        "{:?}",
        parsed.input_files()
    );
}
