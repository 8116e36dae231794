use super::*;
use crate::action::{ActionDecoder, ActionMode, ActionSpec};
use crate::observation::ObservationLayout;
use crate::servo::ServoMap;

fn engine(latency: usize) -> PolicyStep {
    let c = Controller::paper().unwrap();
    let mut e = PolicyStep::new(c, EngineParams::default(), 1.8).unwrap();
    e.reset(&home_qpos(), &actuators(), latency).unwrap();
    e
}

fn home_qpos() -> [f64; 25] {
    let mut q = [0.0; 25];
    q[2] = 0.1;
    q[3] = 1.0;
    q
}

fn actuators() -> Actuators {
    Actuators {
        gain: [9.55; NUM_JOINTS],
        bias0: [0.0; NUM_JOINTS],
        bias1: [-9.55; NUM_JOINTS],
        bias2: [-0.243; NUM_JOINTS],
        force_lo: [-1.5; NUM_JOINTS],
        force_hi: [1.5; NUM_JOINTS],
    }
}

fn walk_action() -> [f64; 19] {
    let mut a = [0.3; 19];
    a[..4].copy_from_slice(&[0.0, 0.0, 1.0, 0.0]); // rice
    a[16] = 0.1;
    a
}

#[test]
fn drive_is_the_controller_ticks_and_the_servo_follows() {
    let mut e = engine(0);
    e.apply(&walk_action()).unwrap();
    let t = e.params().timings;
    let mut out = vec![0.0; t.physics_steps() * NUM_JOINTS];
    e.drive(&mut out).unwrap();

    // The same by hand: decode, set, tick, follow.
    let mut c = Controller::paper().unwrap();
    let mut d = ActionDecoder::new(ActionSpec::default());
    c.set_command(&d.decode(&walk_action()).unwrap()).unwrap();
    let map = ServoMap::for_geometry(&crate::kinematics::RobotGeometry::paper());
    let mut bank = ServoBank::new(&map, &[0.0; NUM_JOINTS]);
    let mut tick = TickOutput::default();
    let mut angles = [0.0; NUM_JOINTS];
    let mut want = Vec::new();
    for _ in 0..t.ticks_per_step {
        c.tick(t.control_dt_s, &mut tick).unwrap();
        for _ in 0..t.substeps {
            bank.follow(&map, &tick.servo_goals, t.physics_dt_s, &mut angles);
            want.extend_from_slice(&angles);
        }
    }
    assert_eq!(out, want);
    assert_eq!(e.decoder_gait(), GaitKind::Rice);
}

#[test]
fn latency_delays_the_command_by_whole_ticks() {
    let t = StepTimings::default();
    let n = t.physics_steps() * NUM_JOINTS;
    let (mut now, mut late) = (engine(0), engine(2));
    let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
    now.apply(&walk_action()).unwrap();
    late.apply(&walk_action()).unwrap();
    now.drive(&mut a).unwrap();
    late.drive(&mut b).unwrap();
    // The command in force from tick 2 on: the first two ticks stand, the rest differ.
    let standing = {
        let mut s = engine(0);
        s.apply(&{
            let mut x = [-1.0; 19];
            x[..4].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
            x[18] = -1.0 + 2.0 * (1.0 - 0.5) / 1.5; // 1 Hz, the standing command's frequency
            x[16] = 0.0;
            x[17] = 0.0;
            x
        })
        .unwrap();
        let mut o = vec![0.0; n];
        s.drive(&mut o).unwrap();
        o
    };
    let row = t.substeps * NUM_JOINTS;
    assert_eq!(&b[..2 * row], &standing[..2 * row]);
    assert_ne!(&b[2 * row..], &a[2 * row..]);
    assert_eq!(late.controller().command(), now.controller().command());
}

#[test]
fn a_rejected_action_changes_nothing() {
    let mut e = engine(0);
    let reference = e.clone();
    let mut bad = walk_action();
    bad[7] = f64::NAN;
    let err = e.apply(&bad).unwrap_err().to_string();
    assert!(err.contains("action[7]"), "{err}");
    assert!(e.apply(&[0.0; 9]).is_err());
    let t = e.params().timings;
    let n = t.physics_steps() * NUM_JOINTS;
    let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
    let mut r = reference;
    e.apply(&walk_action()).unwrap();
    r.apply(&walk_action()).unwrap();
    e.drive(&mut a).unwrap();
    r.drive(&mut b).unwrap();
    assert_eq!(a, b);
}

