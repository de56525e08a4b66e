//! `[output] compress = "quantize"` and `"meshopt"` (and `--compress`) through the real binary:
//! the file holds KHR_mesh_quantization integers that decode to the float bake's vertices within
//! half a step, the texture error re-measured after quantizing stays within the tolerance, the
//! Khronos validator finds nothing, three.js plays it (frame i at i / fps) and Blender opens it;
//! a meshopt file's EXT_meshopt_compression views decode (meshoptimizer's decoder, and
//! three.js's MeshoptDecoder) to the quantized file's data, and it is smaller.

mod common;

use std::path::Path;

use common::scenes::TWO_CLIPS;
use serde_json::Value;

/// A waving sheet under a still lamp (morph targets) and a still floor under a moving lamp (a
/// flipbook), `tolerance` texels, `extra` in `[output]`.
fn scene(tolerance: f64, extra: &str) -> String {
    format!(
        r#"[output]
frames = 6
fps = 12
tolerance = {tolerance}
{extra}
{TWO_CLIPS}"#
    )
}

/// A `.glb`'s JSON and binary chunk.
fn read_glb(path: &Path) -> (Value, Vec<u8>) {
    let d = std::fs::read(path).unwrap();
    let u32_at = |o: usize| u32::from_le_bytes(d[o..o + 4].try_into().unwrap()) as usize;
    let json_len = u32_at(12);
    let json: Value = serde_json::from_slice(&d[20..20 + json_len]).unwrap();
    let bin_start = 20 + json_len + 8;
    (
        json,
        d[bin_start..bin_start + u32_at(20 + json_len)].to_vec(),
    )
}

/// Accessor `i` as rows of numbers, decoded as a viewer does (normalized integers as
/// `q / q_max`).
fn read_accessor(json: &Value, bin: &[u8], i: u64) -> Vec<Vec<f64>> {
    let a = &json["accessors"][i as usize];
    let view = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let n = match a["type"].as_str().unwrap() {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        _ => 4,
    };
    let ct = a["componentType"].as_u64().unwrap();
    let size = match ct {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        _ => 4,
    };
    let stride = view["byteStride"].as_u64().map_or(n * size, |s| s as usize);
    let base = view["byteOffset"].as_u64().unwrap_or(0) as usize;
    let normalized = a["normalized"].as_bool().unwrap_or(false);
    (0..a["count"].as_u64().unwrap() as usize)
        .map(|k| {
            (0..n)
                .map(|c| {
                    let o = base + k * stride + c * size;
                    let b = &bin[o..o + size];
                    let (v, max) = match ct {
                        5120 => (f64::from(b[0] as i8), 127.0),
                        5121 => (f64::from(b[0]), 255.0),
                        5122 => (f64::from(i16::from_le_bytes([b[0], b[1]])), 32767.0),
                        5123 => (f64::from(u16::from_le_bytes([b[0], b[1]])), 65535.0),
                        _ => (f64::from(f32::from_le_bytes(b.try_into().unwrap())), 1.0),
                    };
                    if normalized { (v / max).max(-1.0) } else { v }
                })
                .collect()
        })
        .collect()
}

