//! The per-step update: each servo's present values (voltage, temperature, position,
//! speed, load, moving; the temperature from `--hot` or the ground truth's thermal model)
//! and its alarm shutdowns, its motion by `ax12::Ax12Motion` or by the
//! ground truth, and the bus's clock.

use super::{Emulator, Servo};
use crate::truth::Drive;
use ax12::RAD_PER_TICK;
use dynamixel::control_table;
use dynamixel::StatusError;
use hexapod_core::NUM_JOINTS;

impl Servo {
    /// An overloaded servo with its torque on raises the alarm and, as its Shutdown
    /// register says (the default does), shuts down: torque off, torque limit 0 (e-manual).
    fn overload_shutdown(&mut self, overloaded: bool) {
        if overloaded {
            self.alarm |= StatusError::OVERLOAD;
            if self.get(&control_table::SHUTDOWN) & u16::from(StatusError::OVERLOAD) != 0 {
                self.put(&control_table::TORQUE_ENABLE, 0);
                self.put(&control_table::TORQUE_LIMIT, 0);
            }
        }
    }

    /// The registers the ground-truth model's drive reads.
    fn drive(&self) -> Drive {
        Drive {
            torque_on: self.torque_on(),
            goal: self.get(&control_table::GOAL_POSITION),
            moving_speed: self.get(&control_table::MOVING_SPEED),
            torque_limit: self.get(&control_table::TORQUE_LIMIT),
            margin: [
                self.get(&control_table::CW_COMPLIANCE_MARGIN),
                self.get(&control_table::CCW_COMPLIANCE_MARGIN),
            ],
            slope: [
                self.get(&control_table::CW_COMPLIANCE_SLOPE),
                self.get(&control_table::CCW_COMPLIANCE_SLOPE),
            ],
            punch: self.get(&control_table::PUNCH),
            limits: [
                self.get(&control_table::CW_ANGLE_LIMIT),
                self.get(&control_table::CCW_ANGLE_LIMIT),
            ],
        }
    }

    /// Advances the servo by `dt` [s] with `overloaded`, `supply` [V] and, when given,
    /// `temperature` [°C] conditions; with a ground truth, its motion is `truth`'s reading.
    fn advance(
        &mut self,
        dt: f64,
        overloaded: bool,
        supply: f64,
        temperature: Option<f64>,
        truth: Option<crate::truth::Reading>,
    ) {
        if let Some(t) = temperature {
            let c = t.round().clamp(0.0, 255.0) as u16;
            self.put(&control_table::PRESENT_TEMPERATURE, c);
            if c >= self.get(&control_table::TEMPERATURE_LIMIT) {
                if self.alarm & StatusError::OVERHEATING == 0 {
                    self.overheats += 1;
                }
                self.alarm |= StatusError::OVERHEATING;
                if self.get(&control_table::SHUTDOWN) & u16::from(StatusError::OVERHEATING) != 0 {
                    self.put(&control_table::TORQUE_ENABLE, 0);
                }
            } else {
                self.alarm &= !StatusError::OVERHEATING;
            }
        }
        self.put(
            &control_table::PRESENT_VOLTAGE,
            (supply * 10.0).round().clamp(0.0, 255.0) as u16,
        );
        let torque = self.torque_on();
        let goal = self.get(&control_table::GOAL_POSITION);
        let (lo, hi) = self.limits();
        if let Some(r) = truth {
            let load = if overloaded && torque {
                1023 | (r.load & 0x400)
            } else {
                r.load
            };
            self.overload_shutdown(overloaded && torque);
            self.put(&control_table::PRESENT_POSITION, r.position);
            self.put(&control_table::PRESENT_SPEED, r.speed);
            self.put(&control_table::PRESENT_LOAD, load);
            self.put(&control_table::MOVING, u16::from(torque && r.moving));
            return;
        }
        let speed_ticks = if torque {
            self.motion
                .step(dt, goal, self.get(&control_table::MOVING_SPEED), lo, hi)
        } else {
            0.0
        };
        let speed_rad_s = speed_ticks * RAD_PER_TICK;
        let speed = ax12::rad_s_to_speed(speed_rad_s);
        let units = f64::from(speed & 0x3FF);
        let dir = speed & 0x400;
        let load = if overloaded && torque {
            1023 | dir
        } else if torque {
            // Inferred load: grows with speed; a model, not a measurement.
            ((units * 0.3).round() as u16).min(1023) | dir
        } else {
            0
        };
        self.overload_shutdown(overloaded && torque);
        let pos = self.motion.present_ticks();
        self.put(&control_table::PRESENT_POSITION, pos);
        self.put(&control_table::PRESENT_SPEED, speed);
        self.put(&control_table::PRESENT_LOAD, load);
        let moving = torque
            && (f64::from(goal.clamp(lo.min(hi), hi.max(lo))) - self.motion.position_ticks).abs()
                > 0.5;
        self.put(&control_table::MOVING, u16::from(moving));
    }
}

impl Emulator {
    /// Advances every servo by `dt` \[s].
    pub fn advance(&mut self, dt: f64) {
        self.clock_s += dt;
        let supply = self.supply_v();
        let hot = self.faults.hot;
        if let Some(truth) = self.truth.as_mut() {
            let mut drives = [None; NUM_JOINTS];
            for (k, d) in drives.iter_mut().enumerate() {
                let id = truth.params().ids[k];
                *d = self.servos.iter().find(|s| s.id() == id).map(Servo::drive);
            }
            truth.advance(dt, &drives);
        }
        for s in self.servos.iter_mut() {
            let id = s.id();
            // A `--hot` servo's temperature, else the thermal model's (if it is on).
            let temperature = hot
                .filter(|h| h.id == id && self.syncs >= h.after_syncs)
                .map(|h| h.celsius)
                .or_else(|| {
                    let t = self.truth.as_ref()?;
                    Some(t.thermal()?.temperature_c(t.joint_of(id)?))
                });
            let reading = self.truth.as_ref().and_then(|t| {
                t.joint_of(id)
                    .map(|k| t.reading(k, s.get(&control_table::GOAL_POSITION)))
            });
            s.advance(
                dt,
                self.faults.overload_id == Some(id),
                supply,
                temperature,
                reading,
            );
        }
    }
}
