//! The CPG network: the paper's modified phase oscillators (eq. 15–19) and, behind the same
//! interface, the "traditional" Kuramoto-style network of the paper's ref. \[31].
//!
//! Each leg `i` has an oscillator with phase `θ_i`, amplitude `a_i` and offset `c_i`:
//!
//! - eq. (15) `ä_i = μa² (A_i − a_i) − ζ μa ȧ_i` (ζ = 1.5 as printed; [`CpgParams::damping`]).
//!   The damping ratio is ζ/2 = 0.75, so `a` overshoots `A` by about 3 %: the paper's
//!   "monotonically" is not exact. Implemented as printed.
//! - eq. (19) `c̈_i = μc² (C_i − c_i) − ζ μc ċ_i`. Printed as `ċ = … − 1.5 μc ċ`, a typo for the
//!   second-order form of (15) (docs/paper.md, "Eq. (19): second order").
//! - eq. (17) `D_i = α Σ_{j=1..i} (1/ν_i) sin(wrap(θ_j − θ_i − Δφ_ij)/2)`, wrap to `[−π, π]`:
//!   only the preceding oscillators couple; oscillator 1 leads with `D_1 = 0`.
//! - eq. (18) `θ̇_i = 2ν_i (π + arctan D_i)`, so `θ̇_i ∈ (πν_i, 3πν_i)`: the output never
//!   reverses. `ν_i` is a frequency in Hz (the paper's "rad·s⁻¹" is a unit slip: docs/paper.md,
//!   "Units and frames").
//! - eq. (16) `r_i = a_i sin θ_i + c_i`.
//! - Traditional (\[31], docs/paper.md, "The traditional network"): `θ̇_i = 2πν_i + Σ_{j≠i} λ (a_j/a_ref) sin(θ_j − θ_i − Δφ_ij)`,
//!   all-to-all. \[31]'s amplitude is dimensionless; here `a_j` may be a step size in metres,
//!   so it is divided by [`CpgParams::coupling_amplitude_ref`] (default 1, which is \[31]).
//!
//! On a gait change `Δφ` switches at once and each leg's `ψ` ramps linearly from its current
//! value to the new gait's over one period `1/ν_i` (Section 3, after Table 2). The ramp's
//! progress advances by `ν_i dt` per step, so it lasts one period of the frequency in force:
//! a frequency set together with (or after) the gait, or during the ramp, shortens or
//! lengthens it (docs/paper.md, "The ψ ramp").
//!
//! # Integration and its accuracy
//! A fixed-step explicit Runge–Kutta method ([`Integrator`], classic RK4 by default) with the
//! targets held over the step; a step `dt` is cut into `ceil(dt / max_substep_s)` equal
//! substeps (default `max_substep_s` = 5 ms, so a 1 ms or 5 ms tick takes one substep and a
//! 50 ms tick takes ten). Measured by `cpg::tests::result_does_not_depend_on_the_step` over
//! all 12 ordered gait pairs at 1 and 3 Hz, against a 0.1 ms reference:
//! - in steady state (`D_i = 0`) the phase advances exactly `2πν dt` for any step;
//! - ticks of 5, 10, 20 and 50 ms run the same 5 ms substeps and give the same bits;
//! - during a transition, phases stay within 0.03 rad of the reference (1 ms ticks: within
//!   0.005 rad). The residual comes from the jump of eq. (17) at ±π, which a fixed step
//!   cannot locate; RK4's order holds between jumps;
//! - once the new gait has settled, every tick size agrees with the reference within 1e-6 rad.
//!
//! Phases are kept in `[0, 2π)` after every substep, so accuracy does not decay over long runs.
//!
//! The pair terms of eq. (17) are evaluated without per-pair trigonometry: `sin x` and
//! `cos x` of `x = θ_j − θ_i − Δφ_ij` come from the angle-addition formulas applied to the
//! six `sin θ_i, cos θ_i` and the cached `sin Δφ, cos Δφ`, and `sin(x/2)` from the exact
//! half-angle identities. Pair errors within [`WRAP_TIE`] of ±π count as +π, so a follower
//! facing an exactly opposite target always speeds up (see `half_angle_sin` in the
//! private `dynamics` module).

mod dynamics;
mod integrate;
mod network;
mod params;
mod state;
#[cfg(test)]
mod tests;

pub use dynamics::WRAP_TIE;
pub use network::CpgNetwork;
pub(crate) use params::substeps;
pub use params::{
    CpgParams, Integrator, Variant, DT_RANGE_S, FREQUENCY_RANGE_HZ, MAX_SUBSTEPS, TARGET_LIMIT,
};