#[test]
fn action_ranges_must_fit_the_command_limits_and_timings_must_divide() {
    let c = Controller::paper().unwrap();
    let mut p = EngineParams::default();
    p.action.step_size_range_m = (0.0, 1.0);
    let e = PolicyStep::new(c.clone(), p, 1.8).unwrap_err().to_string();
    assert!(e.contains("action.step_size_range_m[1]"), "{e}");
    let mut p = EngineParams::default();
    p.action.frequency_range_hz = (0.01, 2.0);
    assert!(PolicyStep::new(c, p, 1.8).is_err());
    let e = StepTimings::from_periods(0.002, 0.003, 0.1)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("timings.control_dt_s = 0.003 must be a whole multiple of timings.physics_dt_s"),
        "{e}"
    );
    assert!(StepTimings::from_periods(0.0, 0.02, 0.1).is_err());
    assert!(StepTimings::from_periods(0.002, 0.02, -0.1).is_err());
    let t = StepTimings::from_periods(0.002, 0.01, 0.05).unwrap();
    assert_eq!((t.ticks_per_step, t.substeps), (5, 5));
}

/// A state row of the layout of a free body and 18 hinges.
fn layout() -> StateLayout {
    StateLayout::full_physics(25, 24, 1 + 25 + 24).unwrap()
}

#[test]
fn finish_computes_energy_reward_fall_and_observation() {
    let mut e = engine(0);
    let l = layout();
    let steps = e.params().timings.physics_steps();
    let mut states = vec![0.0; steps * l.state_size];
    let mut setpoints = vec![0.0; steps * NUM_JOINTS];
    for (t, row) in states.chunks_exact_mut(l.state_size).enumerate() {
        row[0] = 0.002 * (t + 1) as f64;
        row[l.qpos..l.qpos + 7].copy_from_slice(&[0.01, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0]);
        // v_x and the yaw rate swing about 0.05 m/s and 0.1 rad/s within the step: the task
        // measures their mean over the step, not the last state's.
        let swing = if t % 2 == 0 { 1.0 } else { -1.0 };
        row[l.qvel] = 0.05 + 0.02 * swing; // v_x
        row[l.qvel + 5] = 0.1 - 0.05 * swing; // yaw rate
        for k in 0..NUM_JOINTS {
            row[l.qvel + 6 + k] = 0.5; // every joint turns at 0.5 rad/s
        }
    }
    for x in setpoints.iter_mut() {
        *x = 0.1;
    }
    let mut obs = vec![0.0; e.params().observation_len()];
    let cmd = [0.05, 0.0, 0.1];
    let out = e
        .finish(&states, &l, &setpoints, &cmd, None, false, &mut obs)
        .unwrap();
    // The actuator's torque 9.55 · 0.1 − 0.243 · 0.5 less its velocity term is the drive
    // 0.955 N·m, a duty d = 0.955 / 1.5; the AX-12A draws V d (V d − k_e q̇) / R (V = 12 V,
    // k_e = 12 V / 59 rpm, R = 8 Ω), summed over 18 joints and 0.1 s.
    let tau: f64 = 9.55 * 0.1 - 0.243 * 0.5;
    let k_e = 12.0 / (59.0 * 2.0 * std::f64::consts::PI / 60.0);
    let vd = 12.0 * 0.955 / 1.5;
    let power = vd * (vd - k_e * 0.5) / 8.0;
    assert!(
        (out.energy_j - 18.0 * power * 0.1).abs() < 1e-9,
        "{}",
        out.energy_j
    );
    // The step's mean velocity (the last state alone would give 0.03 m/s and 0.15 rad/s).
    for (v, want) in out.velocity.iter().zip([0.05, 0.0, 0.1]) {
        assert!((v - want).abs() < 1e-15, "{:?}", out.velocity);
    }
    assert!((out.terms.velocity - 1.0).abs() < 1e-12); // perfect tracking
    assert!((out.terms.yaw - 0.5).abs() < 1e-12);
    assert!((out.terms.energy + 0.02 * out.energy_j).abs() < 1e-15);
    assert_eq!(out.terms.fall, 0.0);
    assert!(!out.terminated);
    assert!((out.distance_m - 0.01).abs() < 1e-15);
    assert!((out.cost_of_transport - out.energy_j / (1.8 * GRAVITY_M_S2 * 0.01)).abs() < 1e-12);
    let core = ObservationLayout { imu: false }.len();
    assert_eq!(&obs[core..core + 3], &cmd);
    // Loads: τ / 1.5 in 1023 steps, signed like the joint.
    let want = (tau / 1.5 * 1023.0).round() / 1023.0;
    assert!((obs[36] - want).abs() < 1e-12, "{}", obs[36]);

    // Body on the ground: a fall.
    for row in states.chunks_exact_mut(l.state_size) {
        row[l.qpos + 2] = 0.01;
    }
    let out = e
        .finish(&states, &l, &setpoints, &cmd, None, false, &mut obs)
        .unwrap();
    assert!(out.terminated && !out.diverged && out.terms.fall == -10.0);

    // A non-finite state or a simulator reset: diverged, zero observation.
    states[steps * l.state_size - 1] = f64::NAN;
    let out = e
        .finish(&states, &l, &setpoints, &cmd, None, false, &mut obs)
        .unwrap();
    assert!(out.diverged && out.terminated);
    assert!(obs.iter().all(|x| *x == 0.0));
    states[steps * l.state_size - 1] = 0.0;
    assert!(
        e.finish(&states, &l, &setpoints, &cmd, None, true, &mut obs)
            .unwrap()
            .diverged
    );
    // Wrong buffers are refused.
    assert!(e
        .finish(&states[1..], &l, &setpoints, &cmd, None, false, &mut obs)
        .is_err());
}

