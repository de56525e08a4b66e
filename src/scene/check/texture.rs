//! The check of `[[texture]]`: the surface it bakes into, the projections it bakes (each onto
//! that surface), the texture's size within the memory budget ([`MAX_TEXTURE_SIDE`],
//! [`MAX_TEXTURE_TEXELS`]), the choices `uv`, `base` and `blend`, `ambient`, `margin`,
//! `samples`, `file`, and, for a mesh surface, its own asset: every part must carry UVs, and a
//! part's base colour texture is decoded here so that a bad picture is bad input before baking.

use ::image::RgbaImage;

use super::*;
use crate::surface::asset::{ImageSource, MeshAsset};

/// A texture wider or taller than this is refused (the same bound as slide images).
pub const MAX_TEXTURE_SIDE: u32 = 16384;
/// A texture of more texels than this is refused: the bake keeps about
/// [`TEXTURE_BYTES_PER_TEXEL`] bytes per texel (the centre pass, linear colour, coverage, the
/// margin's nearest chart texel, the 8-bit result), so this is about 2.5 GiB of working memory
/// (8192 x 4096, or 5792 x 5792).
pub const MAX_TEXTURE_TEXELS: u64 = 8192 * 4096;
/// Working memory of the texture bake per texel, bytes (see [`MAX_TEXTURE_TEXELS`]).
pub const TEXTURE_BYTES_PER_TEXEL: u64 = 80;
/// Projections one texture bakes at most (which of them light a texel is kept as 64 bits).
pub const MAX_TEXTURE_PROJECTIONS: usize = 64;
/// Samples per texel side at most (16: 256 samples per texel).
pub const MAX_TEXTURE_SAMPLES: u32 = 16;
/// Margin at most, texels.
pub const MAX_TEXTURE_MARGIN: u32 = 4096;

