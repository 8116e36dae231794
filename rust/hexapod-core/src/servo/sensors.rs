//! Sensor encoding: what simulated servos report, in the registers' units.

use super::ServoMap;
use crate::NUM_JOINTS;
use ax12::{rad_s_to_speed, rad_to_ticks, torque_to_load};

/// What the robot's 18 servos report, one entry per servo `3·leg + joint`.
pub type ServoReadings = ax12::ServoReadings<NUM_JOINTS>;

/// What simulated servos report for joint angles \[rad], velocities [rad/s] and torques
/// [N·m]: positions rounded to ticks, speeds to 0.111 rpm steps with the clockwise bit, loads
/// as the fraction of `stall_torque_nm` in 0–1023 with the clockwise bit.
pub fn readings_from_joints(
    servos: &ServoMap,
    angles: &[f64; NUM_JOINTS],
    velocities: &[f64; NUM_JOINTS],
    torques: &[f64; NUM_JOINTS],
    stall_torque_nm: f64,
) -> ServoReadings {
    let mut r = ServoReadings::default();
    for k in 0..NUM_JOINTS {
        let j = &servos.joints[k];
        let servo_angle = j.sign * angles[k] + j.offset_rad;
        r.position[k] = rad_to_ticks(servo_angle);
        r.speed[k] = rad_s_to_speed(j.sign * velocities[k]);
        r.load[k] = torque_to_load(j.sign * torques[k], stall_torque_nm);
    }
    r
}

#[cfg(test)]
mod bank_tests {
    use super::*;
    use crate::kinematics::RobotGeometry;
    use crate::servo::{ServoBank, ServoGoal};
    use ax12::{RAD_PER_TICK, RAD_S_PER_SPEED_UNIT};

    #[test]
    fn set_points_follow_goals_at_the_moving_speed_and_readings_round_trip() {
        let g = RobotGeometry::paper();
        let m = ServoMap::for_geometry(&g);
        let mut bank = ServoBank::new(&m, &[0.0; NUM_JOINTS]);
        let mut goals = [ServoGoal {
            position: 612,
            speed: 100,
        }; NUM_JOINTS];
        goals[1].position = 412;
        let mut angles = [0.0; NUM_JOINTS];
        bank.follow(&m, &goals, 0.1, &mut angles);
        // 100 units = 1.162 rad/s: 0.1162 rad in 0.1 s, towards +100 and −100 ticks.
        let step = 100.0 * RAD_S_PER_SPEED_UNIT * 0.1;
        assert!((angles[0] - step).abs() < 1e-9);
        assert!((angles[1] + step).abs() < 1e-9);
        for _ in 0..20 {
            bank.follow(&m, &goals, 0.1, &mut angles);
        }
        assert!((angles[0] - 100.0 * RAD_PER_TICK).abs() < 1e-12);
        let r = readings_from_joints(&m, &angles, &[1.0; NUM_JOINTS], &[-0.75; NUM_JOINTS], 1.5);
        assert_eq!(r.position[0], 612);
        assert_eq!(r.speed[0], 86);
        assert_eq!(r.load[0], 512 | 0x400);
    }
}