/// The node named `name` and its mesh's first primitive.
fn node<'a>(json: &'a Value, name: &str) -> (&'a Value, &'a Value) {
    let n = json["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["name"] == name)
        .unwrap_or_else(|| panic!("no node {name}"));
    let mesh = &json["meshes"][n["mesh"].as_u64().unwrap() as usize];
    (n, &mesh["primitives"][0])
}

fn bake(dir: &common::Dir, text: &str, out: &str, args: &[&str]) -> std::path::PathBuf {
    let scene = dir.write(format!("{out}.toml"), text);
    let path = dir.join(out);
    let mut all = vec![
        "bake".as_ref(),
        scene.as_os_str(),
        "-o".as_ref(),
        path.as_os_str(),
    ];
    all.extend(args.iter().map(std::ffi::OsStr::new));
    let o = dir.slidecast(all);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    path
}

/// The tolerance quantized node `name` of `quant` was baked to: the scene's (0.5), or
/// `slidecast.baked_tolerance` where its item was baked again.
fn baked_at(quant: &Value, name: &str) -> f64 {
    node(quant, name).0["extras"]["slidecast"]["baked_tolerance"]
        .as_f64()
        .unwrap_or(0.5)
}

#[test]
fn quantized_bakes_decode_to_the_float_bake_and_stay_within_the_tolerance() {
    let dir = common::Dir::new();
    let quant = bake(
        &dir,
        &scene(0.5, "compress = \"quantize\""),
        "quant.glb",
        &[],
    );
    let flag = bake(
        &dir,
        &scene(0.5, ""),
        "flag.glb",
        &["--compress", "quantize"],
    );
    let (qj, qb) = read_glb(&quant);
    // each item is baked at the whole tolerance first, and again tighter where its error
    // re-measured after quantizing would not fit (the waving sheet here): the float bake at
    // the tolerance a node was baked to is the same bake
    let names = [
        "projection:l1:sheet",
        "projection:l2:floor/0",
        "surface:sheet",
    ];
    let float = bake(&dir, &scene(0.5, ""), "float.glb", &[]);
    let mut floats = vec![(0.5, read_glb(&float))];
    for name in names {
        let t = baked_at(&qj, name);
        if floats.iter().all(|f| f.0 != t) {
            let twin = bake(&dir, &scene(t, ""), &format!("float_{t}.glb"), &[]);
            floats.push((t, read_glb(&twin)));
        }
    }
    // --compress does what the key does (the files differ only in the scene path they name)
    let (mut gj, gb) = read_glb(&flag);
    gj["asset"] = qj["asset"].clone();
    assert!(
        gj == qj && gb == qb,
        "--compress quantize differs from compress = \"quantize\""
    );
    assert_eq!(
        qj["extensionsRequired"],
        serde_json::json!(["KHR_mesh_quantization"])
    );
    for name in names {
        let t = baked_at(&qj, name);
        let (_, (fj, fb)) = floats.iter().find(|f| f.0 == t).unwrap();
        let (fnode, fprim) = node(fj, name);
        let (qnode, qprim) = node(&qj, name);
        // the float node is placed at its own centre too (POSITION holds offsets from it)
        let ft: Vec<f64> = serde_json::from_value(fnode["translation"].clone()).unwrap();
        let c: Vec<f64> = serde_json::from_value(qnode["translation"].clone()).unwrap();
        let s = qnode["scale"][0].as_f64().unwrap();
        assert!(s > 0.0, "{name}: scale {s}");
        let pos = qprim["attributes"]["POSITION"].as_u64().unwrap();
        assert_eq!(
            qj["accessors"][pos as usize]["componentType"], 5122,
            "{name}: SHORT"
        );
        let step = s / 32767.0;
        let fp = read_accessor(fj, fb, fprim["attributes"]["POSITION"].as_u64().unwrap());
        let qp = read_accessor(&qj, &qb, pos);
        assert_eq!(fp.len(), qp.len(), "{name}");
        for (f, q) in fp.iter().zip(&qp) {
            for k in 0..3 {
                let d = (c[k] + s * q[k] - (ft[k] + f[k])).abs();
                assert!(
                    d <= 0.51 * step + 1e-6 * (ft[k] + f[k]).abs(),
                    "{name}: {d} > half a step {step}"
                );
            }
        }
        if let Some(uv) = fprim["attributes"]["TEXCOORD_0"].as_u64() {
            let fu = read_accessor(fj, fb, uv);
            let qu = read_accessor(
                &qj,
                &qb,
                qprim["attributes"]["TEXCOORD_0"].as_u64().unwrap(),
            );
            for (f, q) in fu.iter().zip(&qu) {
                assert!(
                    (f[0] - q[0]).abs() <= 0.51 / 65535.0 && (f[1] - q[1]).abs() <= 0.51 / 65535.0
                );
            }
            // the re-measured error is within the tolerance; quantizing moved some sample's
            // error measurably, and the sample by sample figure is at most the bake's own
            // plus the largest increase (what was reported before it was per sample)
            let x = &qnode["extras"]["slidecast"];
            let q = &x["quantization"];
            assert_eq!(q["quantized"], true, "{name}: {x}");
            let (baked, added, after) = (
                x["error_texels"]["max"].as_f64().unwrap(),
                q["added_error_texels"].as_f64().unwrap(),
                q["error_texels"].as_f64().unwrap(),
            );
            assert!(
                added > 0.004 && after <= baked + added + 1e-12 && after <= 0.5,
                "{name}: {x}"
            );
        }
    }
    let (fs, qs) = (
        std::fs::metadata(&float).unwrap().len(),
        std::fs::metadata(&quant).unwrap().len(),
    );
    assert!(qs < fs, "quantized {qs} B, float {fs} B");
    if let Some(v) = common::tools::require_validator() {
        v.validate(&quant).assert_clean("quant.glb");
    }
    if let Some(b) = common::tools::require_blender() {
        let r = b.import_report(&quant);
        let o = r.object("projection:l1:sheet");
        assert_eq!(o.shape_keys, 7, "Blender: basis + 6 frames");
    }
    if let Some(three) = common::tools::require_threejs() {
        let files = [common::tools::ThreeJsFile {
            path: quant.clone(),
            fps: 12.0,
            frames: 6,
        }];
        let r = &three.probe(&files).files[0];
        for (i, f) in r.frames.iter().enumerate() {
            let shown: Vec<&String> = f
                .visible
                .iter()
                .filter(|n| n.starts_with("projection:l2:floor/"))
                .collect();
            assert_eq!(
                shown,
                [&format!("projection:l2:floor/{i}")],
                "three.js frame {i}"
            );
            let m = &f.morph["projection:l1:sheet"];
            assert!(
                m.target == i && m.error <= 1e-3 * m.step,
                "three.js frame {i}: {m:?}"
            );
        }
    }
}

#[test]
fn a_bad_compress_value_is_an_input_error() {
    let dir = common::Dir::new();
    let path = dir.write("s.toml", scene(0.5, "compress = \"zip\""));
    let o = dir.slidecast(["bake".as_ref(), path.as_os_str()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("output.compress")
            && err.contains("none | quantize | meshopt")
            && err.contains("s.toml:5"),
        "{err}"
    );
}

/// The bytes of bufferView `k` of a `.glb` (`json`, `bin`), decoded from EXT_meshopt_compression
/// with meshoptimizer's own decoder where the view has it.
fn view_bytes(json: &Value, bin: &[u8], k: usize) -> Vec<u8> {
    let view = &json["bufferViews"][k];
    let Some(ext) = view["extensions"].get("EXT_meshopt_compression") else {
        assert_eq!(view["buffer"], 0, "view {k}");
        let o = view["byteOffset"].as_u64().unwrap_or(0) as usize;
        return bin[o..o + view["byteLength"].as_u64().unwrap() as usize].to_vec();
    };
    assert_eq!(ext["buffer"], 0, "view {k}: {ext}");
    let o = ext["byteOffset"].as_u64().unwrap_or(0) as usize;
    let data = &bin[o..o + ext["byteLength"].as_u64().unwrap() as usize];
    let (count, stride) = (
        ext["count"].as_u64().unwrap() as usize,
        ext["byteStride"].as_u64().unwrap() as usize,
    );
    assert_eq!(
        (count * stride) as u64,
        view["byteLength"].as_u64().unwrap(),
        "view {k}: {ext}"
    );
    assert!(ext.get("filter").is_none(), "view {k}: no lossy filter");
    let index = |v: Vec<u32>| -> Vec<u8> {
        v.iter()
            .flat_map(|i| {
                let b = i.to_le_bytes();
                b[..stride].to_vec()
            })
            .collect()
    };
    match ext["mode"].as_str().unwrap() {
        "TRIANGLES" => index(meshopt::decode_index_buffer::<u32>(data, count).unwrap()),
        "INDICES" => index(meshopt::decode_index_sequence::<u32>(data, count).unwrap()),
        "ATTRIBUTES" => {
            assert_eq!(data[0], 0xa0, "view {k}: bitstream version 0");
            macro_rules! rows {
                ($($s:literal)*) => {
                    match stride {
                        $($s => meshopt::decode_vertex_buffer::<[u8; $s]>(data, count)
                            .unwrap()
                            .concat(),)*
                        _ => panic!("view {k}: stride {stride}"),
                    }
                };
            }
            rows!(4 8 12 16)
        }
        m => panic!("view {k}: mode {m}"),
    }
}

/// Triangles with their corners rotated to start at the smallest index (winding kept).
fn canonical_triangles(indices: &[u32]) -> Vec<[u32; 3]> {
    indices
        .chunks(3)
        .map(|t| {
            let k = (0..3).min_by_key(|&k| t[k]).unwrap();
            [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
        })
        .collect()
}

fn u16s_or_u32s(bytes: &[u8], stride: usize) -> Vec<u32> {
    bytes
        .chunks(stride)
        .map(|c| match c {
            [a, b] => u32::from(u16::from_le_bytes([*a, *b])),
            _ => u32::from_le_bytes(c.try_into().unwrap()),
        })
        .collect()
}

#[test]
fn meshopt_bakes_decode_to_the_quantized_bake_and_are_smaller() {
    let dir = common::Dir::new();
    let float = bake(&dir, &scene(0.5, ""), "float.glb", &[]);
    let quant = bake(
        &dir,
        &scene(0.5, "compress = \"quantize\""),
        "quant.glb",
        &[],
    );
    let mopt = bake(&dir, &scene(0.5, "compress = \"meshopt\""), "mopt.glb", &[]);
    let flag = bake(
        &dir,
        &scene(0.5, ""),
        "flag.glb",
        &["--compress", "meshopt"],
    );
    let (qj, qb) = read_glb(&quant);
    let (mut mj, mb) = read_glb(&mopt);
    let (mut gj, gb) = read_glb(&flag);
    gj["asset"] = mj["asset"].clone();
    assert!(
        gj == mj && gb == mb,
        "--compress meshopt differs from compress = \"meshopt\""
    );
    assert_eq!(
        mj["extensionsRequired"],
        serde_json::json!(["KHR_mesh_quantization", "EXT_meshopt_compression"])
    );
    // buffer 1: the placeholder without data, as long as every view it holds decoded
    let fallback = &mj["buffers"][1];
    assert!(fallback.get("uri").is_none(), "{fallback}");
    assert_eq!(
        fallback["extensions"]["EXT_meshopt_compression"]["fallback"],
        true
    );
    let views = mj["bufferViews"].as_array().unwrap().clone();
    let qviews = qj["bufferViews"].as_array().unwrap();
    assert_eq!(views.len(), qviews.len());
    let mut encoded = 0;
    let mut modes = std::collections::BTreeSet::new();
    let mut fallback_end = 0;
    for (k, (v, q)) in views.iter().zip(qviews).enumerate() {
        let got = view_bytes(&mj, &mb, k);
        let want = view_bytes(&qj, &qb, k);
        assert_eq!(got.len(), want.len(), "view {k}");
        match v["extensions"].get("EXT_meshopt_compression") {
            Some(ext) => {
                encoded += 1;
                assert_eq!(v["buffer"], 1, "view {k}");
                let end = v["byteOffset"].as_u64().unwrap() + v["byteLength"].as_u64().unwrap();
                fallback_end = fallback_end.max(end);
                assert!(
                    ext["byteLength"].as_u64().unwrap() < v["byteLength"].as_u64().unwrap(),
                    "view {k} kept encoded but not smaller: {ext}"
                );
                let mode = ext["mode"].as_str().unwrap().to_owned();
                if mode == "TRIANGLES" {
                    let s = ext["byteStride"].as_u64().unwrap() as usize;
                    assert_eq!(
                        canonical_triangles(&u16s_or_u32s(&got, s)),
                        canonical_triangles(&u16s_or_u32s(&want, s)),
                        "view {k}: the same triangles, winding and order"
                    );
                } else {
                    assert!(got == want, "view {k} ({mode}) decodes to other bytes");
                }
                modes.insert(mode);
            }
            None => assert!(got == want, "view {k} (not encoded) differs"),
        }
        for key in ["byteLength", "byteStride", "target"] {
            assert_eq!(v[key], q[key], "view {k}: {key}");
        }
    }
    assert!(fallback_end <= fallback["byteLength"].as_u64().unwrap());
    assert!(encoded >= 6, "only {encoded} views encoded");
    for m in ["ATTRIBUTES", "TRIANGLES"] {
        assert!(modes.contains(m), "no {m} view: {modes:?}");
    }
    // everything else is the quantized file's
    for key in [
        "bufferViews",
        "buffers",
        "extensionsUsed",
        "extensionsRequired",
        "asset",
    ] {
        mj.as_object_mut().unwrap().remove(key);
    }
    let mut qj2 = qj.clone();
    for key in [
        "bufferViews",
        "buffers",
        "extensionsUsed",
        "extensionsRequired",
        "asset",
    ] {
        qj2.as_object_mut().unwrap().remove(key);
    }
    assert!(
        mj == qj2,
        "meshopt's document differs from quantize's beyond its views"
    );
    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    let (fs, qs, ms) = (size(&float), size(&quant), size(&mopt));
    assert!(
        ms < qs && qs < fs,
        "float {fs} B, quantize {qs} B, meshopt {ms} B"
    );
    if let Some(v) = common::tools::require_validator() {
        v.validate(&mopt).assert_clean("mopt.glb");
    }
    if let Some(three) = common::tools::require_threejs() {
        threejs_sees_the_quantized_geometry(&three, &qj, [&float, &quant, &mopt]);
    }
}

/// In three.js (with its MeshoptDecoder), the meshopt file holds the quantized file's vertices,
/// UVs, morph deltas and node transforms bit for bit, its triangles up to a rotation of their
/// corners, the float file's vertices within half a quantization step, and it plays like the
/// others.
/// `quant_json` is the quantized file's JSON (its nodes' translation and scale).
fn threejs_sees_the_quantized_geometry(
    three: &common::tools::ThreeJs,
    quant_json: &Value,
    files: [&Path; 3],
) {
    let files: Vec<common::tools::ThreeJsFile> = files
        .iter()
        .map(|p| common::tools::ThreeJsFile {
            path: p.to_path_buf(),
            fps: 12.0,
            frames: 6,
        })
        .collect();
    let (float_json, _) = read_glb(&files[0].path);
    let r = three.probe_geometry(&files);
    let (f, q, m) = (&r.files[0], &r.files[1], &r.files[2]);
    assert_eq!(m.geometry.len(), q.geometry.len());
    assert!(m.geometry.len() >= 3, "{:?}", m.geometry.keys());
    for (name, mg) in &m.geometry {
        let qg = &q.geometry[name];
        assert!(
            mg.position == qg.position && mg.uv == qg.uv && mg.morph == qg.morph,
            "three.js {name}: meshopt's vertices differ from quantize's"
        );
        assert_eq!(mg.matrix, qg.matrix, "three.js {name}: node transform");
        assert_eq!(
            canonical_triangles(&mg.index),
            canonical_triangles(&qg.index),
            "three.js {name}: triangles"
        );
        // positions against the float file's (a float node's transform is its translation, the
        // centre it is written around): within half a step of the quantized node's scale, for
        // the nodes baked at the scene's tolerance (one baked again tighter for quantizing is
        // compared with its float twin in the test above)
        if baked_at(quant_json, name) != 0.5 {
            continue;
        }
        let fg = &f.geometry[name];
        let (fnode, _) = node(&float_json, name);
        let ft: Vec<f64> = serde_json::from_value(fnode["translation"].clone()).unwrap();
        let (qnode, _) = node(quant_json, name);
        let t: Vec<f64> = serde_json::from_value(qnode["translation"].clone()).unwrap();
        // (a flipbook node hidden at t = 0 has scale 0: the step is in its extras)
        let step = qnode["extras"]["slidecast"]["quantization"]["position_step"]
            .as_f64()
            .unwrap();
        let s = step * 32767.0;
        assert_eq!(fg.position.len(), mg.position.len(), "{name}");
        for (v, (a, b)) in mg.position.chunks(3).zip(fg.position.chunks(3)).enumerate() {
            for c in 0..3 {
                let world = t[c] + s * a[c];
                let want = ft[c] + b[c];
                assert!(
                    (world - want).abs() <= 0.51 * step + 1e-6 * want.abs(),
                    "three.js {name} vertex {v}: {world} vs {want} (step {step})"
                );
            }
        }
    }
    assert_eq!(m.frames.len(), 6);
    for (i, (mf, qf)) in m.frames.iter().zip(&q.frames).enumerate() {
        assert_eq!(mf.visible, qf.visible, "three.js frame {i}");
        let (a, b) = (
            &mf.morph["projection:l1:sheet"],
            &qf.morph["projection:l1:sheet"],
        );
        assert!(
            a.target == i && a.error == b.error,
            "three.js frame {i}: {a:?} vs {b:?}"
        );
    }
}
