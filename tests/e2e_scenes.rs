//! End to end: the real binary bakes the built-in demo and every sample scene in `scenes/`; each
//! output is read back with the `gltf` crate, passes the Khronos glTF-Validator with 0 errors and
//! 0 warnings, and imports into Blender with the named objects, a UV layer and the image.

mod common;

use std::path::{Path, PathBuf};

fn sample_scenes() -> Vec<PathBuf> {
    let v = common::sample_scenes();
    assert!(v.len() >= 8, "expected the sample scenes, found {v:?}");
    v
}

/// Checks a baked file by reading it back: node names, attributes, texture, extras within
/// tolerance. Returns the names of the baked (projection, illusion and reflection) nodes.
fn check_readback(path: &Path, tolerance: f64) -> Vec<String> {
    let (doc, buffers, images) =
        gltf::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let names: Vec<String> = doc
        .nodes()
        .filter_map(|n| n.name().map(str::to_string))
        .collect();
    assert!(
        names.iter().any(|n| n == "eye"),
        "{}: no eye node in {names:?}",
        path.display()
    );
    // a scene with projections has its projectors (reflection-only scenes have none)
    assert!(
        !names.iter().any(|n| n.starts_with("projection:"))
            || names.iter().any(|n| n.starts_with("projector:")),
        "{}: no projector node",
        path.display()
    );
    // a surface with a [[texture]] is written as its texture node instead of its grey copy
    assert!(
        names
            .iter()
            .any(|n| n.starts_with("surface:") || n.starts_with("texture:")),
        "{}: no surface node",
        path.display()
    );
    assert!(!images.is_empty(), "{}: no image", path.display());
    let mut projections = Vec::new();
    for node in doc.nodes() {
        let Some(name) = node.name() else { continue };
        if name.starts_with("texture:") {
            check_texture_node(&node, &buffers, &images);
            projections.push(name.to_string());
            continue;
        }
        // baked items: projections, illusion clouds and reflections
        let Some(kind) = ["projection", "illusion", "reflection"]
            .into_iter()
            .find(|k| name.starts_with(&format!("{k}:")))
        else {
            continue;
        };
        projections.push(name.to_string());
        let mesh = node.mesh().expect("baked node has a mesh");
        for prim in mesh.primitives() {
            for sem in [
                gltf::Semantic::Positions,
                gltf::Semantic::Normals,
                gltf::Semantic::TexCoords(0),
                gltf::Semantic::Colors(0),
            ] {
                assert!(prim.get(&sem).is_some(), "{name}: no {sem:?}");
            }
            assert!(
                prim.material()
                    .pbr_metallic_roughness()
                    .base_color_texture()
                    .is_some(),
                "{name}: no base colour texture"
            );
            let reader = prim.reader(|b| Some(&buffers[b.index()]));
            for uv in reader.read_tex_coords(0).unwrap().into_f32() {
                assert!(
                    uv.iter()
                        .all(|c| c.is_finite() && (-1e-6..=1.0 + 1e-6).contains(&(*c as f64))),
                    "{name}: UV {uv:?}"
                );
            }
            for p in reader.read_positions().unwrap() {
                assert!(p.iter().all(|c| c.is_finite()), "{name}: position {p:?}");
            }
        }
        let extras: serde_json::Value =
            serde_json::from_str(node.extras().as_ref().expect("extras").get()).unwrap();
        let s = &extras["slidecast"];
        assert_eq!(s["kind"], kind);
        assert!(s["triangles"].as_u64().unwrap() > 0, "{name}: no triangles");
        let max = s["error_texels"]["max"].as_f64().unwrap();
        let p99 = s["error_texels"]["p99"].as_f64().unwrap();
        assert!(
            max <= tolerance,
            "{name}: measured error {max} above the tolerance {tolerance}"
        );
        assert!(p99 <= max);
    }
    assert!(!projections.is_empty(), "{}: no baked node", path.display());
    projections
}

/// A `texture:<surface>` node: the surface's mesh with its UVs in 0..1 and an unlit material
/// showing a baked image that is not empty (some texel lit above black).
fn check_texture_node(
    node: &gltf::Node,
    buffers: &[gltf::buffer::Data],
    images: &[gltf::image::Data],
) {
    let name = node.name().unwrap_or_default();
    let mesh = node.mesh().expect("texture node has a mesh");
    for prim in mesh.primitives() {
        for sem in [
            gltf::Semantic::Positions,
            gltf::Semantic::Normals,
            gltf::Semantic::TexCoords(0),
        ] {
            assert!(prim.get(&sem).is_some(), "{name}: no {sem:?}");
        }
        let info = prim
            .material()
            .pbr_metallic_roughness()
            .base_color_texture()
            .unwrap_or_else(|| panic!("{name}: no base colour texture"));
        let image = &images[info.texture().source().index()];
        assert!(
            image.pixels.iter().any(|&b| b > 0),
            "{name}: the baked image is black"
        );
        let reader = prim.reader(|b| Some(&buffers[b.index()]));
        assert!(
            reader
                .read_tex_coords(0)
                .unwrap()
                .into_f32()
                .all(|uv| uv.iter().all(|c| c.is_finite()))
        );
    }
    let extras: serde_json::Value =
        serde_json::from_str(node.extras().as_ref().expect("extras").get()).unwrap();
    assert_eq!(extras["slidecast"]["kind"], "texture", "{name}");
    assert!(
        extras["slidecast"]["lit_texels"].as_u64().unwrap() > 0,
        "{name}: nothing lit"
    );
}

fn external_checks(path: &Path, projections: &[String]) {
    if let Some(v) = common::tools::require_validator() {
        v.validate(path).assert_clean(&path.display().to_string());
    }
    if let Some(b) = common::tools::require_blender() {
        let r = b.import_report(path);
        r.object("eye");
        for p in projections {
            let o = r.object(p);
            assert!(!o.uv_layers.is_empty(), "{p}: Blender made no UV layer");
            assert!(o.faces > 0, "{p}: no faces in Blender");
        }
        assert!(
            !r.images.is_empty(),
            "{}: Blender loaded no image",
            path.display()
        );
    }
}

#[test]
fn the_built_in_demo_bakes_to_out_demo_glb() {
    let dir = common::Dir::new();
    let out = dir.slidecast(["bake"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // the report is on stdout
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("projection:lamp:sheet") && stdout.contains("texture error max"),
        "{stdout}"
    );
    // the thesis's animated scene: one triangulation for all frames, written as morph targets
    assert!(
        stdout.contains("projection:lamp:sheet over 120 frames as morph targets"),
        "{stdout}"
    );
    // no progress bar drawing when stderr is not a terminal: nothing at all there
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.is_empty(), "{stderr:?}");
    let file = dir.path().join("out").join("demo.glb");
    let projections = check_readback(&file, 0.5);
    external_checks(&file, &projections);
}

#[test]
fn every_sample_scene_bakes_and_opens() {
    let dir = common::Dir::new();
    for scene in sample_scenes() {
        let stem = scene.file_stem().unwrap().to_str().unwrap().to_string();
        let ext = if stem.contains("gltf") { "gltf" } else { "glb" };
        let file = dir.path().join(format!("{stem}.{ext}"));
        let out = dir.slidecast([
            "bake".as_ref(),
            scene.as_os_str(),
            "-o".as_ref(),
            file.as_os_str(),
        ]);
        assert!(
            out.status.success(),
            "{stem}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let projections = check_readback(&file, 0.5);
        external_checks(&file, &projections);
    }
}
