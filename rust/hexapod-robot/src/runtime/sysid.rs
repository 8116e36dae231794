//! `hexapod sysid`: safe excitation of the servos for system identification, one leg at a
//! time, with the body on a stand.
//!
//! Every leg is first moved slowly to the base pose ([`SysidParams::base_deg`]). Then, for
//! each leg in turn and each of its joints in turn: a chirp (a sine whose frequency rises
//! linearly from `chirp_hz[0]` to `chirp_hz[1]` over `chirp_s`), then `steps` steps of
//! alternating sign held `step_hold_s` each, both of `amplitude_deg` about the base pose.
//! Every goal stays inside the joint's limits (the core's servo encoding clamps it) and
//! every moving speed at most `max_speed_rad_s` (and the joint's own limit). Each cycle
//! sends the 18 goals in one SYNC_WRITE and reads the present position, speed and load of
//! the leg's three servos; the cycle line of the log has the time of each read. Any fault
//! (an error bit, a temperature or voltage outside the config's range, a servo that misses
//! `max_missed_replies` reads in a row) or a stop request ends the excitation at once: the
//! goals go back to the base pose and the fault is returned.

use super::{Phase, Runtime};
use crate::error::Error;
use crate::excitation::SysidParams;
use crate::fault::Fault;
use dynamixel::telemetry::{Block, Read};
use hexapod_core::{JOINTS_PER_LEG, NUM_JOINTS};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Moving speed of the joints that hold the base pose [rad/s] (they are there already).
const HOLD_SPEED_RAD_S: f64 = 0.5;

/// Moving speed sent over the signal's own rate.
const SPEED_MARGIN: f64 = 1.2;

impl Runtime {
    /// The excitation (see the module docs). Returns a fault if one stopped it.
    pub fn sysid(
        &mut self,
        params: &SysidParams,
        stop: &AtomicBool,
    ) -> Result<Option<Fault>, Error> {
        params.validate()?;
        self.read_positions()?;
        self.check_health()?;
        if let Some(log) = self.log.as_mut() {
            log.start(&self.cfg, &self.ids);
            log.sysid(&self.map, params);
        }
        let base: [f64; NUM_JOINTS] =
            core::array::from_fn(|k| params.base_deg[k % JOINTS_PER_LEG].to_radians());
        self.torque_on_and_move_to(&base, stop)?;
        self.event("start", "sysid: in the base pose");
        let period = Duration::from_secs_f64(self.cfg.period_s());
        self.next_deadline = Instant::now();
        let t0 = Instant::now();
        let mut fault = None;
        'legs: for &leg in &params.legs {
            for j in 0..JOINTS_PER_LEG {
                let k = JOINTS_PER_LEG * leg + j;
                let start = Instant::now();
                loop {
                    let t = start.elapsed().as_secs_f64();
                    if t > params.joint_s() {
                        break;
                    }
                    if stop.load(Ordering::Relaxed) {
                        self.event("stop", "sysid: stop requested");
                        break 'legs;
                    }
                    let (dq, rate) = params.signal(t);
                    // A little faster than the signal, so the servo's profile keeps up.
                    let speed = (rate.abs() * SPEED_MARGIN).min(params.max_speed_rad_s);
                    if let Err(e) = self.sysid_cycle(leg, k, base[k] + dq, speed, &base, t0) {
                        return Err(self.lost(e));
                    }
                    if let Some(f) = self.check_faults() {
                        self.event("fault", &f.to_string());
                        fault = Some(f);
                        break 'legs;
                    }
                    self.wait(period);
                }
            }
        }
        // Back to the base pose, slowly.
        let back = self.move_to(&base, stop);
        if let Some(f) = &fault {
            self.recover(f);
        }
        back?;
        self.event("stop", "sysid: done, holding the base pose");
        self.finish();
        Ok(fault)
    }

    /// One excitation cycle: joint `k` to `angle` [rad] at `speed` [rad/s], the others at
    /// `base`; reads of `leg`'s servos, each with its time since `t0`.
    fn sysid_cycle(
        &mut self,
        leg: usize,
        k: usize,
        angle: f64,
        speed: f64,
        base: &[f64; NUM_JOINTS],
        t0: Instant,
    ) -> Result<(), Error> {
        let start = Instant::now();
        if let Some(prev) = self.last_start {
            let p = (start - prev).as_secs_f64() * 1e6;
            let jitter = (p - self.cfg.period_s() * 1e6).abs();
            self.stats.period_sum_us += p;
            self.stats.jitter_sum_us += jitter;
            self.stats.jitter_max_us = self.stats.jitter_max_us.max(jitter);
        }
        self.last_start = Some(start);
        self.stats.cycles += 1;
        self.goals.clear();
        let mut clamped = Vec::new();
        for i in 0..NUM_JOINTS {
            let (q, v) = if i == k {
                (angle, speed)
            } else {
                (base[i], HOLD_SPEED_RAD_S)
            };
            let (g, c) = self.map.encode(i, q, v);
            if c.position {
                clamped.push(i);
            }
            self.goals.push((self.ids[i], g.position, g.speed));
        }
        let t_send = t0.elapsed().as_secs_f64();
        self.bus.sync_write_goals(&self.goals)?;
        self.results.clear();
        let mut times = [0.0; JOINTS_PER_LEG];
        for j in 0..JOINTS_PER_LEG {
            let id = self.ids[JOINTS_PER_LEG * leg + j];
            let deadline = start + Duration::from_secs_f64(0.9 * self.cfg.period_s());
            let r = self.read(
                Read {
                    id,
                    block: Block::Motion,
                },
                Some(deadline),
            )?;
            times[j] = t0.elapsed().as_secs_f64();
            self.results.push(r);
        }
        let work = start.elapsed().as_secs_f64() * 1e6;
        self.stats.work_max_us = self.stats.work_max_us.max(work);
        if let Some(log) = self.log.as_mut() {
            log.sysid_cycle(
                t_send,
                self.stats.cycles,
                Phase::Sysid,
                &self.goals,
                &clamped,
                &self.results,
                &times,
            );
        }
        Ok(())
    }
}