impl Ctx<'_> {
    /// A `[[texture]]`: `surfaces` and `defs` the checked surfaces, `projections` the checked
    /// projections.
    pub(super) fn texture(
        &self,
        t: &Spanned<RawTexture>,
        i: usize,
        surfaces: &Names,
        defs: &[SurfaceDef],
        projections: &[ProjectionDef],
    ) -> R<TextureDef> {
        let line = self.line(t);
        let t = t.get_ref();
        let k = |key: &str| format!("texture[{i}].{key}");
        let surface = self.reference(
            self.require(&t.surface, line, &k("surface"), "the name of a [[surface]]")?,
            &k("surface"),
            surfaces,
        )?;
        let projections =
            self.texture_projections(t, line, &k("projections"), surface, defs, projections)?;
        let size = self.texture_size(&t.size, &k("size"))?;
        self.choice(&t.uv, &k("uv"), &["auto"])?;
        let base = match self.choice(&t.base, &k("base"), &["keep", "white", "black"])? {
            "white" => TextureBase::White,
            "black" => TextureBase::Black,
            _ => TextureBase::Keep,
        };
        let blend = match self.choice(&t.blend, &k("blend"), &["light", "over"])? {
            "over" => TextureBlend::Over,
            _ => TextureBlend::Light,
        };
        let ambient = match &t.ambient {
            Some(n) => {
                let v = self.constant(n, &k("ambient"))?;
                if !(v >= 0.0) {
                    return Err(self.err(
                        self.line(n),
                        &k("ambient"),
                        format!("is {v}; expected a number >= 0"),
                    ));
                }
                v
            }
            None => 0.2,
        };
        let margin = self.whole(&t.margin, &k("margin"), 8, 0, MAX_TEXTURE_MARGIN)?;
        let samples = self.whole(&t.samples, &k("samples"), 4, 1, MAX_TEXTURE_SAMPLES)?;
        let file = match &t.file {
            Some(f) => {
                let p = PathBuf::from(f.get_ref());
                if !p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
                    return Err(self.err(
                        self.line(f),
                        &k("file"),
                        format!(
                            "\"{}\" does not end in .png; the texture is written as PNG",
                            f.get_ref()
                        ),
                    ));
                }
                Some(if p.is_absolute() {
                    p
                } else {
                    self.base.join(p)
                })
            }
            None => None,
        };
        let asset = match &defs[surface].kind {
            SurfaceKind::Mesh { file, .. } => Some(Arc::new(self.texture_asset(
                file,
                line,
                &k("uv"),
                &defs[surface].name,
            )?)),
            other => {
                self.analytic_uv(
                    other,
                    &defs[surface].name,
                    t.surface.as_ref().map_or(line, |s| self.line(s)),
                    &k("surface"),
                )?;
                None
            }
        };
        Ok(TextureDef {
            surface,
            projections,
            size,
            base,
            blend,
            ambient,
            margin,
            samples,
            file,
            asset,
            line,
        })
    }

    /// `projections`: `"all"` (default), every projection onto `surface`; or a list of
    /// projection indices, each onto `surface`, none twice. At least one.
    fn texture_projections(
        &self,
        t: &RawTexture,
        line: usize,
        key: &str,
        surface: usize,
        defs: &[SurfaceDef],
        projections: &[ProjectionDef],
    ) -> R<Vec<usize>> {
        let name = &defs[surface].name;
        let onto: Vec<usize> = (0..projections.len())
            .filter(|&p| projections[p].surface == surface)
            .collect();
        let listed = |v: &[usize]| -> String {
            if v.is_empty() {
                "none is".into()
            } else {
                let l: Vec<String> = v.iter().map(|i| i.to_string()).collect();
                format!("those onto it are {}", l.join(", "))
            }
        };
        let (chosen, at) = match &t.projections {
            None => (onto.clone(), line),
            Some(v) => {
                let at = self.line(v);
                match v.get_ref() {
                    toml::Value::String(s) if s == "all" => (onto.clone(), at),
                    toml::Value::Array(items) => {
                        let mut chosen = Vec::new();
                        for item in items {
                            let index = item
                                .as_integer()
                                .filter(|&x| x >= 0 && (x as usize) < projections.len());
                            let Some(index) = index.map(|x| x as usize) else {
                                return Err(self.err(at, key, format!("{item} is not a projection index; there are {} [[projection]] tables (0-based)", projections.len())));
                            };
                            if projections[index].surface != surface {
                                return Err(self.err(at, key, format!("projection {index} is onto surface \"{}\", not \"{name}\"; {} (0-based)", defs[projections[index].surface].name, listed(&onto))));
                            }
                            if chosen.contains(&index) {
                                return Err(self.err(
                                    at,
                                    key,
                                    format!("projection {index} is listed twice"),
                                ));
                            }
                            chosen.push(index);
                        }
                        (chosen, at)
                    }
                    other => {
                        return Err(self.err(
                            at,
                            key,
                            format!(
                                "is {other}; expected \"all\" or a list of [[projection]] indices"
                            ),
                        ));
                    }
                }
            }
        };
        if chosen.len() > MAX_TEXTURE_PROJECTIONS {
            return Err(self.err(at, key, format!("bakes {} projections; at most {MAX_TEXTURE_PROJECTIONS} are allowed in one texture", chosen.len())));
        }
        if chosen.is_empty() {
            return Err(self.err(at, key, format!("bakes no projection: no [[projection]] is onto surface \"{name}\"; a texture needs at least one")));
        }
        Ok(chosen)
    }

    /// `size`: `[width, height]`, whole numbers from 1 to [`MAX_TEXTURE_SIDE`], at most
    /// [`MAX_TEXTURE_TEXELS`] in all; default `[2048, 2048]`.
    fn texture_size(&self, l: &Option<NumList>, key: &str) -> R<[u32; 2]> {
        let Some(l) = l else { return Ok([2048, 2048]) };
        let items = self.list(l, key, 2, "[width, height] in texels")?;
        let mut out = [0u32; 2];
        for (i, n) in items.iter().enumerate() {
            let v = self.constant(n, key)?;
            if !(v >= 1.0 && v <= MAX_TEXTURE_SIDE as f64 && v.fract() == 0.0) {
                return Err(self.err(self.line(l), key, format!("{v} is not allowed; expected whole numbers of texels from 1 to {MAX_TEXTURE_SIDE}")));
            }
            out[i] = v as u32;
        }
        let texels = u64::from(out[0]) * u64::from(out[1]);
        if texels > MAX_TEXTURE_TEXELS {
            let gib = (texels * TEXTURE_BYTES_PER_TEXEL) as f64 / f64::from(1u32 << 30);
            return Err(self.err(self.line(l), key, format!("{} x {} is {texels} texels, about {gib:.1} GiB of working memory; at most {MAX_TEXTURE_TEXELS} texels (8192 x 4096) are allowed", out[0], out[1])));
        }
        Ok(out)
    }

    /// A whole-number key from `min` to `max`, `default` when absent.
    fn whole(&self, n: &Option<Num>, key: &str, default: u32, min: u32, max: u32) -> R<u32> {
        let Some(n) = n else { return Ok(default) };
        let v = self.constant(n, key)?;
        if !(v >= f64::from(min) && v <= f64::from(max) && v.fract() == 0.0) {
            return Err(self.err(
                self.line(n),
                key,
                format!("is {v}; expected a whole number from {min} to {max}"),
            ));
        }
        Ok(v as u32)
    }

    /// Whether an analytic surface kind has a (u, v) parameterization to bake into.
    fn analytic_uv(&self, kind: &SurfaceKind, name: &str, line: usize, key: &str) -> R<()> {
        match kind {
            SurfaceKind::Graph { .. }
            | SurfaceKind::Quartic { .. }
            | SurfaceKind::Parametric { .. }
            | SurfaceKind::Plane { .. }
            | SurfaceKind::Sphere { .. }
            | SurfaceKind::Torus { .. } => Ok(()),
            other => Err(self.err(line, key, format!("surface \"{name}\" is a {}, whose six faces have no single (u, v) parameterization and no atlas layout yet to bake into (uv = \"auto\" takes a graph, quartic, parametric surface, plane, sphere, torus, or a mesh with its own UVs: a box with UVs can be given as a mesh)", other.name()))),
        }
    }

    /// A mesh surface's own asset, every part with UVs, base colour textures decoded.
    fn texture_asset(&self, file: &Path, line: usize, uv_key: &str, name: &str) -> R<TextureAsset> {
        let asset = crate::surface::mesh_io::load_asset(file)
            .map_err(|e| self.err(line, uv_key, e.to_string()))?;
        self.texture_asset_of(asset, line, uv_key, name)
    }

    /// [`Self::texture_asset`] for a loaded asset.
    fn texture_asset_of(
        &self,
        asset: MeshAsset,
        line: usize,
        uv_key: &str,
        name: &str,
    ) -> R<TextureAsset> {
        if let Some((i, _)) = asset
            .parts
            .iter()
            .enumerate()
            .find(|(_, p)| p.uvs.is_none())
        {
            let part = &asset.parts[i];
            let which = part
                .mesh_name
                .as_ref()
                .or(part.node_name.as_ref())
                .map_or(format!("part {i}"), |n| format!("part {i} (\"{n}\")"));
            return Err(self.err(line, uv_key, format!("mesh {} of surface \"{name}\" has no UVs in {which}; uv = \"auto\" needs every triangle's own texture coordinates (OBJ `vt`, glTF TEXCOORD_0)", asset.path.display())));
        }
        let base_images = asset
            .parts
            .iter()
            .map(|p| {
                p.base_color_texture
                    .as_ref()
                    .map(|src| self.base_image(src, &asset.path, line, uv_key))
                    .transpose()
            })
            .collect::<R<Vec<_>>>()?;
        Ok(TextureAsset { asset, base_images })
    }

    /// A part's base colour texture, decoded to 8-bit RGBA.
    fn base_image(&self, src: &ImageSource, mesh: &Path, line: usize, key: &str) -> R<RgbaImage> {
        match src {
            ImageSource::File(path) => load_image(path).map(|i| i.rgba).map_err(|e| {
                self.err(
                    line,
                    key,
                    format!("the base colour texture of mesh {}: {e}", mesh.display()),
                )
            }),
            ImageSource::Embedded { bytes, .. } => {
                let mut reader = ::image::ImageReader::new(std::io::Cursor::new(&bytes[..]))
                    .with_guessed_format()
                    .map_err(|e| {
                        self.err(
                            line,
                            key,
                            format!(
                                "the embedded base colour texture of mesh {}: {e}",
                                mesh.display()
                            ),
                        )
                    })?;
                let mut limits = ::image::Limits::no_limits();
                limits.max_image_width = Some(MAX_TEXTURE_SIDE);
                limits.max_image_height = Some(MAX_TEXTURE_SIDE);
                reader.limits(limits);
                reader.decode().map(|i| i.into_rgba8()).map_err(|e| {
                    self.err(
                        line,
                        key,
                        format!(
                            "cannot decode the embedded base colour texture of mesh {}: {e}",
                            mesh.display()
                        ),
                    )
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::asset::AssetPart;

    #[test]
    fn a_mesh_without_uvs_is_bad_input_naming_the_mesh_and_uv() {
        let cx = Ctx {
            text: "",
            path: Path::new("scene.toml"),
            base: Path::new("."),
        };
        let part = |uvs: Option<Vec<glam::DVec2>>| AssetPart {
            mesh_name: Some("screen".into()),
            positions: vec![glam::DVec3::ZERO; 3],
            uvs,
            triangles: vec![[0, 1, 2]],
            ..AssetPart::default()
        };
        let asset = |parts| MeshAsset {
            path: "meshes/plain.obj".into(),
            parts,
            ..MeshAsset::default()
        };
        let with = part(Some(vec![glam::DVec2::ZERO; 3]));
        let e = cx
            .texture_asset_of(
                asset(vec![with.clone(), part(None)]),
                7,
                "texture[0].uv",
                "wall",
            )
            .unwrap_err();
        assert!(matches!(e, SceneError::Invalid { line: 7, .. }));
        let e = e.to_string();
        assert!(
            e.starts_with("scene.toml:7: `texture[0].uv`")
                && e.contains("meshes/plain.obj")
                && e.contains("part 1 (\"screen\")")
                && e.contains("\"wall\""),
            "{e}"
        );
        let ok = cx
            .texture_asset_of(asset(vec![with]), 7, "texture[0].uv", "wall")
            .unwrap();
        assert_eq!(ok.base_images.len(), 1);
    }
}
