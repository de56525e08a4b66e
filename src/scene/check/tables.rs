//! The check function of every table but `[[surface]]` ([`super::surface`]): `[output]`,
//! `[eye]`, `[[slide]]`, `[[projector]]`, `[[projection]]`, `[[illusion]]` and `[[reflection]]`.
//! Each takes one row and the names of the tables it may refer to, and returns its definition.

use super::*;

impl Ctx<'_> {
    pub(super) fn output(&self, o: Option<&Spanned<RawOutput>>) -> R<Output> {
        let empty = RawOutput::default();
        let raw = o.map_or(&empty, |o| o.get_ref());
        let file = match &raw.file {
            Some(f) => {
                let p = PathBuf::from(f.get_ref());
                match p.extension().and_then(|e| e.to_str()) {
                    Some("glb" | "gltf") => {}
                    _ => {
                        return Err(self.err(
                            self.line(f),
                            "output.file",
                            format!("\"{}\" does not end in .glb or .gltf", f.get_ref()),
                        ));
                    }
                }
                if p.is_absolute() {
                    p
                } else {
                    self.base.join(p)
                }
            }
            None => Scene::default_output(self.path),
        };
        let frames = match &raw.frames {
            Some(n) => {
                let v = self.constant(n, "output.frames")?;
                if !(v >= 1.0 && v <= MAX_FRAMES as f64 && v.fract() == 0.0) {
                    return Err(self.err(
                        self.line(n),
                        "output.frames",
                        format!("is {v}; expected a whole number from 1 to {MAX_FRAMES}"),
                    ));
                }
                v as u32
            }
            None => 1,
        };
        let frames_line = raw.frames.as_ref().map_or(0, |n| self.line(n));
        let fps = match &raw.fps {
            Some(n) => self.fps(n)?,
            None => 24.0,
        };
        let tolerance = match &raw.tolerance {
            Some(n) => self.positive_constant(n, "output.tolerance")?,
            None => 0.5,
        };
        let tolerance_line = raw.tolerance.as_ref().map_or(0, |n| self.line(n));
        let surfaces = raw.surfaces.as_ref().is_none_or(|s| *s.get_ref());
        let lights = raw.lights.as_ref().is_none_or(|s| *s.get_ref());
        let compress = self.choice(&raw.compress, "output.compress", &Compress::NAMES)?;
        let compress = Compress::from_name(compress).unwrap_or_default();
        Ok(Output {
            file,
            frames,
            frames_line,
            fps,
            tolerance,
            tolerance_line,
            surfaces,
            lights,
            compress,
        })
    }

    /// `output.fps`: from [`MIN_FPS`] to [`MAX_FPS`], so that every frame's time is a float32
    /// key of its own (scene-format.md: keys at the float32 nearest `i / fps`).
    fn fps(&self, n: &Num) -> R<f64> {
        let v = self.positive_constant(n, "output.fps")?;
        if !(MIN_FPS..=MAX_FPS).contains(&v) {
            return Err(self.err(
                self.line(n),
                "output.fps",
                format!(
                    "is {v}; expected a number of frames per second from {MIN_FPS} to {MAX_FPS} \
                     (beyond, the frames' times are not distinct float32 keys)"
                ),
            ));
        }
        Ok(v)
    }

    pub(super) fn eye(&self, e: Option<&Spanned<RawEye>>) -> R<EyeDef> {
        let empty = RawEye::default();
        let raw = e.map_or(&empty, |e| e.get_ref());
        let position = raw
            .position
            .as_ref()
            .map(|l| self.vector(l, "eye.position"))
            .transpose()?;
        let target = raw
            .target
            .as_ref()
            .map(|l| self.vector(l, "eye.target"))
            .transpose()?;
        let up = self.vector_or(&raw.up, "eye.up", DVec3::Z)?;
        let fov = self.scalar_or(&raw.fov, "eye.fov", 40.0)?;
        let aspect = self.scalar_or(&raw.aspect, "eye.aspect", 1.5)?;
        Ok(EyeDef {
            position,
            target,
            up,
            fov,
            aspect,
        })
    }

    pub(super) fn slide(&self, s: &Spanned<RawSlide>, i: usize) -> R<SlideDef> {
        let line = self.line(s);
        let s = s.get_ref();
        let name = self.name(&s.name, "slide", i, line)?;
        let image = match &s.image {
            Some(p) => {
                let path = self.base.join(p.get_ref());
                load_image(&path).map_err(|e| {
                    self.err(self.line(p), &format!("slide[{i}].image"), e.to_string())
                })?
            }
            None => test_card(1024, 768),
        };
        let size_key = format!("slide[{i}].size");
        let size = self.scalars::<2>(
            self.require(&s.size, line, &size_key, "the frame size [width, height]")?,
            &size_key,
            "[width, height]",
        )?;
        let center_key = format!("slide[{i}].center");
        let center = self.vector(
            self.require(&s.center, line, &center_key, "the frame centre [x, y, z]")?,
            &center_key,
        )?;
        let normal = s
            .normal
            .as_ref()
            .map(|l| self.vector(l, &format!("slide[{i}].normal")))
            .transpose()?;
        let up = self.vector_or(&s.up, &format!("slide[{i}].up"), DVec3::Z)?;
        let rotation = self.scalar_or(&s.rotation, &format!("slide[{i}].rotation"), 0.0)?;
        Ok(SlideDef {
            name,
            image,
            size,
            center,
            normal,
            up,
            rotation,
            line,
        })
    }

    pub(super) fn projector(
        &self,
        p: &Spanned<RawProjector>,
        i: usize,
        slides: &Names,
    ) -> R<ProjectorDef> {
        let line = self.line(p);
        let p = p.get_ref();
        let name = self.name(&p.name, "projector", i, line)?;
        let light = self.vector(
            self.require(
                &p.light,
                line,
                &format!("projector[{i}].light"),
                "the lamp position [x, y, z]",
            )?,
            &format!("projector[{i}].light"),
        )?;
        let slide_ref = self.require(
            &p.slide,
            line,
            &format!("projector[{i}].slide"),
            "the name of a [[slide]]",
        )?;
        let slide = self.reference(slide_ref, &format!("projector[{i}].slide"), slides)?;
        let intensity = self.projector_intensity(&p.intensity, i)?;
        Ok(ProjectorDef {
            name,
            light,
            slide,
            intensity,
        })
    }

    /// `[[projector]] intensity`: a constant >= 0 (candela), by default
    /// [`DEFAULT_PROJECTOR_INTENSITY`].
    fn projector_intensity(&self, n: &Option<Num>, i: usize) -> R<f64> {
        let Some(n) = n else {
            return Ok(DEFAULT_PROJECTOR_INTENSITY);
        };
        let key = format!("projector[{i}].intensity");
        let v = self.constant(n, &key)?;
        if !(v >= 0.0 && v <= f64::from(f32::MAX)) {
            return Err(self.err(
                self.line(n),
                &key,
                format!("is {v}; expected candela, a number >= 0"),
            ));
        }
        Ok(v)
    }

    pub(super) fn projection(
        &self,
        p: &Spanned<RawProjection>,
        i: usize,
        projectors: &Names,
        surfaces: &Names,
        defs: &[SurfaceDef],
    ) -> R<ProjectionDef> {
        let line = self.line(p);
        let p = p.get_ref();
        let k = |key: &str| format!("projection[{i}].{key}");
        let projector = self.reference(
            self.require(
                &p.projector,
                line,
                &k("projector"),
                "the name of a [[projector]]",
            )?,
            &k("projector"),
            projectors,
        )?;
        let surface = self.reference(
            self.require(&p.surface, line, &k("surface"), "the name of a [[surface]]")?,
            &k("surface"),
            surfaces,
        )?;
        let kind = &defs[surface].kind;
        let method = match self.choice(&p.method, &k("method"), &["auto", "slide", "surface"])? {
            "slide" => ProjectionMethod::Slide,
            "surface" => ProjectionMethod::Surface,
            _ if matches!(kind, SurfaceKind::Mesh { .. }) => ProjectionMethod::Surface,
            _ => ProjectionMethod::Slide,
        };
        let choice = self.choice(
            &p.intersect,
            &k("intersect"),
            &["auto", "exact", "robust", "newton", "march"],
        )?;
        let at = p.intersect.as_ref().map_or(line, |s| self.line(s));
        let intersect = match choice {
            "exact" if !kind.has_exact() => {
                return Err(self.err(at, &k("intersect"), format!("\"exact\" needs a surface of degree <= 4 (quartic, sphere, torus, plane, box) or a mesh; \"{}\" is a {}; use \"robust\"", defs[surface].name, kind.name())));
            }
            "newton" | "march" if !kind.has_implicit() => {
                return Err(self.err(at, &k("intersect"), format!("\"{choice}\" needs a surface with an implicit equation; \"{}\" is a {}; use \"robust\"", defs[surface].name, kind.name())));
            }
            "exact" => IntersectMethod::Exact,
            "robust" => IntersectMethod::Robust,
            "newton" => IntersectMethod::Newton,
            "march" => IntersectMethod::March,
            _ if kind.has_exact() => IntersectMethod::Exact,
            _ => IntersectMethod::Robust,
        };
        let resolution = self.resolution(&p.resolution, &k("resolution"))?;
        let shadows = p.shadows.as_ref().is_none_or(|s| *s.get_ref());
        let brightness = self.scalar_or(&p.brightness, &k("brightness"), 0.6)?;
        Ok(ProjectionDef {
            projector,
            surface,
            method,
            intersect,
            resolution,
            shadows,
            brightness,
            line,
        })
    }

    /// An `[[illusion]]`; `projections` is the number of `[[projection]]` tables it may name.
    pub(super) fn illusion(
        &self,
        il: &Spanned<RawIllusion>,
        i: usize,
        projections: usize,
    ) -> R<IllusionDef> {
        let line = self.line(il);
        let il = il.get_ref();
        let key = format!("illusion[{i}].projection");
        let p = self.require(&il.projection, line, &key, "the index of a [[projection]]")?;
        let index = *p.get_ref();
        if index < 0 || index as usize >= projections {
            return Err(self.err(self.line(p), &key, format!("{index} is not a projection index; there are {projections} [[projection]] tables (0-based)")));
        }
        let solver = match self.choice(
            &il.solver,
            &format!("illusion[{i}].solver"),
            &["auto", "lambda-twist", "quartic"],
        )? {
            "quartic" => P3pSolver::Quartic,
            _ => P3pSolver::LambdaTwist,
        };
        Ok(IllusionDef {
            projection: index as usize,
            solver,
            line,
        })
    }

    pub(super) fn reflection(
        &self,
        r: &Spanned<RawReflection>,
        i: usize,
        surfaces: &Names,
        slide_names: &Names,
        slides: &[SlideDef],
    ) -> R<ReflectionDef> {
        let line = self.line(r);
        let r = r.get_ref();
        let mkey = format!("reflection[{i}].mirror");
        let mirror = self.reference(
            self.require(&r.mirror, line, &mkey, "the name of a [[surface]]")?,
            &mkey,
            surfaces,
        )?;
        let skey = format!("reflection[{i}].slide");
        let slide = self.reference(
            self.require(&r.slide, line, &skey, "the name of a [[slide]]")?,
            &skey,
            slide_names,
        )?;
        if slides[slide].normal.is_none() {
            return Err(self.err(
                slides[slide].line,
                &format!("slide[{slide}].normal"),
                "missing; a picture seen in a mirror needs the side it faces, [x, y, z]",
            ));
        }
        let resolution = self.resolution(&r.resolution, &format!("reflection[{i}].resolution"))?;
        let reflectance =
            self.scalar_or(&r.reflectance, &format!("reflection[{i}].reflectance"), 1.0)?;
        Ok(ReflectionDef {
            mirror,
            slide,
            resolution,
            reflectance,
            line,
        })
    }
}
