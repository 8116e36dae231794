//! The simulated AX-12A's physics: the values of the MuJoCo model's position actuators and
//! servo joints ([`SimServoParams`]), and the set-point path that the default model does
//! not have ([`SetpointFilter`]: a lower speed limit, backlash and a delay).
//!
//! [`ServoBank`](super::ServoBank) turns goals into set-points as the AX-12A's own motion
//! does; the filter then limits the set-point's speed to `max_speed_rad_s`, plays it through
//! a gap of `backlash_rad` (the actuator follows only once the command has crossed the gap)
//! and delays it by `delay_s`, linearly between physics steps so that a fit sees a smooth
//! change. [`SimServoParams::default`] is the model's own values (the model file is written
//! from them) and needs no filter. A robot's values come from a fit of its log
//! (`python -m hexapod_env.sysid`), as TOML with any of the keys of [`SIM_SERVO_FIELDS`].

use crate::error::{in_range, Error, Result};
use ax12::{NO_LOAD_SPEED_RAD_S, STALL_TORQUE_NM};

/// One parameter of [`SimServoParams`]: its key, its allowed range and what it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimServoField {
    /// The key (TOML, Python keyword), with its unit.
    pub name: &'static str,
    /// Smallest allowed value.
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
    /// What it is.
    pub doc: &'static str,
}

/// Every parameter, in the order of [`SimServoParams::values`].
pub const SIM_SERVO_FIELDS: [SimServoField; 9] = [
    SimServoField {
        name: "kp_nm_rad",
        min: 0.1,
        max: 200.0,
        doc: "position gain [N·m/rad]",
    },
    SimServoField {
        name: "damping_nm_s_rad",
        min: 0.0,
        max: 5.0,
        doc: "joint damping [N·m·s/rad]",
    },
    SimServoField {
        name: "armature_kg_m2",
        min: 0.0,
        max: 0.1,
        doc: "reflected rotor inertia [kg·m²]",
    },
    SimServoField {
        name: "frictionloss_nm",
        min: 0.0,
        max: 1.0,
        doc: "dry friction [N·m]",
    },
    SimServoField {
        name: "max_speed_rad_s",
        min: 0.1,
        max: 20.0,
        doc: "set-point speed limit [rad/s] (default: the no-load speed)",
    },
    SimServoField {
        name: "delay_s",
        min: 0.0,
        max: 0.2,
        doc: "set-point delay [s]",
    },
    SimServoField {
        name: "backlash_rad",
        min: 0.0,
        max: 0.1,
        doc: "set-point play [rad]",
    },
    SimServoField {
        name: "force_limit_nm",
        min: 0.01,
        max: 10.0,
        doc: "actuator force range [N·m] (default: the stall torque)",
    },
    SimServoField {
        name: "kv_nm_s_rad",
        min: 0.0,
        max: 5.0,
        doc: "actuator velocity gain [N·m·s/rad]",
    },
];

/// The simulated servo (module doc). `kv_nm_s_rad` moves part of the motor's back-EMF line
/// from the joint's passive damping into the actuator: the dynamics stay the same when
/// `damping + kv` does, but the actuator's torque is then the motor's net output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimServoParams {
    /// Position gain \[N·m/rad].
    pub kp_nm_rad: f64,
    /// Joint damping \[N·m·s/rad].
    pub damping_nm_s_rad: f64,
    /// Reflected rotor inertia \[kg·m²].
    pub armature_kg_m2: f64,
    /// Dry friction \[N·m].
    pub frictionloss_nm: f64,
    /// Set-point speed limit \[rad/s].
    pub max_speed_rad_s: f64,
    /// Set-point delay \[s].
    pub delay_s: f64,
    /// Set-point play \[rad].
    pub backlash_rad: f64,
    /// Actuator force range \[N·m].
    pub force_limit_nm: f64,
    /// Actuator velocity gain \[N·m·s/rad].
    pub kv_nm_s_rad: f64,
}

