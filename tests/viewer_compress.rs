//! `[output] compress = "quantize"` (and `--compress`) through the real binary: the file holds
//! KHR_mesh_quantization integers that decode to the float bake's vertices within half a step,
//! the texture error re-measured after quantizing stays within the tolerance, the Khronos
//! validator finds nothing, three.js plays it (frame i at i / fps) and Blender opens it.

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

#[test]
fn quantized_bakes_decode_to_the_float_bake_and_stay_within_the_tolerance() {
    let dir = common::Dir::new();
    // the quantized bake aims at 0.8 of its tolerance: the float bake at 0.4 is the same bake
    let float = bake(&dir, &scene(0.4, ""), "float.glb", &[]);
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
    let (fj, fb) = read_glb(&float);
    let (qj, qb) = read_glb(&quant);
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
    for name in [
        "projection:l1:sheet",
        "projection:l2:floor/0",
        "surface:sheet",
    ] {
        let (fnode, fprim) = node(&fj, name);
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
        let fp = read_accessor(&fj, &fb, fprim["attributes"]["POSITION"].as_u64().unwrap());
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
            let fu = read_accessor(&fj, &fb, uv);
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
            // the re-measured error is within the tolerance, and above the bake's own
            let x = &qnode["extras"]["slidecast"];
            let q = &x["quantization"];
            assert_eq!(q["quantized"], true, "{name}: {x}");
            let (baked, after) = (
                x["error_texels"]["max"].as_f64().unwrap(),
                q["error_texels"].as_f64().unwrap(),
            );
            assert!(
                baked <= 0.4 + 1e-9 && after > baked && after <= 0.5,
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
            && err.contains("none | quantize")
            && err.contains("s.toml:5"),
        "{err}"
    );
}
