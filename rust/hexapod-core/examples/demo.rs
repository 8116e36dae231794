//! The core demo (the project's main job until the simulation exists):
//!
//! 1. Fig. 10 of the paper through the whole controller: rice → tripod at t = 4.1 s, 1 Hz,
//!    40 mm steps 25 mm high; writes `OUT/gait_transition.csv` (CPG outputs, phase rates,
//!    D_i, foot targets, swing flags, servo goals) and `OUT/gait_transition.svg`.
//! 2. The transition table of the CPG for all 12 ordered gait pairs at 0.5, 1, 2 and 3 Hz,
//!    modified network and the traditional one at λ = 15 and 5: `OUT/transitions.md`.
//!
//! `cargo run --release -p hexapod-core --example demo -- OUT`

use hexapod_core::analysis::{measure_switch, measure_transition};
use hexapod_core::controller::{Command, Controller, TickOutput};
use hexapod_core::cpg::{CpgNetwork, CpgParams, Variant};
use hexapod_core::gait::{Gait, GaitKind};
use hexapod_core::{Error, Result, NUM_LEGS};
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |e| Error::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn main() -> std::process::ExitCode {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "out".into()));
    match run(&out) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("demo: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).map_err(io(out))?;
    let samples = transition_through_controller(out)?;
    write_svg(&out.join("gait_transition.svg"), &samples)?;
    transition_table(&out.join("transitions.md"))?;
    println!(
        "wrote {}/gait_transition.csv, gait_transition.svg, transitions.md",
        out.display()
    );
    Ok(())
}

struct Sample {
    t: f64,
    r: [f64; NUM_LEGS],
    swing: [bool; NUM_LEGS],
}

fn transition_through_controller(out: &Path) -> Result<Vec<Sample>> {
    let mut c = Controller::paper()?;
    let walk = |gait| Command {
        gait,
        step_size_m: [0.04; NUM_LEGS],
        step_height_m: [0.025; NUM_LEGS],
        frequency_hz: 1.0,
        ..Command::default()
    };
    c.set_command(&walk(Gait::rice()))?;
    let dt = 0.005;
    let mut o = TickOutput::default();
    let mut csv = String::from("t_s,gait");
    for i in 1..=6 {
        write!(
            csv,
            ",r{i},rate{i},D{i},foot{i}_x,foot{i}_y,foot{i}_z,swing{i}"
        )
        .ok();
    }
    for k in 1..=18 {
        write!(csv, ",goal{k},speed{k}").ok();
    }
    csv.push('\n');
    let mut samples = Vec::new();
    for k in 0..(8.0 / dt) as usize {
        if (k as f64 * dt - 4.1).abs() < 1e-9 {
            c.set_command(&walk(Gait::tripod()))?;
        }
        c.tick(dt, &mut o)?;
        let cpg = c.cpg();
        let r = cpg.output();
        write!(csv, "{:.3},{}", o.time_s, cpg.gait().name()).ok();
        for i in 0..NUM_LEGS {
            let p = o.foot_positions_m[i];
            write!(
                csv,
                ",{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{}",
                r[i],
                cpg.phase_rate()[i],
                cpg.coupling_term()[i],
                p.x,
                p.y,
                p.z,
                u8::from(o.swing[i])
            )
            .ok();
        }
        for g in &o.servo_goals {
            write!(csv, ",{},{}", g.position, g.speed).ok();
        }
        csv.push('\n');
        samples.push(Sample {
            t: o.time_s,
            r,
            swing: o.swing,
        });
    }
    let path = out.join("gait_transition.csv");
    std::fs::write(&path, csv).map_err(io(&path))?;
    Ok(samples)
}

