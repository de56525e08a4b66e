//! Unit tests of the solver's pieces: exact scaling, the cube root, the FMA and Dekker builds
//! agreeing bit for bit, and the roots container. The acceptance tests are
//! `tests/quartic_stress.rs`.

use super::cubic::cbrt_pos;
use super::driver::{first_root_in_fma, first_root_in_impl, has_fma, quartic_fma, quartic_impl};
use super::exact::{exp2i, ldexp};
use super::*;

#[test]
fn ldexp_matches_powers() {
    assert_eq!(ldexp(1.0, 10), 1024.0);
    assert_eq!(ldexp(1.0, -1074), f64::from_bits(1));
    assert_eq!(ldexp(3.0, -2000), 0.0);
    assert_eq!(ldexp(f64::MIN_POSITIVE, 2000), ldexp(1.0, 978));
    assert_eq!(ldexp(1.0, 2000), f64::INFINITY);
    assert_eq!(ldexp(ldexp(1.5, 1000), -2044), ldexp(1.5, -1044));
    assert_eq!(ldexp(f64::from_bits(1), 2000), ldexp(1.0, 926));
    assert_eq!(exp2i(f64::from_bits(1)), -1074);
    assert_eq!(exp2i(0.75), -1);
    assert_eq!(exp2i(-8.0), 3);
}

#[test]
fn cbrt_pos_is_accurate() {
    let mut x = 1.0e-300_f64;
    let mut worst = 0.0f64;
    while x < 1.0e300 {
        for f in [1.0, 1.1, 1.37, 1.9, 2.5, 3.99, 5.3, 7.77] {
            let v = x * f;
            let y = cbrt_pos(v);
            let e = ((y - v.cbrt()) / v.cbrt()).abs();
            worst = worst.max(e);
        }
        x *= 13.0;
    }
    assert!(
        worst <= 2.0 * EPS,
        "worst relative difference to f64::cbrt {worst:e}"
    );
    assert_eq!(cbrt_pos(0.0), 0.0);
    assert!(
        (cbrt_pos(27.0) - 3.0).abs() <= 4.0 * EPS,
        "{}",
        cbrt_pos(27.0) - 3.0
    );
}

/// The FMA and the Dekker builds give bit-identical roots.
#[test]
fn fma_and_dekker_paths_agree() {
    if !has_fma() {
        return;
    }
    let mut s = 0x1234_5678_9abc_def0u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for i in 0..200_000 {
        let c: [f64; 5] = core::array::from_fn(|_| {
            let v = next();
            if i % 2 == 0 {
                v
            } else {
                v.signum() * 10f64.powf(8.0 * v)
            }
        });
        let r_dekker = quartic_impl::<false>(c[0], c[1], c[2], c[3], c[4]);
        // SAFETY: FMA checked above.
        let r_fma = unsafe { quartic_fma(c[0], c[1], c[2], c[3], c[4]) };
        let bits = |r: &Roots| r.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&r_dekker), bits(&r_fma), "{c:?}");
        let (lo, hi) = (next() * 2.0, f64::INFINITY);
        let f_dekker = first_root_in_impl::<false>(c, lo, hi);
        // SAFETY: FMA checked above.
        let f_fma = unsafe { first_root_in_fma(c, lo, hi) };
        assert_eq!(f_dekker.map(f64::to_bits), f_fma.map(f64::to_bits), "{c:?}");
    }
}

#[test]
fn roots_container() {
    let r = solve_quartic(1.0, -10.0, 35.0, -50.0, 24.0);
    assert_eq!(r.len(), 4);
    assert_eq!(r.as_slice(), &[1.0, 2.0, 3.0, 4.0]);
    let v: Vec<f64> = r.into_iter().collect();
    assert_eq!(v, vec![1.0, 2.0, 3.0, 4.0]);
    assert!(solve_quartic(1.0, 0.0, 1.0, 0.0, 1.0).is_empty());
}
