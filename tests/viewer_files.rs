//! What the written files hold for a viewer, through the real binary: identical slide images
//! embedded once; the projectors' spot lights, their `intensity` and `[output] lights`.

mod common;

use std::path::{Path, PathBuf};

/// Two projectors, each with its own slide and sheet; `slide2_image` is `image = ...` for the
/// second slide or empty (the built-in card, as the first); `extra_projector` goes into the
/// first `[[projector]]`, `output` into `[output]`.
fn two_slides(slide2_image: &str, extra_projector: &str, output: &str) -> String {
    format!(
        r#"[output]
file = "out.glb"
{output}

[[slide]]
name = "c1"
size = [4, 3]
center = [0, -6, 5.5]
[[slide]]
name = "c2"
{slide2_image}
size = [4, 3]
center = [40, -6, 5.5]

[[projector]]
name = "l1"
light = [0, -11, 10]
slide = "c1"
{extra_projector}
[[projector]]
name = "l2"
light = [40, -11, 10]
slide = "c2"

[[surface]]
name = "sheet"
kind = "graph"
z = "0.3*sin(x)"
x = [-8, 8]
y = [-6, 6]
resolution = [8, 8]
[[surface]]
name = "floor"
kind = "graph"
z = "0.3*cos(y)"
x = [32, 48]
y = [-6, 6]
resolution = [8, 8]

[[projection]]
projector = "l1"
surface = "sheet"
resolution = [8, 8]
[[projection]]
projector = "l2"
surface = "floor"
resolution = [8, 8]
"#
    )
}

