//! `[[surface]]`: the keys every surface has (`name`, `kind`, `resolution`, `transform`), and
//! the table of kinds, [`SURFACE_KINDS`], which says for each kind the keys it takes and the
//! function that checks them. A key present that the kind does not take is refused, naming the
//! keys it does take.
//!
//! A new kind is one entry in [`SURFACE_KINDS`] and one check function here, with its variant in
//! [`SurfaceKind`] and any new key in [`RawSurface`] (and its [`RawSurface::kind_keys`] entry).

use super::*;

/// One surface kind: its name (`kind = "..."`), the kind-specific keys it takes in the order
/// messages list them, and the function that checks them into a [`SurfaceKind`].
struct KindSpec {
    name: &'static str,
    takes: &'static [&'static str],
    check: fn(&SurfaceRow<'_>) -> R<SurfaceKind>,
}

/// Every surface kind, in the order messages list them.
const SURFACE_KINDS: &[KindSpec] = &[
    KindSpec {
        name: "graph",
        takes: &["z", "x", "y"],
        check: graph,
    },
    KindSpec {
        name: "parametric",
        takes: &["x", "y", "z", "u", "v"],
        check: parametric,
    },
    KindSpec {
        name: "sphere",
        takes: &["center", "radius"],
        check: sphere,
    },
    KindSpec {
        name: "torus",
        takes: &["center", "axis", "major", "minor"],
        check: torus,
    },
    KindSpec {
        name: "plane",
        takes: &["center", "normal", "size"],
        check: plane,
    },
    KindSpec {
        name: "box",
        takes: &["center", "size"],
        check: box_kind,
    },
    KindSpec {
        name: "quartic",
        takes: &["cx", "cy", "d", "x", "y"],
        check: quartic,
    },
    KindSpec {
        name: "mesh",
        takes: &["file"],
        check: mesh,
    },
];

/// The kinds as messages list them: `graph | parametric | ... | mesh`.
fn kind_list() -> String {
    let names: Vec<&str> = SURFACE_KINDS.iter().map(|k| k.name).collect();
    names.join(" | ")
}

impl Ctx<'_> {
    pub(super) fn surface(&self, s: &Spanned<RawSurface>, i: usize) -> R<SurfaceDef> {
        let line = self.line(s);
        let raw = s.get_ref();
        let name = self.name(&raw.name, "surface", i, line)?;
        let row = SurfaceRow {
            cx: self,
            raw,
            index: i,
            line,
        };
        let spec = row.kind()?;
        row.refuse_keys_not_taken(spec)?;
        let kind = (spec.check)(&row)?;
        let resolution = self.resolution(&raw.resolution, &row.key("resolution"))?;
        let transform = raw
            .transform
            .as_ref()
            .map(|t| row.transform(t.get_ref()))
            .transpose()?;
        Ok(SurfaceDef {
            name,
            kind,
            resolution,
            transform,
            line,
        })
    }
}

/// One `[[surface]]` row being checked: the keys as written, the row's index and the line of
/// its table header. Its methods read one key each, named `surface[i].key` in messages.
struct SurfaceRow<'a> {
    cx: &'a Ctx<'a>,
    raw: &'a RawSurface,
    index: usize,
    line: usize,
}

