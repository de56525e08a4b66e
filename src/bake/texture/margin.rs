//! The margin: texels outside every chart take the colour of the nearest chart texel (Euclidean
//! distance between texel centres), out to `margin` texels and no further, so that bilinear
//! sampling and mip-mapping in a viewer never pull in the background at a chart's border.
//!
//! The nearest chart texel of every texel comes from an exact Euclidean distance transform
//! (Felzenszwalb and Huttenlocher's two passes: the nearest chart texel in each column, then the
//! lower envelope of the parabolas along each row), which keeps the site each distance belongs
//! to. Cost: linear in the texels.

use rayon::prelude::*;

/// For each texel (row-major, `width x height`), the index of the nearest texel with
/// `chart[i]`, when it lies within `margin` texels; chart texels map to themselves.
pub fn nearest_within(
    chart: &[bool],
    width: usize,
    height: usize,
    margin: u32,
) -> Vec<Option<u32>> {
    let far = u32::MAX;
    let limit = i64::from(margin);
    // pass 1: in each column, the row of the nearest chart texel (`far`: none within margin)
    let mut column_site = vec![far; width * height];
    for x in 0..width {
        let mut last: Option<usize> = None;
        for y in 0..height {
            if chart[y * width + x] {
                last = Some(y);
            }
            if let Some(l) = last.filter(|&l| (y - l) as i64 <= limit) {
                column_site[y * width + x] = l as u32;
            }
        }
        let mut next: Option<usize> = None;
        for y in (0..height).rev() {
            if chart[y * width + x] {
                next = Some(y);
            }
            if let Some(n) = next.filter(|&n| (n - y) as i64 <= limit) {
                let here = &mut column_site[y * width + x];
                if *here == far || (n - y) < y - *here as usize {
                    *here = n as u32;
                }
            }
        }
    }
    // pass 2: along each row, the lower envelope of (x - q)^2 + g(q)^2
    let mut out = vec![None; width * height];
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        let g2 = |q: usize| -> Option<f64> {
            let s = column_site[y * width + q];
            (s != far).then(|| {
                let d = s as f64 - y as f64;
                d * d
            })
        };
        let sites: Vec<(usize, f64)> = (0..width).filter_map(|q| g2(q).map(|f| (q, f))).collect();
        if sites.is_empty() {
            return;
        }
        // the envelope: parabolas kept and where each starts
        let mut v: Vec<(usize, f64)> = Vec::with_capacity(sites.len());
        let mut z: Vec<f64> = Vec::with_capacity(sites.len() + 1);
        for &(q, fq) in &sites {
            loop {
                let Some(&(p, fp)) = v.last() else {
                    v.push((q, fq));
                    z.push(f64::NEG_INFINITY);
                    break;
                };
                let (qf, pf) = (q as f64, p as f64);
                let s = ((fq + qf * qf) - (fp + pf * pf)) / (2.0 * qf - 2.0 * pf);
                if s <= *z.last().expect("one start per parabola") {
                    v.pop();
                    z.pop();
                } else {
                    v.push((q, fq));
                    z.push(s);
                    break;
                }
            }
        }
        let mut k = 0;
        let m2 = f64::from(margin) * f64::from(margin);
        for (x, slot) in row.iter_mut().enumerate() {
            while k + 1 < v.len() && z[k + 1] < x as f64 {
                k += 1;
            }
            let (q, fq) = v[k];
            let dx = x as f64 - q as f64;
            if dx * dx + fq <= m2 {
                let sy = column_site[y * width + q] as usize;
                *slot = Some((sy * width + q) as u32);
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::SplitMix64;

    /// Against brute force on random charts: the same distance (sites may differ on ties), and
    /// exactly the texels within `margin` covered.
    #[test]
    fn matches_brute_force_nearest_within_the_margin() {
        let mut rng = SplitMix64::new(11);
        for round in 0..30 {
            let (w, h) = (
                5 + (rng.next_u64() % 30) as usize,
                5 + (rng.next_u64() % 30) as usize,
            );
            let density = [0.002, 0.02, 0.2][round % 3];
            let chart: Vec<bool> = (0..w * h).map(|_| rng.unit() < density).collect();
            let margin = (rng.next_u64() % 9) as u32;
            let got = nearest_within(&chart, w, h, margin);
            for y in 0..h {
                for x in 0..w {
                    let best = (0..w * h)
                        .filter(|&i| chart[i])
                        .map(|i| {
                            let (dx, dy) = ((i % w) as i64 - x as i64, (i / w) as i64 - y as i64);
                            dx * dx + dy * dy
                        })
                        .min();
                    let within = best.filter(|&d| d <= i64::from(margin * margin));
                    let here = got[y * w + x];
                    assert_eq!(
                        here.is_some(),
                        within.is_some(),
                        "({x}, {y}) in {w}x{h}, margin {margin}"
                    );
                    if let (Some(i), Some(d)) = (here, within) {
                        let i = i as usize;
                        assert!(chart[i]);
                        let (dx, dy) = ((i % w) as i64 - x as i64, (i / w) as i64 - y as i64);
                        assert_eq!(dx * dx + dy * dy, d, "({x}, {y})");
                    }
                }
            }
        }
    }
}
