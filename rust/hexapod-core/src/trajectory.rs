//! The workspace foot-trajectory generator, eq. (20)–(25): the output of each leg's
//! oscillator becomes a foot position (and velocity) in the body frame.
//!
//! For leg `i` with phase `θ`, amplitude `a` (the step size), offset `c` and the gait's
//! `ψ`, with `s = (r − c)/a = sin θ` (eq. 16) and `T = arcsin s`:
//! - swing while `r > c + a sin ψ` (`T > ψ`), stance otherwise;
//! - eq. (20) `A = (s − sin ψ)/(1 − sin ψ)`, eq. (21) `z = A² h` in swing, 0 in stance, with
//!   the step height `h = (a + c)/(2a) · H` (`H` = [`TrajectoryParams::max_step_height_m`]);
//! - eq. (22) `₁B = (T − ψ)/(π/2 − ψ)`, `₂B = (ψ − T)/(π/2 + ψ)`;
//! - eq. (23) `u = sign(Δr) (a/2)(−1 + ₁B³)` in swing (−a/2 → +a/2) and
//!   `u = sign(Δr) (a/2)(−1 + ₂Bⁿ)` in stance (+a/2 → −a/2), where `n = 3` as printed
//!   ([`StanceProfile::Cubic`]) or `n = 1` ([`StanceProfile::Linear`]);
//! - eq. (24) heading `δ̈ = μ² (δ_target − δ) − ζ μ δ̇` per leg;
//! - eq. (25) foot = neutral point + (cos δ, sin δ, 0) u + (0, 0, z), in this project's frame
//!   (the paper writes `(sin δ, cos δ)` for its frame; see the crate doc).
//!
//! Departures from the printed text, each for a stated reason:
//! - `sign(Δr)`, printed as the sign of `r(t) − r(t − Δt)`, is taken as `sign(cos θ)`, the sign
//!   of the phase-driven part of `ṙ`. The two agree whenever `a` and `c` are constant; when
//!   they change (a new step size or height), the printed form can flip `u` from one end of
//!   the stride to the other within a tick. Since `₁B = ₂B = 1` where `cos θ = 0`, `u` is
//!   continuous either way.
//! - `arcsin((r − c)/a)` is evaluated as `arcsin(sin θ)` (exact by eq. 16, and defined at
//!   `a = 0`).
//! - Stance: the text says stance velocity is linear in time "to avoid the feet sliding", but
//!   eq. (23) cubes `₂B`. `₂B` is linear in `θ`, so with `n = 1` the stance speed is constant,
//!   `a θ̇/(π + 2ψ)`, the same for every stance leg of a gait; with the printed cube it is zero
//!   at touchdown and lift-off and peaks at mid-stance, so legs in stance at different phases
//!   move at different speeds and must slip (`trajectory::tests::stance_speed_spread`
//!   measures it). Default: `Linear`, the text's stated intent.
//! - `h` is clamped to `[0, H]` (a transient of `a` and `c` can push the ratio outside).
//! - Small amplitudes: eq. (21)'s ratio `(a + c)/(2a)` does not depend on the size of `a`
//!   and `c`, so when a stop commands step size and height 0 and both decay together, the
//!   feet keep lifting by the old height until `a` reaches 0 (0/0) — and then would drop at
//!   once. Below `height_blend_amplitude_m` the ratio is blended linearly (in `a`) towards
//!   the commanded `h/H`: a stop lowers the lift smoothly to 0 with the amplitude, and a leg
//!   commanded to step in place (step size 0, height > 0) still lifts by the commanded
//!   height. Above the blend amplitude eq. (21) holds unchanged.
//! - eq. (24)'s target is unwrapped to within π of the current heading, so a command from
//!   179° to −179° turns the foot's line by 2°, not 358°.

use crate::angle::{asin_sin, wrap_pi};
use crate::error::{in_range, Error, Result};
use core::f64::consts::FRAC_PI_2;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Shape of the stance half of eq. (23).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StanceProfile {
    /// As printed: `(−1 + ₂B³)`. Speed zero at touchdown and lift-off.
    Cubic,
    /// `(−1 + ₂B)`: constant stance speed, as the text intends. The default.
    Linear,
}