impl Default for SimServoParams {
    /// The model's own values: no filter, the actuators of `mjcf/hexapod.xml`. The position
    /// gain is the stall torque at 9° (the compliance slope of 32), the damping the stall
    /// torque over the no-load speed, the armature about 1e-7 kg·m² of rotor times the gear
    /// ratio 254 squared, and the force range the stall torque.
    fn default() -> Self {
        SimServoParams {
            kp_nm_rad: 9.55,
            damping_nm_s_rad: 0.243,
            armature_kg_m2: 0.0065,
            frictionloss_nm: 0.02,
            max_speed_rad_s: NO_LOAD_SPEED_RAD_S,
            delay_s: 0.0,
            backlash_rad: 0.0,
            force_limit_nm: STALL_TORQUE_NM,
            kv_nm_s_rad: 0.0,
        }
    }
}

impl SimServoParams {
    /// The values in the order of [`SIM_SERVO_FIELDS`].
    pub fn values(&self) -> [f64; 9] {
        [
            self.kp_nm_rad,
            self.damping_nm_s_rad,
            self.armature_kg_m2,
            self.frictionloss_nm,
            self.max_speed_rad_s,
            self.delay_s,
            self.backlash_rad,
            self.force_limit_nm,
            self.kv_nm_s_rad,
        ]
    }

    fn slot(&mut self, k: usize) -> &mut f64 {
        match k {
            0 => &mut self.kp_nm_rad,
            1 => &mut self.damping_nm_s_rad,
            2 => &mut self.armature_kg_m2,
            3 => &mut self.frictionloss_nm,
            4 => &mut self.max_speed_rad_s,
            5 => &mut self.delay_s,
            6 => &mut self.backlash_rad,
            7 => &mut self.force_limit_nm,
            _ => &mut self.kv_nm_s_rad,
        }
    }

    /// Sets the parameter `name` to `value`, checked against its range; an unknown name or
    /// a value out of range is refused naming it, and changes nothing.
    pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
        let k = SIM_SERVO_FIELDS
            .iter()
            .position(|f| f.name == name)
            .ok_or_else(|| Error::InvalidConfig {
                field: format!("servo_params.{name}"),
                reason: format!("unknown key: allowed {}", Self::names()),
            })?;
        let f = SIM_SERVO_FIELDS[k];
        *self.slot(k) = in_range(|| format!("servo_params.{name}"), value, f.min, f.max)?;
        Ok(())
    }

    /// The keys, comma separated.
    pub fn names() -> String {
        SIM_SERVO_FIELDS
            .iter()
            .map(|f| f.name)
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Checks every value against its range.
    pub fn validate(&self) -> Result<()> {
        for (f, v) in SIM_SERVO_FIELDS.iter().zip(self.values()) {
            in_range(|| format!("servo_params.{}", f.name), v, f.min, f.max)?;
        }
        Ok(())
    }

    /// From TOML text: any of the keys, each a number (a missing one keeps its default);
    /// an unknown key, a value that is not a number or one out of its range is refused
    /// naming it.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let table: toml::Table = toml::from_str(text).map_err(|e| Error::Toml(e.to_string()))?;
        let mut p = SimServoParams::default();
        for (key, value) in &table {
            let v = match value {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(i) => *i as f64,
                other => {
                    return Err(Error::InvalidConfig {
                        field: format!("servo_params.{key}"),
                        reason: format!("{other} is not a number"),
                    })
                }
            };
            p.set(key, v)?;
        }
        Ok(p)
    }

    /// Every key with its value, as TOML that [`SimServoParams::from_toml_str`] reads back
    /// to the same values.
    pub fn to_toml(&self) -> String {
        SIM_SERVO_FIELDS
            .iter()
            .zip(self.values())
            .map(|(f, v)| format!("{} = {v:?}\n", f.name))
            .collect()
    }

    /// Whether the set-points need the [`SetpointFilter`] (a speed limit under the no-load
    /// speed, backlash or a delay).
    pub fn filters_setpoints(&self) -> bool {
        self.max_speed_rad_s < NO_LOAD_SPEED_RAD_S - 1e-12
            || self.backlash_rad > 0.0
            || self.delay_s > 0.0
    }
}

