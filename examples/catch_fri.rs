//! # Catch through FRI
//!
//! The `catch` example with the joint commands going over UDP: two `iiwa_driver` FRI
//! clients on loopback, each against its own simulated controller (`SimController`, the
//! code behind the `fri-sim` binary) running in a thread. Every control tick sends both
//! arms' joint commands and waits for the controllers' next monitoring messages; the
//! world's pads follow the forward kinematics of the joint positions the controllers
//! *report* (their joint-impedance model lags the commands).
//!
//! ```text
//! cargo run --release --example catch_fri -- [--scenario conveyor|swing|tumble|flying]
//!     [--planner aware|agnostic] [--seed N] [--period-ms P] [--no-feedforward] [--out DIR]
//! ```
//! Defaults: `swing`, `aware`, seed 1, FRI period 2 ms (= the control period),
//! `target/figures/catch_fri`. Writes `catch.json` and `commands.json`.
//!
//! The world runs on simulated time while the controllers run on wall-clock time, so
//! the planner runs on its own thread (`SystemSettings::background_planning`): a tick
//! never waits for a plan, and each plan takes effect on the tick it arrives. The FRI
//! sessions start on the first tick, after the system's stored initial guess. The
//! commands carry a feed-forward through the controllers' joint-impedance model (see
//! `Feedforward`; `--no-feedforward` sends the IK's joints as they are). The printed
//! counters show missed FRI cycles and the limiter's step clamps.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::thread::JoinHandle;

use anyhow::{anyhow, bail, Result};
use iiwa_driver::fri::client::{
    ClientCommand, ClientSettings, ControlStep, CycleOutcome, FriClient,
};
use iiwa_driver::fri::codec::MonitoringSnapshot;
use iiwa_driver::fri::proto::SessionState;
use iiwa_driver::fri::sim::{RobotModelParams, SimController, SimSettings, SimSummary};
use iiwa_driver::stiffness::ImpedanceRequest;
use iiwa_driver::JointVector;
use impact_catching::pipeline::{
    CatchingSystem, ControlSettings, DualArmController, JointLink, PipelineError, SystemSettings,
};
use impact_catching::planner::PlannerVariant;
use impact_catching::scenario::Scenario;

/// Relays one arm's command and remembers what the controller reports.
struct Relay {
    command: JointVector,
    measured: JointVector,
    state: SessionState,
}

impl ControlStep for Relay {
    fn on_monitor(&mut self, state: &MonitoringSnapshot) {
        self.measured = state.measured_position;
        self.state = state.session_state;
    }

    fn command(&mut self, _state: &MonitoringSnapshot, command: &mut ClientCommand) {
        command.joint_position = self.command;
    }
}

struct FriArm {
    client: FriClient,
    relay: Relay,
    _sim: JoinHandle<iiwa_driver::Result<SimSummary>>,
}

/// Two FRI sessions; a tick answers one monitoring message of each. The sessions
/// start on the first tick, so that what the system does before the run (its stored
/// initial guess) does not keep the controllers waiting.
struct FriLink {
    /// The last two commands before feed-forward (arm 0, arm 1), for its rates.
    history: Option<[[JointVector; 2]; 2]>,
    feedforward: Option<Feedforward>,
    start: [JointVector; 2],
    period_ms: u32,
    session_s: f64,
    arms: Option<[FriArm; 2]>,
    timeouts: u64,
}

/// Inverts the controllers' joint-impedance model, `I q̈ = K (q_cmd − q) − (D + b) q̇`,
/// so that the joints track the desired `q(t)` instead of lagging it by about
/// `(D + b)/K` (44 ms at the default 2000 N·m/rad, ζ = 0.7, I = 2 kg·m²):
/// `q_cmd = q + ((D + b) q̇ + I q̈)/K`, the rates by finite differences of the desired
/// joints over the control period. The joint-space twin of the pads' impedance
/// feed-forward `(m ẍ + D ẋ)/K`.
struct Feedforward {
    period_s: f64,
    /// Per joint `(D + b)/K` (s) and `I/K` (s²).
    velocity_gain: JointVector,
    acceleration_gain: JointVector,
}

