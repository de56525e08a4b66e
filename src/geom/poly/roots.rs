//! [`Roots`], the fixed-capacity list every solver returns: up to four finite roots, sorted,
//! stored inline.

use super::MAX_ROOTS;

/// Up to four real roots, sorted ascending, stored inline (no heap allocation).
///
/// Every value is finite. Multiplicity is kept (see the module docs). Equality and `Debug`
/// consider the roots only.
#[derive(Clone, Copy)]
pub struct Roots {
    /// `vals[..len]` are the roots; the rest is `+∞` padding (lets `sort` be branch-free).
    vals: [f64; MAX_ROOTS],
    len: usize,
}

impl Default for Roots {
    fn default() -> Self {
        Roots::new()
    }
}

impl PartialEq for Roots {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl core::fmt::Debug for Roots {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_tuple("Roots").field(&self.as_slice()).finish()
    }
}

impl Roots {
    /// No roots.
    pub const fn new() -> Self {
        Roots {
            vals: [f64::INFINITY; MAX_ROOTS],
            len: 0,
        }
    }

    /// The roots, ascending.
    pub fn as_slice(&self) -> &[f64] {
        &self.vals[..self.len]
    }

    /// Number of roots.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` when there is no root.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Iterator over the roots, ascending.
    pub fn iter(&self) -> core::slice::Iter<'_, f64> {
        self.as_slice().iter()
    }

    /// Appends `x` if it is finite and there is room (internal; order is restored by `sort`).
    #[inline]
    pub(super) fn push(&mut self, x: f64) {
        if x.is_finite() && self.len < MAX_ROOTS {
            self.vals[self.len] = x;
            self.len += 1;
        }
    }

    /// Sorts ascending: a 5-comparator sorting network on the 4 slots (`+∞` padding stays
    /// at the end), branch-free.
    #[inline]
    pub(super) fn sort(&mut self) {
        #[inline(always)]
        fn cswap(v: &mut [f64; MAX_ROOTS], i: usize, j: usize) {
            let (a, b) = (v[i], v[j]);
            v[i] = if b < a { b } else { a };
            v[j] = if b < a { a } else { b };
        }
        let v = &mut self.vals;
        cswap(v, 0, 1);
        cswap(v, 2, 3);
        cswap(v, 0, 2);
        cswap(v, 1, 3);
        cswap(v, 1, 2);
    }

    /// Keeps only the roots satisfying `keep`.
    #[inline]
    pub(super) fn retain(&mut self, keep: impl Fn(f64) -> bool) {
        let mut n = 0;
        for i in 0..self.len {
            let v = self.vals[i];
            if keep(v) {
                self.vals[n] = v;
                n += 1;
            }
        }
        for i in n..self.len {
            self.vals[i] = f64::INFINITY;
        }
        self.len = n;
    }
}

impl<'a> IntoIterator for &'a Roots {
    type Item = &'a f64;
    type IntoIter = core::slice::Iter<'a, f64>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

impl IntoIterator for Roots {
    type Item = f64;
    type IntoIter = core::iter::Take<core::array::IntoIter<f64, MAX_ROOTS>>;
    fn into_iter(self) -> Self::IntoIter {
        self.vals.into_iter().take(self.len)
    }
}

impl AsRef<[f64]> for Roots {
    fn as_ref(&self) -> &[f64] {
        self.as_slice()
    }
}