impl SurfaceRow<'_> {
    /// The key's name in messages: `surface[i].key`.
    fn key(&self, key: &str) -> String {
        format!("surface[{}].{key}", self.index)
    }

    fn require<'v, T>(&self, value: &'v Option<T>, key: &str, what: &str) -> R<&'v T> {
        self.cx.require(value, self.line, &self.key(key), what)
    }

    /// The entry of [`SURFACE_KINDS`] that `kind` names.
    fn kind(&self) -> R<&'static KindSpec> {
        let kind = self.require(&self.raw.kind, "kind", &kind_list())?;
        SURFACE_KINDS
            .iter()
            .find(|k| k.name == kind.get_ref())
            .ok_or_else(|| {
                self.cx.err(
                    self.cx.line(kind),
                    &self.key("kind"),
                    format!(
                        "\"{}\" is not a surface kind; expected {}",
                        kind.get_ref(),
                        kind_list()
                    ),
                )
            })
    }

    /// Refuses the first kind-specific key present that `spec` does not take.
    fn refuse_keys_not_taken(&self, spec: &KindSpec) -> R<()> {
        for (key, span) in self.raw.kind_keys() {
            if let Some(span) = span {
                if !spec.takes.contains(&key) {
                    return Err(self.cx.err(
                        self.cx.line_col(span.start).0,
                        &self.key(key),
                        format!(
                            "is not a key of kind \"{}\" (it takes {})",
                            spec.name,
                            spec.takes.join(", ")
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// A required expression key in `vars` (a string or a plain number).
    fn expr(
        &self,
        value: &Option<Spanned<toml::Value>>,
        key: &str,
        what: &str,
        vars: &[&str],
    ) -> R<Expr> {
        self.cx
            .expr_value(self.require(value, key, what)?, &self.key(key), vars)
    }

    /// A required constant domain `[min, max]` held as a TOML value (graph and quartic).
    fn domain(&self, value: &Option<Spanned<toml::Value>>, key: &str) -> R<[f64; 2]> {
        self.cx
            .range_value(self.require(value, key, "[min, max]")?, &self.key(key))
    }

    /// A required constant range `[min, max]` (parametric).
    fn range(&self, value: &Option<NumList>, key: &str) -> R<[f64; 2]> {
        self.cx
            .range(self.require(value, key, "[min, max]")?, &self.key(key))
    }

    /// A required `[x, y, z]`.
    fn vector(&self, value: &Option<NumList>, key: &str) -> R<Vector> {
        self.cx
            .vector(self.require(value, key, "[x, y, z]")?, &self.key(key))
    }

    /// A required number; `what` says what it is, for a missing key.
    fn scalar(&self, value: &Option<Num>, key: &str, what: &str) -> R<Scalar> {
        self.cx
            .scalar(self.require(value, key, what)?, &self.key(key))
    }

    /// A required list of `N` numbers, written `what` (such as `[width, height]`).
    fn scalars<const N: usize>(
        &self,
        value: &Option<NumList>,
        key: &str,
        what: &str,
    ) -> R<[Scalar; N]> {
        self.cx
            .scalars::<N>(self.require(value, key, what)?, &self.key(key), what)
    }

    /// `transform`: translate, then rotate, then scale, each with its neutral default.
    fn transform(&self, t: &RawTransform) -> R<TransformDef> {
        let scale = self
            .cx
            .scalar_or(&t.scale, &self.key("transform.scale"), 1.0)?;
        Ok(TransformDef {
            translate: self.cx.vector_or(
                &t.translate,
                &self.key("transform.translate"),
                DVec3::ZERO,
            )?,
            rotate: self
                .cx
                .vector_or(&t.rotate, &self.key("transform.rotate"), DVec3::ZERO)?,
            scale,
        })
    }
}

// ---- one check function per kind (the keys in the order they are checked) ------------------

/// `z = f(x, y, t)` over the domain `x` x `y`.
fn graph(s: &SurfaceRow<'_>) -> R<SurfaceKind> {
    let r = s.raw;
    let z = s.expr(
        &r.z,
        "z",
        "the height, an expression in x, y, t",
        &["x", "y", "t"],
    )?;
    let x = s.domain(&r.x, "x")?;
    let y = s.domain(&r.y, "y")?;
    Ok(SurfaceKind::Graph { z, x, y })
}

/// `(x, y, z)(u, v, t)` over `u` x `v`.
fn parametric(s: &SurfaceRow<'_>) -> R<SurfaceKind> {
    let r = s.raw;
    let uvt = &["u", "v", "t"];
    let what = "an expression in u, v, t";
    let x = s.expr(&r.x, "x", what, uvt)?;
    let y = s.expr(&r.y, "y", what, uvt)?;
    let z = s.expr(&r.z, "z", what, uvt)?;
    let u = s.range(&r.u, "u")?;
    let v = s.range(&r.v, "v")?;
    Ok(SurfaceKind::Parametric {
        xyz: [x, y, z],
        u,
        v,
    })
}

fn sphere(s: &SurfaceRow<'_>) -> R<SurfaceKind> {
    let r = s.raw;
    Ok(SurfaceKind::Sphere {
        center: s.vector(&r.center, "center")?,
        radius: s.scalar(&r.radius, "radius", "a positive number")?,
    })
}

fn torus(s: &SurfaceRow<'_>) -> R<SurfaceKind> {
    let r = s.raw;
    Ok(SurfaceKind::Torus {
        center: s.vector(&r.center, "center")?,
        axis: s.cx.vector_or(&r.axis, &s.key("axis"), DVec3::Z)?,
        major: s.scalar(&r.major, "major", "the radius of the tube's centre circle")?,
        minor: s.scalar(&r.minor, "minor", "the tube radius")?,
    })
}

fn plane(s: &SurfaceRow<'_>) -> R<SurfaceKind> {
    let r = s.raw;
    Ok(SurfaceKind::Plane {
        center: s.vector(&r.center, "center")?,
        normal: s.vector(&r.normal, "normal")?,
        size: s.scalars::<2>(&r.size, "size", "[width, height]")?,
    })
}

fn box_kind(s: &SurfaceRow<'_>) -> R<SurfaceKind> {
    let r = s.raw;
    Ok(SurfaceKind::Box {
        center: s.vector(&r.center, "center")?,
        size: s.scalars::<3>(&r.size, "size", "[width, depth, height]")?,
    })
}

/// The thesis's polynomial graph `z = sum_i cx[i] x^(4-i) + cy[i] y^(4-i) + d` over `x` x `y`.
fn quartic(s: &SurfaceRow<'_>) -> R<SurfaceKind> {
    let r = s.raw;
    Ok(SurfaceKind::Quartic {
        cx: s.scalars::<4>(&r.cx, "cx", "[c4, c3, c2, c1]")?,
        cy: s.scalars::<4>(&r.cy, "cy", "[c4, c3, c2, c1]")?,
        d: s.cx.scalar_or(&r.d, &s.key("d"), 0.0)?,
        x: s.domain(&r.x, "x")?,
        y: s.domain(&r.y, "y")?,
    })
}

/// A mesh file, loaded now so that a bad file is refused before any bake.
fn mesh(s: &SurfaceRow<'_>) -> R<SurfaceKind> {
    let f = s.require(&s.raw.file, "file", "a mesh file (.obj, .gltf or .glb)")?;
    let path = s.cx.base.join(f.get_ref());
    let mesh =
        load_mesh(&path).map_err(|e| s.cx.err(s.cx.line(f), &s.key("file"), e.to_string()))?;
    Ok(SurfaceKind::Mesh {
        file: path,
        mesh: Arc::new(mesh),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kind-specific key a kind takes is one [`RawSurface::kind_keys`] checks.
    #[test]
    fn every_key_a_kind_takes_is_a_kind_key() {
        let raw: RawSurface = toml::from_str("").unwrap();
        let keys: Vec<&str> = raw.kind_keys().iter().map(|(k, _)| *k).collect();
        for spec in SURFACE_KINDS {
            for key in spec.takes {
                assert!(
                    keys.contains(key),
                    "kind {}: {key} is not a kind key",
                    spec.name
                );
            }
        }
    }

    /// `kind_keys` lists every field of [`RawSurface`] but the four every kind has, so no key
    /// escapes the "is not a key of kind" check: the field list is read from serde's message
    /// for an unknown key.
    #[test]
    fn kind_keys_are_all_fields_but_the_common_ones() {
        let err = toml::from_str::<RawSurface>("not_a_key = 1")
            .unwrap_err()
            .message()
            .to_string();
        let (_, list) = err.split_once("expected one of ").expect(&err);
        let fields: Vec<&str> = list
            .split(", ")
            .map(|f| f.trim().trim_matches('`'))
            .collect();
        let raw: RawSurface = toml::from_str("").unwrap();
        let mut expected = vec!["name", "kind", "resolution", "transform"];
        expected.extend(raw.kind_keys().iter().map(|(k, _)| *k));
        assert_eq!(fields, expected, "from {err:?}");
    }

    /// A minimal scene with one surface of each kind: each is checked into the variant of its
    /// name, with the keys its table entry lists.
    #[test]
    fn every_kind_in_the_table_checks_into_its_variant() {
        let rows = [
            ("graph", "z = \"x * y\"\nx = [-1, 1]\ny = [-1, 1]"),
            (
                "parametric",
                "x = \"u\"\ny = \"v\"\nz = \"0\"\nu = [0, 1]\nv = [0, 1]",
            ),
            ("sphere", "center = [0, 0, 0]\nradius = 1"),
            ("torus", "center = [0, 0, 0]\nmajor = 2\nminor = 0.5"),
            (
                "plane",
                "center = [0, 0, 0]\nnormal = [0, 0, 1]\nsize = [2, 1]",
            ),
            ("box", "center = [0, 0, 0]\nsize = [1, 2, 3]"),
            (
                "quartic",
                "cx = [0, 0, 1, 0]\ncy = [0, 0, 1, 0]\nx = [-1, 1]\ny = [-1, 1]",
            ),
            ("mesh", "file = \"meshes/icosphere.obj\""),
        ];
        assert_eq!(rows.len(), SURFACE_KINDS.len());
        let mut text = String::from(
            "[[slide]]\nname = \"s\"\nsize = [1, 1]\ncenter = [0, 0, 5]\n\
             [[projector]]\nname = \"p\"\nlight = [0, 0, 10]\nslide = \"s\"\n",
        );
        for (kind, keys) in rows {
            text += &format!("[[surface]]\nname = \"{kind}\"\nkind = \"{kind}\"\n{keys}\n");
        }
        text += "[[projection]]\nprojector = \"p\"\nsurface = \"sphere\"\n";
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
        let scene = parse_scene(&text, &dir.join("kinds.toml"), dir).unwrap();
        for (def, spec) in scene.surfaces.iter().zip(SURFACE_KINDS) {
            assert_eq!(def.kind.name(), spec.name);
        }
    }
}