impl StanceProfile {
    /// Parses `cubic` or `linear`.
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "cubic" => Ok(StanceProfile::Cubic),
            "linear" => Ok(StanceProfile::Linear),
            _ => Err(Error::UnknownName {
                what: "stance profile",
                name: name.to_owned(),
                allowed: "cubic, linear",
            }),
        }
    }
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            StanceProfile::Cubic => "cubic",
            StanceProfile::Linear => "linear",
        }
    }
}

/// Parameters of the trajectory generator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectoryParams {
    /// `H` of eq. (21): the largest step height \[m]. Fig. 8 goes up to 50 mm.
    pub max_step_height_m: f64,
    /// Stance profile of eq. (23).
    pub stance_profile: StanceProfile,
    /// μ_yaw of eq. (24) [1/s]. Not given in the paper; 3 like μa and μc of Fig. 8.
    pub mu_yaw: f64,
    /// Damping coefficient of eq. (24) (the printed 1.5).
    pub yaw_damping: f64,
    /// Below this amplitude \[m] the step-height ratio of eq. (21) is blended towards the
    /// commanded ratio (module doc): the lift fades with the amplitude when stopping.
    pub height_blend_amplitude_m: f64,
}

impl Default for TrajectoryParams {
    fn default() -> Self {
        TrajectoryParams {
            max_step_height_m: 0.06,
            stance_profile: StanceProfile::Linear,
            mu_yaw: 3.0,
            yaw_damping: 1.5,
            height_blend_amplitude_m: 0.005,
        }
    }
}

impl TrajectoryParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        in_range(
            || "trajectory.max_step_height_m".into(),
            self.max_step_height_m,
            1e-4,
            0.5,
        )?;
        in_range(|| "trajectory.mu_yaw".into(), self.mu_yaw, 1e-3, 1e3)?;
        in_range(
            || "trajectory.height_blend_amplitude_m".into(),
            self.height_blend_amplitude_m,
            MIN_AMPLITUDE,
            0.05,
        )?;
        in_range(
            || "trajectory.yaw_damping".into(),
            self.yaw_damping,
            1e-3,
            10.0,
        )?;
        Ok(())
    }
}

/// Below this amplitude \[m] the step-height ratio `(a + c)/(2a)` is not evaluated.
pub const MIN_AMPLITUDE: f64 = 1e-6;

/// One leg's oscillator state as the trajectory generator reads it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegOscillator {
    /// Phase θ \[rad].
    pub theta: f64,
    /// Phase rate θ̇ [rad/s].
    pub theta_rate: f64,
    /// Amplitude a (the step size) \[m] and its rate [m/s].
    pub a: f64,
    /// `ȧ` [m/s].
    pub a_rate: f64,
    /// Offset c \[m].
    pub c: f64,
    /// `ċ` [m/s].
    pub c_rate: f64,
    /// Swing/stance angle ψ \[rad] and its rate [rad/s].
    pub psi: f64,
    /// `ψ̇` [rad/s].
    pub psi_rate: f64,
    /// Step-height ratio `h/H` to use where `a` is too small to define it.
    pub height_ratio_fallback: f64,
}

/// Foot displacement in the leg's frame `R_i`: along the heading and up.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepPoint {
    /// Horizontal displacement u along the heading \[m] (eq. 23).
    pub u: f64,
    /// `u̇` [m/s].
    pub u_rate: f64,
    /// Height z above the neutral point \[m] (eq. 21).
    pub z: f64,
    /// `ż` [m/s].
    pub z_rate: f64,
    /// Swing (true) or stance.
    pub swing: bool,
}

/// Eq. (20)–(23) for one leg, with the analytic time derivatives.
pub fn step_point(p: &TrajectoryParams, o: &LegOscillator) -> StepPoint {
    let (s, c) = libm::sincos(o.theta);
    let (sp, cp) = libm::sincos(o.psi);
    step_point_trig(p, o, [s, c, sp, cp])
}

