//! Values read from one key each: numbers (constants or expressions in `t`), vectors, lists,
//! `[min, max]` ranges, grid resolutions, names, references to named rows and choices among
//! words. Each refuses a bad value with the file's line, the key and what was expected.

use std::collections::HashMap;

use super::*;

/// The largest magnitude a constant vector component (a coordinate, a direction) may have,
/// metres: beyond it squared distances and cross products come near `f64`'s range, and no
/// baked item could be written in `f32` within any tolerance anyway.
pub const MAX_COORDINATE: f64 = 1e15;

/// What is wrong with expression `src`: a bounded quote around the place of the error
/// ([`quote::quoted`]), the position and the parser's message.
fn expr_message(src: &str, e: &crate::math::expr::ExprError) -> String {
    format!(
        "expression {}: at position {}: {}",
        quote::quoted(src, e.position),
        e.position,
        quote::clip(&e.message, quote::QUOTE_CHARS)
    )
}

impl Ctx<'_> {
    fn expr(&self, n: &Num, key: &str, vars: &[&str]) -> R<Expr> {
        let line = self.line(n);
        match n.get_ref() {
            RawNumber::Int(i) => Ok(Expr::constant(*i as f64)),
            RawNumber::Float(f) if f.is_finite() => Ok(Expr::constant(*f)),
            RawNumber::Float(f) => Err(self.err(line, key, format!("{f} is not a finite number"))),
            RawNumber::Expr(src) => {
                Expr::parse(src, vars).map_err(|e| self.err(line, key, expr_message(src, &e)))
            }
        }
    }

    pub(super) fn scalar(&self, n: &Num, key: &str) -> R<Scalar> {
        Ok(Scalar {
            expr: self.expr(n, key, TIME)?,
            key: key.to_string(),
            line: self.line(n),
        })
    }

    pub(super) fn scalar_or(&self, n: &Option<Num>, key: &str, default: f64) -> R<Scalar> {
        match n {
            Some(n) => self.scalar(n, key),
            None => Ok(Scalar::constant(default, key)),
        }
    }

    /// A number that must not vary with time.
    pub(super) fn constant(&self, n: &Num, key: &str) -> R<f64> {
        let e = self.expr(n, key, TIME)?;
        if e.depends_on(0) {
            return Err(self.err(
                self.line(n),
                key,
                "must be a constant (it cannot depend on t)",
            ));
        }
        let v = e.eval(&[0.0]);
        if !v.is_finite() {
            return Err(self.err(
                self.line(n),
                key,
                format!("evaluates to {v}; expected a finite number"),
            ));
        }
        Ok(v)
    }

    pub(super) fn positive_constant(&self, n: &Num, key: &str) -> R<f64> {
        let v = self.constant(n, key)?;
        if !(v > 0.0) {
            return Err(self.err(
                self.line(n),
                key,
                format!("is {v}; expected a positive number"),
            ));
        }
        Ok(v)
    }

    pub(super) fn list<'v>(
        &self,
        l: &'v NumList,
        key: &str,
        len: usize,
        what: &str,
    ) -> R<&'v [Num]> {
        let items = l.get_ref();
        if items.len() != len {
            return Err(self.err(
                self.line(l),
                key,
                format!("has {} entries; expected {what}", items.len()),
            ));
        }
        Ok(items)
    }

    pub(super) fn vector(&self, l: &NumList, key: &str) -> R<Vector> {
        let items = self.list(l, key, 3, "[x, y, z]")?;
        let xyz = [0, 1, 2].map(|i| self.scalar(&items[i], &format!("{key}[{i}]")));
        let [x, y, z] = xyz;
        let (x, y, z) = (x?, y?, z?);
        for c in [&x, &y, &z] {
            if c.expr.depends_on(0) {
                continue;
            }
            let v = c.expr.eval(&[0.0]);
            if !(v.abs() <= MAX_COORDINATE) {
                return Err(self.err(
                    c.line,
                    &c.key,
                    format!(
                        "is {v:e}; expected a coordinate within +-{MAX_COORDINATE:e} m \
                         (squares and products of larger ones overflow, and float32 cannot \
                         place anything there)"
                    ),
                ));
            }
        }
        Ok(Vector {
            xyz: [x, y, z],
            key: key.to_string(),
            line: self.line(l),
        })
    }

    pub(super) fn vector_or(&self, l: &Option<NumList>, key: &str, default: DVec3) -> R<Vector> {
        match l {
            Some(l) => self.vector(l, key),
            None => Ok(Vector::constant(default, key)),
        }
    }

    pub(super) fn scalars<const N: usize>(
        &self,
        l: &NumList,
        key: &str,
        what: &str,
    ) -> R<[Scalar; N]> {
        let items = self.list(l, key, N, what)?;
        let mut out = Vec::with_capacity(N);
        for (i, n) in items.iter().enumerate() {
            out.push(self.scalar(n, &format!("{key}[{i}]"))?);
        }
        Ok(out.try_into().expect("length checked"))
    }

    /// `[min, max]`, constant, `min < max`.
    pub(super) fn range(&self, l: &NumList, key: &str) -> R<[f64; 2]> {
        let items = self.list(l, key, 2, "[min, max]")?;
        let (a, b) = (
            self.constant(&items[0], key)?,
            self.constant(&items[1], key)?,
        );
        if !(a < b) {
            return Err(self.err(
                self.line(l),
                key,
                format!("[{a}, {b}] is empty; expected [min, max] with min < max"),
            ));
        }
        Ok([a, b])
    }

    pub(super) fn resolution(&self, l: &Option<NumList>, key: &str) -> R<[u32; 2]> {
        let Some(l) = l else { return Ok([64, 64]) };
        let items = self.list(l, key, 2, "[nu, nv]")?;
        let mut out = [0u32; 2];
        for (i, n) in items.iter().enumerate() {
            let v = self.constant(n, key)?;
            if !(v >= 1.0 && v <= MAX_RESOLUTION as f64 && v.fract() == 0.0) {
                return Err(self.err(
                    self.line(l),
                    key,
                    format!(
                        "{v} is not allowed; expected whole numbers from 1 to {MAX_RESOLUTION}"
                    ),
                ));
            }
            out[i] = v as u32;
        }
        Ok(out)
    }

    pub(super) fn name(
        &self,
        n: &Option<Spanned<String>>,
        table: &str,
        index: usize,
        table_line: usize,
    ) -> R<String> {
        let key = format!("{table}[{index}].name");
        let n = self.require(n, table_line, &key, "a name")?;
        if n.get_ref().trim().is_empty() {
            return Err(self.err(self.line(n), &key, "is empty; expected a name"));
        }
        Ok(n.get_ref().clone())
    }

    pub(super) fn unique(&self, names: &Names) -> R<()> {
        let Names { table, rows } = names;
        let mut seen: HashMap<&str, usize> = HashMap::with_capacity(rows.len());
        for (i, (n, line)) in rows.iter().enumerate() {
            if let Some(first) = seen.insert(n, i) {
                return Err(self.err(*line, &format!("{table}[{i}].name"), format!("\"{n}\" is already the name of {table}[{first}]; names are unique within a table")));
            }
        }
        Ok(())
    }

    /// The index of the row of `names` that `r` names.
    pub(super) fn reference(&self, r: &Spanned<String>, key: &str, names: &Names) -> R<usize> {
        let Names { table, rows } = names;
        rows.iter()
            .position(|(n, _)| n == r.get_ref())
            .ok_or_else(|| {
                let list: Vec<String> = rows.iter().map(|(n, _)| format!("\"{n}\"")).collect();
                let there = if list.is_empty() {
                    format!("there is no [[{table}]]")
                } else {
                    format!("the {table} names are {}", list.join(", "))
                };
                self.err(
                    self.line(r),
                    key,
                    format!("no {table} is named \"{}\"; {there}", r.get_ref()),
                )
            })
    }

    pub(super) fn choice<'v>(
        &self,
        s: &'v Option<Spanned<String>>,
        key: &str,
        allowed: &[&'v str],
    ) -> R<&'v str> {
        let Some(s) = s else { return Ok(allowed[0]) };
        allowed
            .iter()
            .find(|a| **a == s.get_ref())
            .copied()
            .ok_or_else(|| {
                self.err(
                    self.line(s),
                    key,
                    format!("\"{}\" is not one of {}", s.get_ref(), allowed.join(" | ")),
                )
            })
    }

    /// An expression key that holds a string (or a plain number).
    pub(super) fn expr_value(&self, v: &Spanned<toml::Value>, key: &str, vars: &[&str]) -> R<Expr> {
        let line = self.line(v);
        match v.get_ref() {
            toml::Value::String(src) => {
                Expr::parse(src, vars).map_err(|e| self.err(line, key, expr_message(src, &e)))
            }
            toml::Value::Integer(i) => Ok(Expr::constant(*i as f64)),
            toml::Value::Float(f) if f.is_finite() => Ok(Expr::constant(*f)),
            other => Err(self.err(
                line,
                key,
                format!(
                    "is {}; expected an expression in {}",
                    other.type_str(),
                    vars.join(", ")
                ),
            )),
        }
    }

    /// A `[min, max]` key held as a TOML value (graph and quartic domains).
    pub(super) fn range_value(&self, v: &Spanned<toml::Value>, key: &str) -> R<[f64; 2]> {
        let line = self.line(v);
        let items = match v.get_ref() {
            toml::Value::Array(a) if a.len() == 2 => a,
            other => {
                return Err(self.err(
                    line,
                    key,
                    format!("is {}; expected [min, max]", other.type_str()),
                ));
            }
        };
        let mut out = [0.0; 2];
        for (i, item) in items.iter().enumerate() {
            out[i] = match item {
                toml::Value::Integer(n) => *n as f64,
                toml::Value::Float(f) if f.is_finite() => *f,
                toml::Value::String(src) => {
                    let e = Expr::parse(src, TIME)
                        .map_err(|e| self.err(line, key, expr_message(src, &e)))?;
                    if e.depends_on(0) {
                        return Err(self.err(
                            line,
                            key,
                            "must be constant (a domain cannot depend on t)",
                        ));
                    }
                    e.eval(&[0.0])
                }
                other => {
                    return Err(self.err(
                        line,
                        key,
                        format!("holds {}; expected numbers [min, max]", other.type_str()),
                    ));
                }
            };
        }
        if !(out[0] < out[1]) || !out[0].is_finite() || !out[1].is_finite() {
            return Err(self.err(
                line,
                key,
                format!(
                    "[{}, {}] is empty; expected [min, max] with min < max",
                    out[0], out[1]
                ),
            ));
        }
        Ok(out)
    }
}
