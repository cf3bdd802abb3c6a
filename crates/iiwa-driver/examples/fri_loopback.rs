//! Simulated controller and FRI client in one process, 1 ms period, 3 s:
//! the flange draws a circle through the differential IK.
//!
//! ```text
//! cargo run --release -p iiwa-driver --example fri_loopback -- [--out DIR] [--period-ms P] [--duration-s D]
//! ```
//!
//! The client's control step runs one IK QP per cycle towards a moving
//! Cartesian target (a 5 cm circle in the y–z plane at 0.5 Hz, with its
//! velocity as feed-forward) and commands the result. Prints the tracking
//! error of the commanded pose (IK) and of the measured pose (IK plus the
//! simulated impedance lag), and the timing statistics (cycles, missed,
//! maximum jitter). `--out DIR` writes `fri_loopback.json` and
//! `fri_loopback_error.svg`.

use std::net::SocketAddr;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use iiwa_driver::fri::client::{ClientCommand, ClientSettings, ControlStep, FriClient};
use iiwa_driver::fri::codec::MonitoringSnapshot;
use iiwa_driver::fri::proto::SessionState;
use iiwa_driver::fri::sim::{SimController, SimSettings};
use iiwa_driver::ik::{ArmIkInput, ArmIkOutput, ArmTarget, DifferentialIk, IkSettings};
use iiwa_driver::kinematics::{ArmKinematics, EndFrame};
use iiwa_driver::JointVector;
use nalgebra::{Isometry3, Translation3, Vector3, Vector6};
use plotters::prelude::*;
use serde::Serialize;

const RADIUS: f64 = 0.05;
const OMEGA: f64 = std::f64::consts::PI; // 0.5 Hz

/// Circle tracking through the IK, one QP per answered cycle.
struct CircleTracker {
    arm: ArmKinematics,
    ik: DifferentialIk,
    dt: f64,
    t: f64,
    q: Option<JointVector>,
    velocity: JointVector,
    center: Option<Isometry3<f64>>,
    last_target: Option<Vector3<f64>>,
    /// (t, commanded-pose error m, measured-pose error m)
    samples: Vec<(f64, f64, f64)>,
    ik_failures: u64,
}

impl CircleTracker {
    fn target_at(&self, center: &Isometry3<f64>, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (s, c) = (OMEGA * t).sin_cos();
        let p = center.translation.vector + Vector3::new(0.0, RADIUS * s, RADIUS * (1.0 - c));
        let v = Vector3::new(0.0, RADIUS * OMEGA * c, RADIUS * OMEGA * s);
        (p, v)
    }
}

impl ControlStep for CircleTracker {
    fn on_monitor(&mut self, state: &MonitoringSnapshot) {
        if state.session_state != SessionState::CommandingActive {
            return;
        }
        if let (Some(target), Some(q)) = (self.last_target, self.q) {
            let cmd = self.arm.pose(&q, EndFrame::Flange).translation.vector;
            let meas = self
                .arm
                .pose(&state.measured_position, EndFrame::Flange)
                .translation
                .vector;
            self.samples
                .push((self.t, (cmd - target).norm(), (meas - target).norm()));
        }
    }

    fn command(&mut self, state: &MonitoringSnapshot, command: &mut ClientCommand) {
        let q = *self
            .q
            .get_or_insert(state.ipo_position.unwrap_or(state.measured_position));
        let center = *self
            .center
            .get_or_insert_with(|| self.arm.pose(&q, EndFrame::Flange));
        self.t += self.dt;
        let (p, v) = self.target_at(&center, self.t);
        let mut target = ArmTarget::pose(Isometry3::from_parts(
            Translation3::from(p),
            center.rotation,
        ));
        target.twist = Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0);
        let input = ArmIkInput {
            q,
            previous_velocity: self.velocity,
            rest: q,
            target,
        };
        let mut out = [ArmIkOutput::default()];
        match self.ik.solve_into(&[input], self.dt, &mut out) {
            Ok(report) if report.status.is_ok() => {
                self.q = Some(out[0].q_command);
                self.velocity = out[0].velocity;
            }
            _ => self.ik_failures += 1,
        }
        // The IK treats the target as the desired pose *now* and steps to where
        // it will be one cycle later; compare the command with that.
        self.last_target = Some(self.target_at(&center, self.t + self.dt).0);
        command.joint_position = self.q.unwrap_or(q);
    }
}

