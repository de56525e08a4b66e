//! Large coordinates (issue 14, item 3): `scenes/sphere.toml` moved by [d, d, 0] for d = 1e6,
//! 1e7, 1e8 bakes to triangles that all have area, placed where the scene puts them, and the
//! error the file reports is the error measured here, independently, on what the file holds:
//! the node's translation plus its float32 offsets (composed in f64, as a viewer's matrices
//! do), the float32 UVs and normals, the camera's float32 translation; the true point of each
//! sample is found on the analytic sphere and its exact UV by projecting it from the lamp into
//! the slide. A coordinate of 1e308 is refused at load, naming its key. The same measure checks
//! a quantized file (`compress = "quantize"`).

mod common;

use glam::{DVec2, DVec3};
use slidecast::scene::parse_scene;
use std::path::Path;

const SPHERE: &str = include_str!("../scenes/sphere.toml");

/// `scenes/sphere.toml` with every placing coordinate moved by `[d, d, 0]`.
fn moved(d: f64) -> String {
    SPHERE
        .lines()
        .map(|l| {
            let keys = ["position = [", "target = [", "center = [", "light = ["];
            match keys.iter().find(|k| l.starts_with(*k)) {
                Some(k) => {
                    let v: Vec<f64> = l[k.len()..l.len() - 1]
                        .split(',')
                        .map(|x| x.trim().parse().unwrap())
                        .collect();
                    format!("{k}{:?}, {:?}, {:?}]", v[0] + d, v[1] + d, v[2])
                }
                None => l.to_owned(),
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// `scenes/sphere.toml` with every placing coordinate's x moved by `speed * t` (the whole scene
/// travels along x), baked over `frames` frames at 1 fps.
fn travelling(speed: f64, frames: u32) -> String {
    let moved = SPHERE
        .lines()
        .map(|l| {
            let keys = ["position = [", "target = [", "center = [", "light = ["];
            match keys.iter().find(|k| l.starts_with(*k)) {
                Some(k) => {
                    let v: Vec<&str> = l[k.len()..l.len() - 1].split(',').collect();
                    format!(
                        "{k}\"{} + {speed:e}*t\", {}, {}]",
                        v[0].trim(),
                        v[1].trim(),
                        v[2].trim()
                    )
                }
                None => l.to_owned(),
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    format!("[output]\nframes = {frames}\nfps = 1\n{moved}")
}

/// glTF (Y up) to slidecast's world (Z up).
fn world(p: [f64; 3]) -> DVec3 {
    DVec3::new(p[0], -p[2], p[1])
}

/// What the file holds of one node: world vertices (translation + offsets), UVs, normals,
/// triangles, its extras.
struct Read {
    points: Vec<DVec3>,
    uvs: Vec<DVec2>,
    normals: Vec<DVec3>,
    triangles: Vec<[usize; 3]>,
    extras: serde_json::Value,
    eye: DVec3,
}

fn read(path: &Path, name: &str) -> Read {
    // without validation: the gltf crate refuses KHR_mesh_quantization, which it need not read
    let bytes = std::fs::read(path).unwrap();
    let doc = gltf::Gltf::from_slice_without_validation(&bytes).unwrap();
    let buffers = vec![gltf::buffer::Data(doc.blob.clone().unwrap())];
    let node_of = |n: &str| doc.nodes().find(|x| x.name() == Some(n)).unwrap();
    let node = node_of(name);
    let (t, _, scale) = node.transform().decomposed();
    let (t, scale) = (t.map(f64::from), f64::from(scale[0]));
    let prim = node.mesh().unwrap().primitives().next().unwrap();
    let r = prim.reader(|b| Some(&buffers[b.index()]));
    let points = vec3s(&prim.get(&gltf::Semantic::Positions).unwrap(), &buffers)
        .into_iter()
        .map(|p| world([0, 1, 2].map(|k| t[k] + scale * p[k])))
        .collect();
    let uvs = r
        .read_tex_coords(0)
        .unwrap()
        .into_f32()
        .map(|w| DVec2::new(w[0] as f64, w[1] as f64))
        .collect();
    let normals = vec3s(&prim.get(&gltf::Semantic::Normals).unwrap(), &buffers)
        .into_iter()
        .map(world)
        .collect();
    let idx: Vec<usize> = r
        .read_indices()
        .unwrap()
        .into_u32()
        .map(|i| i as usize)
        .collect();
    let extras = serde_json::from_str(node.extras().as_ref().unwrap().get()).unwrap();
    let (e, _, _) = node_of("eye").transform().decomposed();
    Read {
        points,
        uvs,
        normals,
        triangles: idx.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
        extras,
        eye: world(e.map(f64::from)),
    }
}

/// The VEC3 values of an accessor as a viewer reads them: float, or normalized BYTE / SHORT
/// (KHR_mesh_quantization) divided by 127 / 32767.
fn vec3s(a: &gltf::Accessor, buffers: &[gltf::buffer::Data]) -> Vec<[f64; 3]> {
    let view = a.view().unwrap();
    let data = &buffers[view.buffer().index()][view.offset() + a.offset()..];
    let size = a.size();
    let stride = view.stride().unwrap_or(size);
    let one = size / 3;
    (0..a.count())
        .map(|i| {
            [0, 1, 2].map(|k| {
                let b = &data[i * stride + k * one..];
                match a.data_type() {
                    gltf::accessor::DataType::F32 => {
                        f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                    }
                    gltf::accessor::DataType::I16 => {
                        assert!(a.normalized());
                        f64::from(i16::from_le_bytes([b[0], b[1]])) / 32767.0
                    }
                    gltf::accessor::DataType::I8 => {
                        assert!(a.normalized());
                        f64::from(b[0] as i8) / 127.0
                    }
                    t => panic!("unexpected component type {t:?}"),
                }
            })
        })
        .collect()
}

/// The nearer point where the line `o + s dir` meets the sphere (centre `c`, radius `r`) to
/// `near` (parameter closest to `s_near`), if it does.
fn sphere_hit(o: DVec3, dir: DVec3, c: DVec3, r: f64, s_near: f64) -> Option<DVec3> {
    let d = dir.normalize();
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.length_squared() - r * r);
    if disc < 0.0 {
        return None;
    }
    let q = disc.sqrt();
    let s = [-b - q, -b + q]
        .into_iter()
        .min_by(|x, y| (x - s_near).abs().total_cmp(&(y - s_near).abs()))?;
    Some(o + d * s)
}

/// Which normal decides whether a sample is on the silhouette (and gives the line its true point
/// is found along there).
#[derive(Clone, Copy, Debug)]
enum Normals {
    /// The blend of the corners' normals as the file holds them (8-bit where quantized).
    File,
    /// The sphere's own normal at the sample.
    Sphere,
}

/// The texture error of the written mesh at the bake's seven samples per triangle, measured as
/// design.md defines it, on the sphere: max over all samples.
fn measured_error(f: &Read, d: f64, scene_text: &str, normals: Normals) -> f64 {
    let scene = parse_scene(scene_text, Path::new("moved.toml"), Path::new(".")).unwrap();
    let pose = scene.pose(0).unwrap();
    let (light, frame) = (pose.projectors[0].light, pose.projectors[0].frame);
    let image = &scene.slides[0].image.rgba;
    let texels = DVec2::new(image.width() as f64, image.height() as f64);
    let (c, r) = (DVec3::new(d, d - 1.0, 1.5), 2.2);
    let samples = slidecast::bake::error::SAMPLES;
    let mut worst: f64 = 0.0;
    for t in &f.triangles {
        let [a, b, cc] = *t;
        for w in samples {
            let p = f.points[a] * w[0] + f.points[b] * w[1] + f.points[cc] * w[2];
            let shown = f.uvs[a] * w[0] + f.uvs[b] * w[1] + f.uvs[cc] * w[2];
            let n = match normals {
                Normals::File => {
                    (f.normals[a] * w[0] + f.normals[b] * w[1] + f.normals[cc] * w[2]).normalize()
                }
                Normals::Sphere => (p - c).normalize(),
            };
            let view = p - f.eye;
            let grazing = view.normalize().dot(n).abs() < slidecast::bake::error::GRAZING_COSINE;
            let truth = if grazing {
                sphere_hit(p, n, c, r, 0.0)
            } else {
                sphere_hit(f.eye, view, c, r, view.length())
            };
            let Some(q) = truth else { continue };
            let Some((uv, s)) = frame.project(light, q) else {
                continue;
            };
            if s <= 1.0 {
                worst = worst.max(((uv - shown) * texels).length());
            }
        }
    }
    worst
}

#[test]
fn the_moved_sphere_is_written_whole_and_its_error_is_the_written_one() {
    let dir = common::Dir::new();
    let base_path = dir.join("base.glb");
    let out = common::slidecast([
        "bake",
        "scenes/sphere.toml",
        "-o",
        base_path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let base = read(&base_path, "projection:lamp:ball");
    for d in [1e6, 1e7, 1e8] {
        let text = moved(d);
        let scene = dir.write(format!("moved_{d:e}.toml"), &text);
        let glb = dir.join(format!("moved_{d:e}.glb"));
        let out = common::slidecast(["bake", scene.to_str().unwrap(), "-o", glb.to_str().unwrap()]);
        assert!(
            out.status.success(),
            "{d:e}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let f = read(&glb, "projection:lamp:ball");
        let flat = f
            .triangles
            .iter()
            .filter(|t| {
                let [a, b, c] = t.map(|i| f.points[i]);
                (b - a).cross(c - a).length() < 1e-12
            })
            .count();
        assert_eq!(
            flat,
            0,
            "{d:e}: {flat} of {} triangles without area",
            f.triangles.len()
        );
        let reported = f.extras["slidecast"]["error_texels"]["max"]
            .as_f64()
            .unwrap();
        let measured = measured_error(&f, d, &text, Normals::Sphere);
        let accuracy = slidecast::bake::error::PROBE_ACCURACY_TEXELS;
        assert!(
            (reported - measured).abs() <= accuracy,
            "{d:e}: reported {reported}, measured on the file {measured}"
        );
        assert!(measured <= 0.5 + accuracy, "{d:e}: {measured} texels");
        eprintln!("{d:e}: reported {reported:.4}, measured on the file {measured:.4} texels");
        // where the bake made the same triangles, they sit where the unmoved ones do, moved
        if f.triangles == base.triangles {
            let shift = DVec3::new(d, d, 0.0);
            let off = f
                .points
                .iter()
                .zip(&base.points)
                .map(|(p, q)| (*p - shift - *q).length())
                .fold(0.0, f64::max);
            // the f64 bake's own root finding is relative to the coordinates' size (about
            // 1e-10 of it); float32 offsets from the node's centre add about 1e-7 m
            let allowed = 1e-10 * d + 1e-6;
            assert!(
                off < allowed,
                "{d:e}: vertices {off} m off the unmoved bake's"
            );
            eprintln!("{d:e}: same triangles, vertices within {off:.2e} m of the unmoved bake's");
        } else {
            // the f64 bake itself decides a few borders differently this far out
            assert!(d >= 1e7, "{d:e}: the bake changed its triangles");
        }
    }
}

#[test]
fn a_coordinate_of_1e308_is_refused_at_load_with_its_key() {
    let dir = common::Dir::new();
    let text = SPHERE.replace("center = [0, -1, 1.5]", "center = [1e308, -1, 1.5]");
    assert_ne!(text, SPHERE);
    let scene = dir.write("far.toml", &text);
    let out = common::slidecast(["bake", scene.to_str().unwrap(), "-o", "/dev/null/x.glb"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("surface[0].center[0]") && err.contains("1e15"),
        "{err}"
    );
    assert!(err.contains(":20:"), "the line of the key: {err}");
}

/// `compress = "quantize"`: the error measured here on the dequantized values of the file is
/// the one the file reports (the probe's, sample by sample: each sample's own error plus its own
/// increase), to the probe's accuracy, and within the tolerance. The silhouette test takes the
/// sphere's own normal, as the probe takes the surface's: with the file's 8-bit normals some
/// samples near the grazing cosine change sides and are measured along another line (0.504
/// texels here where the probe and the sphere's normals give 0.471; normals do not change
/// what an unlit viewer shows). Before, the report said the bake's own error plus the largest
/// increase of any sample (0.431 against 0.414 measured here): not the file's error.
#[test]
fn the_quantized_sphere_measured_on_the_file_is_the_reported_error() {
    let dir = common::Dir::new();
    let glb = dir.join("q.glb");
    let out = common::slidecast([
        "bake",
        "scenes/sphere.toml",
        "--compress",
        "quantize",
        "-o",
        glb.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let f = read(&glb, "projection:lamp:ball");
    let q = &f.extras["slidecast"]["quantization"];
    assert_eq!(q["quantized"], true, "{q}");
    let reported = q["error_texels"].as_f64().unwrap();
    let measured = measured_error(&f, 0.0, SPHERE, Normals::Sphere);
    let file_normals = measured_error(&f, 0.0, SPHERE, Normals::File);
    let accuracy = slidecast::bake::error::PROBE_ACCURACY_TEXELS;
    eprintln!(
        "quantized: reported {reported:.4}, measured on the file {measured:.4} texels \
         ({file_normals:.4} with the file's normals)"
    );
    assert!(
        (reported - measured).abs() <= accuracy,
        "reported {reported}, measured {measured}"
    );
    assert!(
        reported <= 0.5 && measured <= 0.5 + accuracy,
        "{reported} {measured}"
    );
}

/// The scene travels 1e13 m along x between its two frames (each frame's flipbook node is
/// written around its own centre, but the lamp, slide and eye that far out are placed by f64
/// steps of a few millimetres and the bake's own refinement falls short): written, the error is
/// over the tolerance even after the tighter bake, so it is refused as bad input (exit 2) naming
/// the key that puts the scene there, in the frame where it is farthest, before any file is
/// written. Travelling 1e16 m (past the 1e15 m bound a constant coordinate has at load) is
/// refused before the bake, naming the key and the frame; 1 m is baked.
#[test]
fn a_scene_that_travels_too_far_is_refused_naming_its_key() {
    let dir = common::Dir::new();
    let glb = dir.join("travels.glb");
    let run = |name: &str, speed: f64| {
        let scene = dir.write(name, travelling(speed, 2));
        let started = std::time::Instant::now();
        let out = common::slidecast(["bake", scene.to_str().unwrap(), "-o", glb.to_str().unwrap()]);
        (out, started.elapsed())
    };
    let (out, _) = run("travels.toml", 1e13);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("float32") && err.contains("projection:lamp:ball is wrong there"),
        "{err}"
    );
    // the key (with its line) farthest from the origin in the farthest frame: the eye, 1e13 + 15
    assert!(
        err.contains("travels.toml:7: `eye.position`") && err.contains("1.000e13 m"),
        "{err}"
    );
    assert!(!glb.exists(), "a refused bake wrote {}", glb.display());
    let (out, took) = run("beyond.toml", 1e16);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("beyond.toml:7: `eye.position[0]`") && err.contains("at frame 1"),
        "{err}"
    );
    assert!(took.as_secs_f64() < 5.0, "refused after {took:?}");
    let (out, _) = run("near.toml", 1.0);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
