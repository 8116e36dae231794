//! Small angle helpers shared by the modules.

use core::f64::consts::{FRAC_PI_2, PI, TAU};

/// Wraps an angle to `[-π, π)` \[rad].
///
/// Inputs within one turn of the interval take a subtraction (exact by Sterbenz's lemma,
/// so bit-identical to the `rem_euclid` path); others take `rem_euclid`.
#[inline]
pub fn wrap_pi(x: f64) -> f64 {
    let y = if (-PI..PI).contains(&x) {
        return x;
    } else if (PI..3.0 * PI).contains(&x) {
        x - TAU
    } else if (-3.0 * PI..-PI).contains(&x) {
        x + TAU
    } else {
        (x + PI).rem_euclid(TAU) - PI
    };
    // Rounding can land on π itself; keep the half-open interval.
    if y >= PI {
        y - TAU
    } else {
        y
    }
}

/// Wraps an angle to `[0, 2π)` \[rad], with the same fast path as [`wrap_pi`].
#[inline]
pub fn wrap_2pi(x: f64) -> f64 {
    let y = if (0.0..TAU).contains(&x) {
        return x;
    } else if (TAU..2.0 * TAU).contains(&x) {
        x - TAU
    } else if (-TAU..0.0).contains(&x) {
        x + TAU
    } else {
        x.rem_euclid(TAU)
    };
    if y >= TAU {
        0.0
    } else {
        y
    }
}

/// `arcsin(sin θ)` without trigonometry: the triangle wave that rises with slope 1 from
/// `-π/2` at `θ = -π/2` to `π/2` at `θ = π/2` and falls back with slope −1 \[rad].
///
/// Equal to `asin(sin θ)` up to rounding; used for eq. (22), where the paper writes
/// `arcsin((r − c)/a)` and `(r − c)/a = sin θ` by eq. (16).
#[inline]
pub fn asin_sin(theta: f64) -> f64 {
    let t = wrap_2pi(theta + FRAC_PI_2); // 0 at θ = −π/2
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
    fn wrap_2pi_matches_rem_euclid() {
        for k in -5000..5000 {
            let x = k as f64 * 0.00377 + 1e-3;
            let w = wrap_2pi(x);
            assert!((0.0..TAU).contains(&w));
            assert_eq!(w, x.rem_euclid(TAU), "{x}");
        }
        assert_eq!(wrap_2pi(-1e-300), 0.0);
        assert!((0.0..TAU).contains(&wrap_2pi(1e300)));
    }

    #[test]
    fn asin_sin_matches_libm() {
        for k in -3000..3000 {
            let x = k as f64 * 0.00731;
            let want = libm::asin(libm::sin(x));
            assert!(
                (asin_sin(x) - want).abs() < 1e-7,
                "{x}: {} vs {want}",
                asin_sin(x)
            );
        }
    }
}
