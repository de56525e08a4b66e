//! The scene file as written: serde structs mirroring the TOML tables one to one, with spans so
//! that every later check can name the line. Unknown keys are rejected here by
//! `deny_unknown_fields`, with the key and its line (the contract: a typo is never ignored).
//!
//! Nothing is checked here beyond TOML types; [`super::check`] turns these into a [`super::Scene`].

use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

/// A number as a scene file may write it: an integer, a float, or a string expression.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum RawNumber {
    Int(i64),
    Float(f64),
    Expr(String),
}

pub type Num = Spanned<RawNumber>;
pub type NumList = Spanned<Vec<Num>>;

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    pub output: Option<Spanned<RawOutput>>,
    pub eye: Option<Spanned<RawEye>>,
    #[serde(default)]
    pub slide: Vec<Spanned<RawSlide>>,
    #[serde(default)]
    pub projector: Vec<Spanned<RawProjector>>,
    #[serde(default)]
    pub surface: Vec<Spanned<RawSurface>>,
    #[serde(default)]
    pub projection: Vec<Spanned<RawProjection>>,
    #[serde(default)]
    pub illusion: Vec<Spanned<RawIllusion>>,
    #[serde(default)]
    pub reflection: Vec<Spanned<RawReflection>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    pub file: Option<Spanned<String>>,
    pub frames: Option<Num>,
    pub fps: Option<Num>,
    pub tolerance: Option<Num>,
    pub surfaces: Option<Spanned<bool>>,
    pub lights: Option<Spanned<bool>>,
    pub compress: Option<Spanned<String>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEye {
    pub position: Option<NumList>,
    pub target: Option<NumList>,
    pub up: Option<NumList>,
    pub fov: Option<Num>,
    pub aspect: Option<Num>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSlide {
    pub name: Option<Spanned<String>>,
    pub image: Option<Spanned<String>>,
    pub size: Option<NumList>,
    pub center: Option<NumList>,
    pub normal: Option<NumList>,
    pub up: Option<NumList>,
    pub rotation: Option<Num>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawProjector {
    pub name: Option<Spanned<String>>,
    pub light: Option<NumList>,
    pub slide: Option<Spanned<String>>,
    pub intensity: Option<Num>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTransform {
    pub translate: Option<NumList>,
    pub rotate: Option<NumList>,
    pub scale: Option<Num>,
}

/// Every key any surface kind takes; [`super::check`] rejects the ones the kind does not.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSurface {
    pub name: Option<Spanned<String>>,
    pub kind: Option<Spanned<String>>,
    pub resolution: Option<NumList>,
    pub transform: Option<Spanned<RawTransform>>,
    // graph, parametric
    pub x: Option<Spanned<toml::Value>>,
    pub y: Option<Spanned<toml::Value>>,
    pub z: Option<Spanned<toml::Value>>,
    pub u: Option<NumList>,
    pub v: Option<NumList>,
    // sphere, torus, plane, box
    pub center: Option<NumList>,
    pub radius: Option<Num>,
    pub axis: Option<NumList>,
    pub major: Option<Num>,
    pub minor: Option<Num>,
    pub normal: Option<NumList>,
    pub size: Option<NumList>,
    // quartic
    pub cx: Option<NumList>,
    pub cy: Option<NumList>,
    pub d: Option<Num>,
    // mesh
    pub file: Option<Spanned<String>>,
}

impl RawSurface {
    /// The kind-specific keys (every field but `name`, `kind`, `resolution` and `transform`),
    /// each with its span where the row has it: what [`super::check`] compares with the keys
    /// the kind takes. A new field above is a new entry here.
    pub fn kind_keys(&self) -> [(&'static str, Option<Range<usize>>); 16] {
        fn span<T>(v: &Option<Spanned<T>>) -> Option<Range<usize>> {
            v.as_ref().map(Spanned::span)
        }
        [
            ("x", span(&self.x)),
            ("y", span(&self.y)),
            ("z", span(&self.z)),
            ("u", span(&self.u)),
            ("v", span(&self.v)),
            ("center", span(&self.center)),
            ("radius", span(&self.radius)),
            ("axis", span(&self.axis)),
            ("major", span(&self.major)),
            ("minor", span(&self.minor)),
            ("normal", span(&self.normal)),
            ("size", span(&self.size)),
            ("cx", span(&self.cx)),
            ("cy", span(&self.cy)),
            ("d", span(&self.d)),
            ("file", span(&self.file)),
        ]
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawProjection {
    pub projector: Option<Spanned<String>>,
    pub surface: Option<Spanned<String>>,
    pub method: Option<Spanned<String>>,
    pub intersect: Option<Spanned<String>>,
    pub resolution: Option<NumList>,
    pub shadows: Option<Spanned<bool>>,
    pub brightness: Option<Num>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawIllusion {
    pub projection: Option<Spanned<i64>>,
    pub solver: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawReflection {
    pub mirror: Option<Spanned<String>>,
    pub slide: Option<Spanned<String>>,
    pub resolution: Option<NumList>,
    pub reflectance: Option<Num>,
}