/// One env's set-point path: the speed-limited set-point, the played one, and the history
/// of the played ones for the delay.
#[derive(Debug, Clone)]
struct SetpointPath {
    limited: Vec<f64>,
    played: Vec<f64>,
    /// `size` rows of `nu`, a ring.
    history: Vec<f64>,
    head: usize,
}

/// The set-point path of [`SimServoParams`] for `n` envs of `nu` servos, each advanced by
/// its own physics steps (module doc).
#[derive(Debug, Clone)]
pub struct SetpointFilter {
    nu: usize,
    /// Largest set-point change per physics step \[rad].
    step_rad: f64,
    /// Half the backlash gap \[rad].
    half_gap_rad: f64,
    /// The delay in physics steps: whole part and fraction.
    whole: usize,
    frac: f64,
    /// Rows of the history ring.
    size: usize,
    envs: Vec<SetpointPath>,
}

impl SetpointFilter {
    /// The filter for `n` envs of `nu` servos stepped every `physics_dt_s` \[s] (each env at
    /// rest at 0 until [`SetpointFilter::reset`]).
    pub fn new(params: &SimServoParams, n: usize, nu: usize, physics_dt_s: f64) -> Result<Self> {
        params.validate()?;
        in_range(|| "physics_dt_s".to_owned(), physics_dt_s, 1e-5, 0.1)?;
        if nu == 0 {
            return Err(Error::InvalidConfig {
                field: "nu".to_owned(),
                reason: "a filter needs at least one servo".to_owned(),
            });
        }
        let steps = params.delay_s / physics_dt_s;
        let whole = steps.floor();
        let size = whole as usize + 2;
        Ok(SetpointFilter {
            nu,
            step_rad: params.max_speed_rad_s * physics_dt_s,
            half_gap_rad: 0.5 * params.backlash_rad,
            whole: whole as usize,
            frac: steps - whole,
            size,
            envs: vec![
                SetpointPath {
                    limited: vec![0.0; nu],
                    played: vec![0.0; nu],
                    history: vec![0.0; size * nu],
                    head: 0,
                };
                n
            ],
        })
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether it has no env.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Servos per env.
    pub fn nu(&self) -> usize {
        self.nu
    }

    fn env(&mut self, i: usize) -> Result<&mut SetpointPath> {
        let n = self.envs.len();
        self.envs.get_mut(i).ok_or_else(|| Error::OutOfRange {
            field: "env".to_owned(),
            value: i as f64,
            min: 0.0,
            max: n.saturating_sub(1) as f64,
        })
    }

    fn check_len(&self, what: &str, got: usize, multiple: bool) -> Result<()> {
        let ok = if multiple {
            got % self.nu == 0
        } else {
            got == self.nu
        };
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidConfig {
                field: what.to_owned(),
                reason: format!(
                    "{got} values, expected {}{}",
                    if multiple { "a multiple of " } else { "" },
                    self.nu
                ),
            })
        }
    }

    /// Env `i` at rest at the set-points `q` (`nu` values \[rad]).
    pub fn reset(&mut self, i: usize, q: &[f64]) -> Result<()> {
        self.check_len("q", q.len(), false)?;
        let size = self.size;
        let e = self.env(i)?;
        e.limited.copy_from_slice(q);
        e.played.copy_from_slice(q);
        for row in 0..size {
            e.history[row * q.len()..(row + 1) * q.len()].copy_from_slice(q);
        }
        Ok(())
    }

    /// The played set-points of env `i` \[rad] (after the speed limit and the backlash,
    /// before the delay).
    pub fn played(&self, i: usize) -> Option<&[f64]> {
        self.envs.get(i).map(|e| e.played.as_slice())
    }

    /// Filters env `i`'s `setpoints` in place: rows of `nu` \[rad], one a physics step, in
    /// order.
    pub fn apply(&mut self, i: usize, setpoints: &mut [f64]) -> Result<()> {
        self.check_len("setpoints", setpoints.len(), true)?;
        let (nu, size, whole, frac) = (self.nu, self.size, self.whole, self.frac);
        let (step, half) = (self.step_rad, self.half_gap_rad);
        let e = self.env(i)?;
        for row in setpoints.chunks_exact_mut(nu) {
            e.head = (e.head + 1) % size;
            // The rows of the delay: `whole` and `whole + 1` steps back (size = whole + 2).
            let a = (e.head + size - whole) % size;
            let b = (e.head + size - whole - 1) % size;
            for j in 0..nu {
                let lim = &mut e.limited[j];
                *lim += (row[j] - *lim).clamp(-step, step);
                let play = &mut e.played[j];
                *play = play.max(*lim - half).min(*lim + half);
                e.history[e.head * nu + j] = *play;
            }
            for j in 0..nu {
                row[j] = (1.0 - frac) * e.history[a * nu + j] + frac * e.history[b * nu + j];
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_need_no_filter_and_every_key_reads_back() {
        let d = SimServoParams::default();
        assert!(!d.filters_setpoints());
        d.validate().unwrap();
        assert_eq!(SimServoParams::from_toml_str(&d.to_toml()).unwrap(), d);
        let p = SimServoParams::from_toml_str("kp_nm_rad = 12\nbacklash_rad = 0.01\n").unwrap();
        assert_eq!((p.kp_nm_rad, p.backlash_rad), (12.0, 0.01));
        assert!(p.filters_setpoints());
    }

    #[test]
    fn bad_keys_and_values_name_the_key_and_the_range() {
        for (text, want) in [
            (
                "kp_nm_rad = 500.0",
                "servo_params.kp_nm_rad = 500 is out of range: allowed 0.1 ..= 200",
            ),
            (
                "kp = 3.0",
                "servo_params.kp: unknown key: allowed kp_nm_rad, ",
            ),
            (
                "delay_s = \"x\"",
                "servo_params.delay_s: \"x\" is not a number",
            ),
            (
                "delay_s = nan",
                "servo_params.delay_s = NaN is out of range",
            ),
            ("kp_nm_rad = [1", "malformed TOML"),
        ] {
            let e = SimServoParams::from_toml_str(text).unwrap_err().to_string();
            assert!(e.contains(want), "{text}: {e}");
        }
        let mut p = SimServoParams::default();
        assert!(p.set("delay_s", -1.0).is_err());
        assert_eq!(p, SimServoParams::default());
    }

    #[test]
    fn the_filter_limits_speed_plays_the_backlash_and_delays() {
        let dt = 0.002;
        let p = SimServoParams {
            max_speed_rad_s: 1.0,
            backlash_rad: 0.02,
            delay_s: 0.005,
            ..SimServoParams::default()
        };
        let mut f = SetpointFilter::new(&p, 2, 1, dt).unwrap();
        f.reset(0, &[0.0]).unwrap();
        let mut sp = vec![0.5; 100];
        f.apply(0, &mut sp).unwrap();
        // 1 rad/s for 0.2 s is 0.2 rad, less the half gap 0.01, 2.5 steps late.
        let want = 1.0 * dt * (100.0 - 2.5) - 0.01;
        assert!((sp[99] - want).abs() < 1e-9, "{}", sp[99]);
        assert!(sp.windows(2).all(|w| w[1] - w[0] <= dt + 1e-12));
        // Inside the gap a reversal does not move the played set-point.
        let before = f.played(0).unwrap().to_vec();
        let mut back = vec![sp[99] + 0.01 - 0.015; 5];
        f.apply(0, &mut back).unwrap();
        assert_eq!(f.played(0).unwrap(), before.as_slice());
        // Env 1 was not touched; bad shapes and envs are refused.
        assert_eq!(f.played(1).unwrap(), &[0.0]);
        assert!(f.apply(2, &mut [0.0]).is_err());
        assert!(f.reset(0, &[0.0, 1.0]).is_err());
        assert!(SetpointFilter::new(&p, 1, 0, dt).is_err());
    }
}
