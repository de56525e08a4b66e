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
    // vertices, UVs, normals and indices: the asset's, part after part, bit for bit as f32
    let asset = load_asset(&common::repo_root().join("meshes/screen_uv.obj")).unwrap();
    let r = prim.reader(|b| Some(&buffers[b.index()]));
    let positions: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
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