/// [`step_point`] with `[sin θ, cos θ, sin ψ, cos ψ]` already known (the controller's hot
/// path takes them from the CPG's caches).
pub(crate) fn step_point_trig(
    p: &TrajectoryParams,
    o: &LegOscillator,
    trig: [f64; 4],
) -> StepPoint {
    let [s, cos_t, sin_psi, cos_psi] = trig;
    let sigma = if cos_t >= 0.0 { 1.0 } else { -1.0 };
    let t = asin_sin(o.theta);
    let t_rate = sigma * o.theta_rate;
    let psi = o.psi;
    let half_a = 0.5 * o.a;
    let half_a_rate = 0.5 * o.a_rate;
    if t > psi {
        // Swing.
        let span = FRAC_PI_2 - psi;
        let b1 = (t - psi) / span;
        let b1_rate = (t_rate - o.psi_rate) / span + b1 * o.psi_rate / span;
        let b1_sq = b1 * b1;
        let u = sigma * half_a * (b1_sq * b1 - 1.0);
        let u_rate = sigma * (half_a_rate * (b1_sq * b1 - 1.0) + half_a * 3.0 * b1_sq * b1_rate);
        let one_m = 1.0 - sin_psi;
        let lift = (s - sin_psi) / one_m;
        let lift_rate = (cos_t * o.theta_rate - cos_psi * o.psi_rate) / one_m
            + lift * cos_psi * o.psi_rate / one_m;
        let (k, k_rate) = height_ratio(o, p.height_blend_amplitude_m);
        let h = k * p.max_step_height_m;
        let h_rate = k_rate * p.max_step_height_m;
        StepPoint {
            u,
            u_rate,
            z: lift * lift * h,
            z_rate: 2.0 * lift * lift_rate * h + lift * lift * h_rate,
            swing: true,
        }
    } else {
        // Stance.
        let span = FRAC_PI_2 + psi;
        let b2 = (psi - t) / span;
        let b2_rate = (o.psi_rate - t_rate) / span - b2 * o.psi_rate / span;
        let (shape, shape_rate) = match p.stance_profile {
            StanceProfile::Cubic => (b2 * b2 * b2, 3.0 * b2 * b2 * b2_rate),
            StanceProfile::Linear => (b2, b2_rate),
        };
        StepPoint {
            u: sigma * half_a * (shape - 1.0),
            u_rate: sigma * (half_a_rate * (shape - 1.0) + half_a * shape_rate),
            z: 0.0,
            z_rate: 0.0,
            swing: false,
        }
    }
}

/// `h/H = (a + c)/(2a)` clamped to `[0, 1]`, and its rate; below `blend` [m] of amplitude
/// blended linearly towards the commanded ratio (module doc).
fn height_ratio(o: &LegOscillator, blend: f64) -> (f64, f64) {
    let fallback = o.height_ratio_fallback.clamp(0.0, 1.0);
    if o.a < MIN_AMPLITUDE {
        return (fallback, 0.0);
    }
    let k = (o.a + o.c) / (2.0 * o.a);
    let (k, k_rate) = if k <= 0.0 {
        (0.0, 0.0)
    } else if k >= 1.0 {
        (1.0, 0.0)
    } else {
        (k, (o.c_rate * o.a - o.c * o.a_rate) / (2.0 * o.a * o.a))
    };
    if o.a >= blend {
        return (k, k_rate);
    }
    let s = o.a / blend;
    (
        fallback + (k - fallback) * s,
        k_rate * s + (k - fallback) * o.a_rate / blend,
    )
}

/// The offset target `C` that gives step height `h` at amplitude `A`: `C = (2h/H − 1) A`
/// (inverse of eq. 21's `h = (A + C)/(2A) H`).
pub fn offset_for_height(step_height_m: f64, amplitude: f64, max_step_height_m: f64) -> f64 {
    (2.0 * step_height_m / max_step_height_m - 1.0) * amplitude
}

/// Eq. (24) for one leg: the heading δ \[rad] and its rate, driven towards a target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading {
    angle: f64,
    rate: f64,
    target: f64,
    sin: f64,
    cos: f64,
}