#[derive(Serialize)]
struct Report {
    period_ms: u32,
    duration_s: f64,
    cycles_sent: u64,
    answers: u64,
    missed_cycles: u64,
    timeouts: u64,
    sequence_errors: u64,
    late_answers: u64,
    states_reached: Vec<String>,
    max_arrival_jitter_ms: f64,
    mean_arrival_period_ms: f64,
    max_send_lateness_ms: f64,
    max_turnaround_ms: f64,
    mean_turnaround_ms: f64,
    rms_ik_error_mm: f64,
    max_ik_error_mm: f64,
    rms_measured_error_mm: f64,
    max_measured_error_mm: f64,
    ik_failures: u64,
    client_step_clamps: u64,
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

fn plot(path: &std::path::Path, samples: &[(f64, f64, f64)]) -> Result<()> {
    let root = SVGBackend::new(path, (800, 400)).into_drawing_area();
    root.fill(&WHITE)?;
    let t_max = samples.last().map_or(1.0, |s| s.0).max(1e-3);
    let e_max = samples.iter().map(|s| s.2.max(s.1)).fold(1e-6, f64::max) * 1e3 * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "flange tracking error (circle, r = 5 cm, 0.5 Hz)",
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_max, 0.0..e_max)?;
    chart
        .configure_mesh()
        .x_desc("time in COMMANDING_ACTIVE [s]")
        .y_desc("error [mm]")
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            samples.iter().map(|s| (s.0, s.1 * 1e3)),
            &BLUE,
        ))?
        .label("commanded (IK)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    chart
        .draw_series(LineSeries::new(
            samples.iter().map(|s| (s.0, s.2 * 1e3)),
            &RED,
        ))?
        .label("measured (IK + impedance lag)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    chart.configure_series_labels().border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}

fn main() -> Result<()> {
    let mut out_dir = None;
    let mut period_ms = 1u32;
    let mut duration_s = 3.0f64;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out_dir = Some(args.next().context("--out needs a directory")?),
            "--period-ms" => {
                period_ms = args.next().context("--period-ms needs a value")?.parse()?
            }
            "--duration-s" => {
                duration_s = args.next().context("--duration-s needs a value")?.parse()?
            }
            other => bail!("unknown argument `{other}`"),
        }
    }
    let mut client_settings = ClientSettings::default();
    client_settings.bind_addr = SocketAddr::from(([127, 0, 0, 1], 0));
    let mut client = FriClient::bind(client_settings)?;

    let mut sim_settings = SimSettings::default();
    sim_settings.client_addr = client.local_addr()?;
    sim_settings.bind_addr = SocketAddr::from(([127, 0, 0, 1], 0));
    sim_settings.period_ms = period_ms;
    sim_settings.duration_s = duration_s;
    sim_settings.session.lateness_cycles = 5;
    let mut sim = SimController::new(sim_settings)?;
    let sim_thread = std::thread::spawn(move || sim.run());

    let arm = ArmKinematics::iiwa14()?;
    let dt = f64::from(period_ms) * 1e-3;
    let mut app = CircleTracker {
        ik: DifferentialIk::new(vec![arm.clone()], IkSettings::default())?,
        arm,
        dt,
        t: 0.0,
        q: None,
        velocity: JointVector::zeros(),
        center: None,
        last_target: None,
        samples: Vec::with_capacity((duration_s / dt) as usize + 16),
        ik_failures: 0,
    };
    let stats = client.run(&mut app, Duration::from_secs_f64(duration_s + 5.0))?;
    let summary = sim_thread
        .join()
        .map_err(|_| anyhow::anyhow!("simulator thread panicked"))??;

    // Skip the first 0.2 s (start-up transient of the impedance model).
    let steady: Vec<_> = app.samples.iter().filter(|s| s.0 > 0.2).copied().collect();
    let report = Report {
        period_ms,
        duration_s,
        cycles_sent: summary.cycles_sent,
        answers: summary.answers_received,
        missed_cycles: stats.missed_cycles,
        timeouts: stats.timeouts,
        sequence_errors: summary.sequence_errors,
        late_answers: summary.late_answers,
        states_reached: summary.states_reached.clone(),
        max_arrival_jitter_ms: stats.arrival.jitter.max * 1e3,
        mean_arrival_period_ms: stats.arrival.period.mean * 1e3,
        max_send_lateness_ms: summary.send_lateness_s.max * 1e3,
        max_turnaround_ms: stats.turnaround.max * 1e3,
        mean_turnaround_ms: stats.turnaround.mean * 1e3,
        rms_ik_error_mm: rms(steady.iter().map(|s| s.1)) * 1e3,
        max_ik_error_mm: steady.iter().map(|s| s.1).fold(0.0, f64::max) * 1e3,
        rms_measured_error_mm: rms(steady.iter().map(|s| s.2)) * 1e3,
        max_measured_error_mm: steady.iter().map(|s| s.2).fold(0.0, f64::max) * 1e3,
        ik_failures: app.ik_failures,
        client_step_clamps: stats.step_clamped,
    };
    println!("fri_loopback: {} ms period, {} s", period_ms, duration_s);
    println!(
        "  states reached      {}",
        report.states_reached.join(" -> ")
    );
    println!(
        "  cycles sent {}, answers {}, missed {}, late answers {}, sequence errors {}",
        report.cycles_sent,
        report.answers,
        report.missed_cycles,
        report.late_answers,
        report.sequence_errors
    );
    println!(
        "  arrival period mean {:.4} ms, max jitter {:.3} ms; sim send lateness max {:.3} ms",
        report.mean_arrival_period_ms, report.max_arrival_jitter_ms, report.max_send_lateness_ms
    );
    println!(
        "  client turnaround (recv -> send incl. IK QP) mean {:.3} ms, max {:.3} ms",
        report.mean_turnaround_ms, report.max_turnaround_ms
    );
    println!(
        "  tracking error: IK (commanded) rms {:.3} mm, max {:.3} mm; measured rms {:.3} mm, max {:.3} mm",
        report.rms_ik_error_mm, report.max_ik_error_mm, report.rms_measured_error_mm, report.max_measured_error_mm
    );
    if let Some(dir) = out_dir {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir)?;
        std::fs::write(
            dir.join("fri_loopback.json"),
            serde_json::to_string_pretty(&report)?,
        )?;
        plot(&dir.join("fri_loopback_error.svg"), &steady)?;
        println!("  wrote {}", dir.display());
    }
    if !report
        .states_reached
        .iter()
        .any(|s| s == "COMMANDING_ACTIVE")
    {
        bail!("the session never reached COMMANDING_ACTIVE");
    }
    Ok(())
}