impl Feedforward {
    fn new(model: &RobotModelParams, period_s: f64) -> Option<Self> {
        let ImpedanceRequest::Joint { stiffness, damping } = &model.impedance else {
            return None;
        };
        let velocity_gain = JointVector::from_fn(|i, _| {
            let d = 2.0 * damping[i] * (stiffness[i] * model.inertia[i]).sqrt();
            (d + model.viscous_friction[i]) / stiffness[i]
        });
        let acceleration_gain = JointVector::from_fn(|i, _| model.inertia[i] / stiffness[i]);
        Some(Self {
            period_s,
            velocity_gain,
            acceleration_gain,
        })
    }

    fn command(
        &self,
        q: &JointVector,
        previous: &JointVector,
        before: &JointVector,
    ) -> JointVector {
        let h = self.period_s;
        let velocity = (q - previous) / h;
        let acceleration = (q - 2.0 * previous + before) / (h * h);
        q + self.velocity_gain.component_mul(&velocity)
            + self.acceleration_gain.component_mul(&acceleration)
    }
}

fn fri_error(reason: impl Into<String>) -> PipelineError {
    PipelineError::InvalidInput {
        name: "FRI",
        reason: reason.into(),
    }
}

impl FriLink {
    /// The running sessions, started (and brought to COMMANDING_ACTIVE holding the
    /// start posture) on first use.
    fn arms(&mut self) -> Result<&mut [FriArm; 2], PipelineError> {
        if self.arms.is_none() {
            let driver = |e: anyhow::Error| fri_error(e.to_string());
            let mut arms = [
                FriArm::start(self.start[0], self.period_ms, self.session_s).map_err(driver)?,
                FriArm::start(self.start[1], self.period_ms, self.session_s).map_err(driver)?,
            ];
            for arm in &mut arms {
                if !arm.answer_active()? {
                    return Err(fri_error("a session never reached COMMANDING_ACTIVE"));
                }
            }
            self.arms = Some(arms);
        }
        self.arms.as_mut().ok_or_else(|| fri_error("no sessions"))
    }
}

impl FriArm {
    fn start(q0: JointVector, period_ms: u32, duration_s: f64) -> Result<Self> {
        let mut settings = ClientSettings::default();
        settings.bind_addr = SocketAddr::from(([127, 0, 0, 1], 0));
        let client = FriClient::bind(settings)?;
        let mut sim_settings = SimSettings::default();
        sim_settings.client_addr = client.local_addr()?;
        sim_settings.bind_addr = SocketAddr::from(([127, 0, 0, 1], 0));
        sim_settings.period_ms = period_ms;
        sim_settings.duration_s = duration_s;
        sim_settings.session.lateness_cycles = 50;
        sim_settings.model.initial_position = q0;
        let mut sim = SimController::new(sim_settings)?;
        Ok(Self {
            client,
            relay: Relay {
                command: q0,
                measured: q0,
                state: SessionState::Idle,
            },
            _sim: std::thread::spawn(move || sim.run()),
        })
    }

    /// Steps until one COMMANDING_ACTIVE message is answered (or the session ended).
    fn answer_active(&mut self) -> Result<bool, PipelineError> {
        for _ in 0..10_000 {
            match self.client.step(&mut self.relay) {
                Ok(CycleOutcome::Answered {
                    state: SessionState::CommandingActive,
                    ..
                }) => return Ok(true),
                Ok(CycleOutcome::Timeout) => return Ok(false),
                Ok(_) => {}
                Err(e) => return Err(PipelineError::Driver(e)),
            }
        }
        Ok(false)
    }
}

impl JointLink for FriLink {
    fn exchange(
        &mut self,
        _t: f64,
        commands: &[JointVector; 2],
    ) -> Result<[JointVector; 2], PipelineError> {
        let mut timeouts = 0;
        let sent = match (&self.feedforward, &self.history) {
            (Some(ff), Some([previous, before])) => {
                [0, 1].map(|k| ff.command(&commands[k], &previous[k], &before[k]))
            }
            _ => *commands,
        };
        self.history = Some(match self.history {
            Some([previous, _]) => [*commands, previous],
            None => [*commands, *commands],
        });
        let arms = self.arms()?;
        for (arm, q) in arms.iter_mut().zip(&sent) {
            arm.relay.command = *q;
            if !arm.answer_active()? {
                timeouts += 1;
            }
        }
        let measured = [arms[0].relay.measured, arms[1].relay.measured];
        self.timeouts += timeouts;
        Ok(measured)
    }
}