/// Bakes `text` to `name` (`.glb` or `.gltf`) in `dir`; panics on failure.
fn bake(dir: &common::Dir, text: &str, name: &str) -> PathBuf {
    let scene = dir.write("scene.toml", text);
    let out = dir.join(name);
    let o = dir.slidecast([
        "bake".as_ref(),
        scene.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// The glTF JSON of a `.glb` or `.gltf`.
fn json_of(path: &Path) -> serde_json::Value {
    let g = gltf::Gltf::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::to_value(g.document.into_json()).unwrap()
}

fn len(v: &serde_json::Value, key: &str) -> usize {
    v[key].as_array().map_or(0, Vec::len)
}

/// The texture index each textured material samples.
fn material_textures(v: &serde_json::Value) -> Vec<u64> {
    v["materials"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|m| m["pbrMetallicRoughness"]["baseColorTexture"]["index"].as_u64())
        .collect()
}

#[test]
fn two_slides_with_the_built_in_card_embed_it_once() {
    let dir = common::Dir::new();
    let glb = bake(&dir, &two_slides("", "", ""), "same.glb");
    let v = json_of(&glb);
    assert_eq!(len(&v, "images"), 1, "{}", v["images"]);
    assert_eq!(len(&v, "textures"), 1);
    assert_eq!(
        material_textures(&v),
        [0, 0],
        "both materials sample the one texture"
    );
    let validator = common::tools::require_validator();
    if let Some(val) = &validator {
        val.validate(&glb).assert_clean("same.glb");
    }
    // a .gltf writes the one image beside it once
    let gltf = bake(&dir, &two_slides("", "", ""), "same.gltf");
    let images: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("same_") && n.ends_with(".png"))
        .collect();
    assert_eq!(images.len(), 1, "{images:?}");
    assert_eq!(len(&json_of(&gltf), "images"), 1);

    // two different pictures stay two
    let picture = image::RgbaImage::from_fn(16, 12, |x, y| {
        image::Rgba([x as u8 * 16, y as u8 * 20, 90, 255])
    });
    picture.save(dir.join("other.png")).unwrap();
    let two = bake(
        &dir,
        &two_slides("image = \"other.png\"", "", ""),
        "two.glb",
    );
    let v2 = json_of(&two);
    assert_eq!(len(&v2, "images"), 2);
    assert_eq!(material_textures(&v2), [0, 1]);
    let (one_size, two_size) = (
        std::fs::metadata(&glb).unwrap().len(),
        std::fs::metadata(&two).unwrap().len(),
    );
    let card = slidecast::scene::image::test_card(1024, 768).encoded.len() as u64;
    assert!(
        one_size + card > two_size,
        "one card ({one_size} B) + the card's bytes ({card} B) should exceed two pictures ({two_size} B)"
    );
    if let Some(val) = &validator {
        val.validate(&two).assert_clean("two.glb");
    }
}

/// The `KHR_lights_punctual` lights of a document, `(name, intensity)`.
fn lights(v: &serde_json::Value) -> Vec<(String, f64)> {
    v["extensions"]["KHR_lights_punctual"]["lights"]
        .as_array()
        .map(|l| {
            l.iter()
                .map(|l| {
                    (
                        l["name"].as_str().unwrap().to_owned(),
                        l["intensity"].as_f64().unwrap(),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

fn node_names(v: &serde_json::Value) -> Vec<String> {
    v["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|n| n["name"].as_str().map(str::to_owned))
        .collect()
}

#[test]
fn projector_lights_default_to_zero_candela_and_take_the_intensity_given() {
    let dir = common::Dir::new();
    let v = json_of(&bake(&dir, &two_slides("", "", ""), "default.glb"));
    assert_eq!(
        lights(&v),
        [
            ("projector:l1".to_owned(), 0.0),
            ("projector:l2".to_owned(), 0.0)
        ]
    );
    assert_eq!(
        slidecast::scene::DEFAULT_PROJECTOR_INTENSITY,
        0.0,
        "the README says the default is 0 cd"
    );
    let lit = bake(
        &dir,
        &two_slides("", "intensity = \"1500 * 2\"", ""),
        "lit.glb",
    );
    let v = json_of(&lit);
    assert_eq!(
        lights(&v),
        [
            ("projector:l1".to_owned(), 3000.0),
            ("projector:l2".to_owned(), 0.0)
        ]
    );
    if let Some(val) = common::tools::require_validator() {
        val.validate(&lit).assert_clean("lit.glb");
    }
}

#[test]
fn lights_false_writes_no_lamp_nor_its_track() {
    let dir = common::Dir::new();
    // a moving lamp: its node would carry a track
    let text = two_slides("", "", "lights = false\nframes = 3")
        .replace("light = [0, -11, 10]", "light = [\"0.5*t\", -11, 10]");
    let out = bake(&dir, &text, "dark.glb");
    let v = json_of(&out);
    assert!(lights(&v).is_empty(), "{}", v["extensions"]);
    let names = node_names(&v);
    assert!(
        names.iter().all(|n| !n.starts_with("projector:")),
        "{names:?}"
    );
    assert!(
        names.iter().any(|n| n.starts_with("projection:l1:sheet")),
        "{names:?}"
    );
    let used = v["extensionsUsed"].to_string();
    assert!(!used.contains("KHR_lights_punctual"), "{used}");
    // the bake still animates (the projection moves with the lamp)
    assert_eq!(len(&v, "animations"), 1);
    if let Some(val) = common::tools::require_validator() {
        val.validate(&out).assert_clean("dark.glb");
    }
    let lit = json_of(&bake(
        &dir,
        &text.replace("lights = false", "lights = true"),
        "l.glb",
    ));
    assert_eq!(lights(&lit).len(), 2);
}

#[test]
fn a_bad_intensity_is_an_input_error_naming_key_and_line() {
    for (value, expected) in [
        ("-1", "expected candela, a number >= 0"),
        ("\"100*t\"", "cannot depend on t"),
        ("\"1/0\"", "expected a finite number"),
    ] {
        let dir = common::Dir::new();
        let text = two_slides("", &format!("intensity = {value}"), "");
        let line = text
            .lines()
            .position(|l| l.starts_with("intensity"))
            .unwrap()
            + 1;
        let scene = dir.write("scene.toml", &text);
        let o = dir.slidecast(["bake".as_ref(), scene.as_os_str()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{value}: {err}");
        assert!(
            err.contains("projector[0].intensity")
                && err.contains(expected)
                && err.contains(&format!("scene.toml:{line}")),
            "{value}: {err}"
        );
    }
}
