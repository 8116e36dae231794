//! Small angle helpers shared by the modules.

use core::f64::consts::{FRAC_PI_2, PI, TAU};

/// Wraps an angle to `[-π, π)` [rad].
#[inline]
pub fn wrap_pi(x: f64) -> f64 {
    let y = (x + PI).rem_euclid(TAU) - PI;
    // rem_euclid can return TAU for tiny negative inputs; keep the half-open interval.
    if y >= PI {
        y - TAU
    } else {
        y
    }
}

/// `arcsin(sin θ)` without trigonometry: the triangle wave that rises with slope 1 from
/// `-π/2` at `θ = -π/2` to `π/2` at `θ = π/2` and falls back with slope −1 [rad].
///
/// Equal to `asin(sin θ)` up to rounding; used for eq. (22), where the paper writes
/// `arcsin((r − c)/a)` and `(r − c)/a = sin θ` by eq. (16).
#[inline]
pub fn asin_sin(theta: f64) -> f64 {
    let t = (theta + FRAC_PI_2).rem_euclid(TAU); // 0 at θ = −π/2
    if t <= PI {
        t - FRAC_PI_2
    } else {
        3.0 * FRAC_PI_2 - t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_stays_in_half_open_interval() {
        for k in -2000..2000 {
            let x = k as f64 * 0.0137;
            let w = wrap_pi(x);
            assert!((-PI..PI).contains(&w), "{x} -> {w}");
            assert!((libm::sin(w) - libm::sin(x)).abs() < 1e-12);
            assert!((libm::cos(w) - libm::cos(x)).abs() < 1e-12);
        }
        assert_eq!(wrap_pi(PI), -PI);
    }

    #[test]
    fn asin_sin_matches_libm() {
        for k in -3000..3000 {
            let x = k as f64 * 0.00731;
            let want = libm::asin(libm::sin(x));
            assert!((asin_sin(x) - want).abs() < 1e-7, "{x}: {} vs {want}", asin_sin(x));
        }
    }
}