/// What `--help` prints.
const USAGE: &str = "usage: cargo run --release --example catch_fri -- [--scenario conveyor|swing|tumble|flying]\n    [--planner aware|agnostic] [--seed N] [--period-ms P] [--no-feedforward] [--out DIR]\ndefaults: swing, aware, seed 1, FRI period 2 ms, out target/figures/catch_fri";

fn main() -> Result<()> {
    let mut scenario = Scenario::Swing;
    let mut planner = PlannerVariant::Aware;
    let mut seed = 1u64;
    let mut period_ms = 2u32;
    let mut feedforward = true;
    let mut out = PathBuf::from("target/figures/catch_fri");
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| anyhow!("{flag} needs a value"));
        match flag.as_str() {
            "--scenario" => scenario = value()?.parse().map_err(|e| anyhow!("{e:?}"))?,
            "--planner" => {
                planner = match value()?.as_str() {
                    "aware" => PlannerVariant::Aware,
                    "agnostic" => PlannerVariant::Agnostic,
                    other => bail!("--planner must be aware or agnostic, got {other}"),
                }
            }
            "--seed" => seed = value()?.parse()?,
            "--period-ms" => period_ms = value()?.parse()?,
            "--no-feedforward" => feedforward = false,
            "--out" => out = value()?.into(),
            "-h" | "--help" => {
                println!("{USAGE}");
                std::process::exit(0);
            }
            other => bail!("unknown argument {other} (see --help)"),
        }
    }
    if !(1..=5).contains(&period_ms) {
        bail!("--period-ms must be 1-5");
    }
    let setup = scenario.nominal();
    let mut settings = SystemSettings::default();
    settings.control.dt_s = f64::from(period_ms) * 1e-3;
    // The controllers start where the system's IK puts the pads.
    let mut layout = settings.layout.clone();
    layout.pad_start = setup.init.pads.map(|p| p.position);
    let start = DualArmController::new(&layout, ControlSettings::default())?.joints();
    let session_s = setup.duration_s + 30.0;
    let link = FriLink {
        history: None,
        feedforward: if feedforward {
            Feedforward::new(&RobotModelParams::default(), f64::from(period_ms) * 1e-3)
        } else {
            None
        },
        start,
        period_ms,
        session_s,
        arms: None,
        timeouts: 0,
    };
    // The FRI loop must never wait for a plan.
    settings.background_planning = true;
    let system = CatchingSystem::with_link(&setup, planner, seed, settings, link)?;
    let (run, link) = system.run_with_link()?;
    let r = &run.report;
    println!(
        "catch_fri: scenario {}, planner {}, FRI period {period_ms} ms",
        r.scenario, r.planner
    );
    println!(
        "  outcome: {}  peak forces {:.1} / {:.1} N, contact speed {:.2} m/s, final speed {:.3} m/s",
        if r.caught { "CAUGHT" } else { "missed" },
        r.peak_force_n[0],
        r.peak_force_n[1],
        r.contact_speed_m_s,
        r.final_speed_m_s
    );
    if let Some(failure) = &run.outcome.failure {
        println!("  failure: {failure:?}");
    }
    println!(
        "  first plan {:.2} ms, re-plans {} (median {:.2} ms), max joint-velocity ratio {:.3}",
        r.timing_ms.first_plan_total, r.replans, r.replan_ms_median, r.max_joint_velocity_ratio
    );
    for (k, arm) in link.arms.iter().flatten().enumerate() {
        let s = arm.client.stats();
        println!(
            "  arm {k}: answered {}, missed cycles {}, timeouts {}, step clamps {}",
            s.answered, s.missed_cycles, s.timeouts, s.step_clamped
        );
    }
    println!("  link timeouts {}", link.timeouts);
    std::fs::create_dir_all(&out)?;
    std::fs::write(out.join("catch.json"), r.to_json()?)?;
    run.commands()?.write(out.join("commands.json"))?;
    println!("  wrote catch.json and commands.json to {}", out.display());
    // The controller threads end with the process.
    Ok(())
}