impl Default for Heading {
    fn default() -> Self {
        Self::at(0.0)
    }
}

impl Heading {
    /// A heading at rest at `angle` \[rad].
    pub fn at(angle: f64) -> Self {
        let (sin, cos) = libm::sincos(angle);
        Heading {
            angle,
            rate: 0.0,
            target: angle,
            sin,
            cos,
        }
    }

    /// δ \[rad].
    pub fn angle(&self) -> f64 {
        self.angle
    }
    /// δ̇ [rad/s].
    pub fn rate(&self) -> f64 {
        self.rate
    }
    /// δ_target \[rad], unwrapped to within π of the heading when it was set.
    pub fn target(&self) -> f64 {
        self.target
    }

    /// Sets the target, unwrapped to the nearest equivalent angle of the current heading.
    pub fn set_target(&mut self, target: f64) {
        self.target = self.angle + wrap_pi(target - self.angle);
    }

    /// Integrates eq. (24) over `dt` with `n` RK4 substeps (the equation is linear, so the
    /// error is that of RK4 on a 2×2 linear system: below 1e-9 rad for `μ dt/n ≤ 0.05`).
    /// A heading at rest on its target stays there exactly and skips the work.
    pub fn step(&mut self, p: &TrajectoryParams, dt: f64, n: u32) {
        if self.rate == 0.0 && self.angle == self.target {
            return;
        }
        let h = dt / f64::from(n.max(1));
        let mu = p.mu_yaw;
        let k2 = mu * mu;
        let kd = p.yaw_damping * mu;
        let f = |x: f64, v: f64| (v, k2 * (self.target - x) - kd * v);
        let (mut x, mut v) = (self.angle, self.rate);
        for _ in 0..n.max(1) {
            let (a1, b1) = f(x, v);
            let (a2, b2) = f(x + 0.5 * h * a1, v + 0.5 * h * b1);
            let (a3, b3) = f(x + 0.5 * h * a2, v + 0.5 * h * b2);
            let (a4, b4) = f(x + h * a3, v + h * b3);
            x += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
            v += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
        }
        self.angle = x;
        self.rate = v;
        let (sin, cos) = libm::sincos(x);
        self.sin = sin;
        self.cos = cos;
    }
}

/// Eq. (25): foot position and velocity in the body frame from the leg's neutral point, its
/// heading and its step point.
pub fn foot(
    neutral: &Vector3<f64>,
    heading: &Heading,
    sp: &StepPoint,
) -> (Vector3<f64>, Vector3<f64>) {
    let (s, c) = (heading.sin, heading.cos);
    let pos = Vector3::new(neutral.x + c * sp.u, neutral.y + s * sp.u, neutral.z + sp.z);
    let vel = Vector3::new(
        c * sp.u_rate - s * sp.u * heading.rate,
        s * sp.u_rate + c * sp.u * heading.rate,
        sp.z_rate,
    );
    (pos, vel)
}

/// The direction in which leg `neutral` moves the body for a pure left (counter-clockwise)
/// turn about the body centre: the tangent `ẑ × p / |p|` \[rad].
pub fn turn_direction(neutral: &Vector3<f64>) -> f64 {
    libm::atan2(neutral.x, -neutral.y)
}

/// A leg's heading target for walking in `direction` \[rad] while turning with
/// `turn ∈ [−1, 1]` (+1 = pure left turn on the spot): the blend
/// `(1 − |turn|) (cos δ, sin δ) + turn · t̂_i` of the direction and the leg's tangent
/// `t̂_i`. Where the blend vanishes (half turn against the tangent) the direction is used.
pub fn heading_target(direction: f64, turn: f64, tangent: f64) -> f64 {
    let (sd, cd) = libm::sincos(direction);
    let (st, ct) = libm::sincos(tangent);
    let w = 1.0 - turn.abs();
    let x = w * cd + turn * ct;
    let y = w * sd + turn * st;
    if x * x + y * y < 1e-18 {
        direction
    } else {
        libm::atan2(y, x)
    }
}

#[cfg(test)]
mod tests;