fn write_svg(path: &Path, samples: &[Sample]) -> Result<()> {
    let (w, h, lane) = (1000.0, 640.0, 90.0);
    let colors = [
        "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
    ];
    let t_max = samples.last().map_or(1.0, |s| s.t);
    let x = |t: f64| 60.0 + (w - 80.0) * t / t_max;
    let mut svg = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' fill='white'/>\n<text x='60' y='20' font-size='15'>CPG outputs r_i through the controller: rice → tripod at t = 4.1 s (1 Hz, Fig. 10); bars: swing</text>\n"
    );
    for i in 0..NUM_LEGS {
        let y0 = 50.0 + lane * i as f64 + lane / 2.0;
        let amp = samples.iter().map(|s| s.r[i].abs()).fold(1e-9, f64::max);
        let mut pts = String::new();
        for s in samples.iter().step_by(2) {
            write!(pts, "{:.1},{:.1} ", x(s.t), y0 - 0.35 * lane * s.r[i] / amp).ok();
        }
        writeln!(svg, "<text x='8' y='{:.0}'>leg {}</text>", y0 + 4.0, i + 1).ok();
        writeln!(
            svg,
            "<polyline fill='none' stroke='{}' stroke-width='1.5' points='{pts}'/>",
            colors[i]
        )
        .ok();
        let mut start = None;
        for s in samples {
            match (s.swing[i], start) {
                (true, None) => start = Some(s.t),
                (false, Some(t0)) => {
                    writeln!(svg, "<rect x='{:.1}' y='{:.1}' width='{:.1}' height='4' fill='{}' opacity='0.6'/>", x(t0), y0 + 0.42 * lane, x(s.t) - x(t0), colors[i]).ok();
                    start = None;
                }
                _ => {}
            }
        }
    }
    let xs = x(4.1);
    writeln!(
        svg,
        "<line x1='{xs:.1}' y1='30' x2='{xs:.1}' y2='{}' stroke='black' stroke-dasharray='4'/>",
        h - 40.0
    )
    .ok();
    for t in 0..=8 {
        writeln!(
            svg,
            "<text x='{:.1}' y='{}'>{t} s</text>",
            x(f64::from(t)) - 8.0,
            h - 15.0
        )
        .ok();
    }
    svg.push_str("</svg>\n");
    std::fs::write(path, svg).map_err(io(path))
}

fn transition_table(path: &Path) -> Result<()> {
    let mut md = String::from(
        "# Gait transitions of the CPG network\n\n\
         Transition time: from the switch until every pairwise phase error stays below 0.05 rad.\n\
         Bound: the time-optimal limit max_i |needed shift_i| / (πν). Rates in units of πν\n\
         (the paper's claim: inside (1, 3)). Invalid: extrema of r_i not at c ± a.\n\
         Traditional runs start 1 mrad × leg index off the exact gait (see `cpg::tests`).\n\n",
    );
    let variants = [
        ("modified (paper, α = 15)", CpgParams::default(), false),
        (
            "leader-locked (this project's variant, κ = 80; not the paper's)",
            CpgParams {
                variant: Variant::LeaderLocked,
                ..CpgParams::default()
            },
            false,
        ),
        (
            "traditional λ = 15",
            CpgParams {
                variant: Variant::Traditional,
                ..CpgParams::default()
            },
            true,
        ),
        (
            "traditional λ = 5",
            CpgParams {
                variant: Variant::Traditional,
                coupling: 5.0,
                ..CpgParams::default()
            },
            true,
        ),
    ];
    for (name, params, perturb) in variants {
        writeln!(md, "## {name}\n\n| ν [Hz] | from → to | time [s] | periods | / bound | min rate | max rate | invalid |\n|---|---|---|---|---|---|---|---|").ok();
        for nu in [0.5, 1.0, 2.0, 3.0] {
            for from in GaitKind::BUILT_IN {
                for to in GaitKind::BUILT_IN {
                    if from == to {
                        continue;
                    }
                    let (g0, g1) = (gait(from)?, gait(to)?);
                    let s = if perturb {
                        let mut net = CpgNetwork::new(params, g0, nu)?;
                        let mut p = *g0.phases();
                        for (k, x) in p.iter_mut().enumerate() {
                            *x += 1e-3 * k as f64;
                        }
                        net.set_phases(p)?;
                        measure_switch(net, g1, 8.0, 1e-3)?
                    } else {
                        measure_transition(params, g0, g1, nu, 8.0, 1e-3)?
                    };
                    writeln!(
                        md,
                        "| {nu} | {} → {} | {:.3} | {:.2} | {:.2} | {:.2} | {:.2} | {} |",
                        g0.name(),
                        g1.name(),
                        s.settle_s,
                        s.settle_s * nu,
                        s.settle_s / s.bound_s,
                        s.min_rate / (PI * nu),
                        s.max_rate / (PI * nu),
                        s.invalid_turning_points
                    )
                    .ok();
                }
            }
        }
        md.push('\n');
    }
    std::fs::write(path, md).map_err(io(path))
}

fn gait(kind: GaitKind) -> Result<Gait> {
    Gait::built_in(kind).ok_or(Error::InvalidGait {
        reason: "not a built-in gait".into(),
    })
}