#[test]
fn a_batch_equals_separate_engines_and_refuses_a_bad_action_for_all() {
    let mut p = EngineParams::default();
    p.action.mode = ActionMode::Shared;
    let one = PolicyStep::new(Controller::paper().unwrap(), p, 1.8).unwrap();
    let n = 5;
    let mut batch = BatchEngine::new(one.clone(), n).unwrap();
    let mut singles = vec![one; n];
    for i in 0..n {
        batch
            .get_mut(i)
            .unwrap()
            .reset(&home_qpos(), &actuators(), i % 3)
            .unwrap();
        singles[i].reset(&home_qpos(), &actuators(), i % 3).unwrap();
    }
    let steps = p.timings.physics_steps() * NUM_JOINTS;
    let mut actions = vec![0.0; n * 9];
    for (k, x) in actions.iter_mut().enumerate() {
        *x = ((k * 37 % 19) as f64 / 9.0) - 1.0;
    }
    let mut out = vec![0.0; n * steps];
    for _ in 0..3 {
        batch.act(&actions, &mut out).unwrap();
        for i in 0..n {
            let mut o = vec![0.0; steps];
            singles[i].apply(&actions[i * 9..(i + 1) * 9]).unwrap();
            singles[i].drive(&mut o).unwrap();
            assert_eq!(&out[i * steps..(i + 1) * steps], &o[..], "robot {i}");
        }
    }
    let before = out.clone();
    let mut bad = actions.clone();
    bad[3 * 9 + 4] = f64::INFINITY;
    let e = batch.act(&bad, &mut out).unwrap_err().to_string();
    assert!(e.starts_with("env 3: action[4]"), "{e}");
    assert_eq!(out, before, "nothing was driven");
    // No robot moved on: the next step equals the singles' next step.
    batch.act(&actions, &mut out).unwrap();
    let mut o = vec![0.0; steps];
    singles[0].apply(&actions[..9]).unwrap();
    singles[0].drive(&mut o).unwrap();
    assert_eq!(&out[..steps], &o[..]);
    assert!(BatchEngine::new(singles[0].clone(), 0).is_err());
}

#[test]
fn a_stats_row_names_its_columns_and_starts_with_the_reward_terms() {
    assert_eq!(
        StepOutcome::STATS_NAMES[..NUM_REWARD_TERMS],
        REWARD_TERM_NAMES
    );
    let o = StepOutcome {
        terms: RewardTerms {
            velocity: 1.0,
            yaw: 2.0,
            energy: -0.5,
            stability: 0.25,
            fall: -4.0,
        },
        terminated: true,
        diverged: false,
        energy_j: 3.5,
        velocity: [0.1, -0.2, 0.3],
        distance_m: 1.5,
        cost_of_transport: 7.0,
        gait: 3,
    };
    let row = o.stats_row();
    let col = |name: &str| {
        let k = StepOutcome::STATS_NAMES.iter().position(|n| *n == name);
        row[k.expect("a column of that name")]
    };
    assert_eq!(col("reward"), 1.0 + 2.0 - 0.5 + 0.25 - 4.0);
    assert_eq!((col("terminated"), col("sim_diverged")), (1.0, 0.0));
    assert_eq!((col("velocity_y"), col("yaw_rate")), (-0.2, 0.3));
    assert_eq!((col("cost_of_transport"), col("gait")), (7.0, 3.0));
}
