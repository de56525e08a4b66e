//! Images and textures: each image a written mesh uses becomes a glTF image (in the GLB's buffer,
//! or a file beside a `.gltf`) and a texture, all sharing one sampler (linear, mipmapped, clamped
//! to the edge). Images no written mesh uses are left out, and images whose bytes are identical
//! (two slides showing the built-in test card) are written once: one glTF image and texture
//! that each of their materials names.

use std::collections::{BTreeMap, HashMap, HashSet};

use gltf_json as json;
use json::validation::Checked::Valid;
use json::{Index, texture};

use super::super::{ExportError, ExportImage, ExportMaterial, ExportScene, files};
use super::Format;
use super::buffer::Builder;
use super::meshes::Prepared;

/// The texture of each image used, by index into [`ExportScene::images`].
pub(super) type TextureMap = BTreeMap<usize, Index<json::Texture>>;

/// The file extension for an image's MIME type, after checking that its bytes start with that
/// format's signature.
fn check_image(img: &ExportImage) -> Result<&'static str, ExportError> {
    const PNG: &[u8] = &[0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    const JPEG: &[u8] = &[0xFF, 0xD8, 0xFF];
    let bad = |reason: String| ExportError::BadImage {
        image: img.name.clone(),
        reason,
    };
    let (sig, ext) = match img.mime {
        "image/png" => (PNG, "png"),
        "image/jpeg" => (JPEG, "jpg"),
        other => {
            return Err(bad(format!(
                "MIME type {other:?} is neither image/png nor image/jpeg"
            )));
        }
    };
    if !img.encoded.starts_with(sig) {
        return Err(bad(format!(
            "the bytes are not a {} file",
            ext.to_uppercase()
        )));
    }
    Ok(ext)
}

/// Adds the image, texture (and, with the first, the sampler) of every image the `prepared`
/// meshes use, in the order the meshes first use them, once per distinct content (MIME type and
/// bytes; the image and texture take the first such image's name). Returns the textures and, for
/// [`Format::Gltf`], the `(file name, image index)` of each image to write beside the document
/// (`<stem>_<image name>.<content tag>.<ext>`, [`files::resource_name`]; two images of the same
/// name and bytes share one file).
pub(super) fn add_textures(
    b: &mut Builder,
    scene: &ExportScene,
    prepared: &[Prepared<'_>],
    format: Format,
    stem: &str,
) -> Result<(TextureMap, Vec<(String, usize)>), ExportError> {
    let mut image_files = Vec::new();
    let mut texture_of: TextureMap = BTreeMap::new();
    let mut used_files = HashSet::new();
    let mut by_content: HashMap<(&str, &[u8]), Index<json::Texture>> = HashMap::new();
    for p in prepared {
        let ExportMaterial::Textured { image } = p.src.material else {
            continue;
        };
        if texture_of.contains_key(&image) {
            continue;
        }
        let img = &scene.images[image];
        let ext = check_image(img)?;
        if let Some(&tex) = by_content.get(&(img.mime, img.encoded.as_slice())) {
            texture_of.insert(image, tex);
            continue;
        }
        if b.root.samplers.is_empty() {
            b.root.push(texture::Sampler {
                mag_filter: Some(Valid(texture::MagFilter::Linear)),
                min_filter: Some(Valid(texture::MinFilter::LinearMipmapLinear)),
                name: None,
                wrap_s: Valid(texture::WrappingMode::ClampToEdge),
                wrap_t: Valid(texture::WrappingMode::ClampToEdge),
                extensions: None,
                extras: None,
            });
        }
        let (buffer_view, mime_type, uri) = match format {
            Format::Glb => (
                Some(b.view(&img.encoded, None)),
                Some(json::image::MimeType(img.mime.to_owned())),
                None,
            ),
            Format::Gltf => {
                let base = format!("{stem}_{}", files::sanitize(&img.name));
                let file = files::resource_name(&base, &img.encoded, ext);
                let uri = files::uri_encode(&file);
                // A name already used holds the same bytes (the name tags the content).
                if used_files.insert(file.clone()) {
                    image_files.push((file, image));
                }
                (None, None, Some(uri))
            }
        };
        let source = b.root.push(json::Image {
            buffer_view,
            mime_type,
            name: Some(img.name.clone()),
            uri,
            extensions: None,
            extras: None,
        });
        let tex = b.root.push(json::Texture {
            name: Some(img.name.clone()),
            sampler: Some(Index::new(0)),
            source,
            extensions: None,
            extras: None,
        });
        texture_of.insert(image, tex);
        by_content.insert((img.mime, img.encoded.as_slice()), tex);
    }
    Ok((texture_of, image_files))
}
