//! Client against the simulated controller on 127.0.0.1 (ephemeral ports).
//!
//! The FRI period is 5 ms and answers may be 10 cycles late before the
//! controller drops out of commanding, so that the tests stay deterministic on
//! a loaded 2-core machine. Nothing here asserts timing.

use std::net::SocketAddr;
use std::thread;
use std::time::Duration;

use iiwa_driver::fri::client::{ClientCommand, ClientSettings, ControlStep, FriClient};
use iiwa_driver::fri::codec::MonitoringSnapshot;
use iiwa_driver::fri::proto::SessionState;
use iiwa_driver::fri::sim::{SimController, SimSettings, SimSummary};
use iiwa_driver::stiffness::{ImpedanceRequest, StiffnessClient};
use iiwa_driver::JointVector;

fn client() -> FriClient {
    let mut s = ClientSettings::default();
    s.bind_addr = SocketAddr::from(([127, 0, 0, 1], 0));
    s.receive_timeout_s = 0.05;
    FriClient::bind(s).unwrap()
}

fn sim_settings(client: SocketAddr, duration_s: f64) -> SimSettings {
    let mut s = SimSettings::default();
    s.client_addr = client;
    s.bind_addr = SocketAddr::from(([127, 0, 0, 1], 0));
    s.period_ms = 5;
    s.duration_s = duration_s;
    s.session.lateness_cycles = 10;
    s
}

fn spawn_sim(settings: SimSettings) -> thread::JoinHandle<SimSummary> {
    let mut sim = SimController::new(settings).unwrap();
    thread::spawn(move || sim.run().unwrap())
}

/// Commands `q0 + A sin(ω t)` on joint 4 from the first active cycle and
/// records how well the measured position follows.
struct JointSine {
    joint: usize,
    amplitude: f64,
    omega: f64,
    dt: f64,
    start: Option<JointVector>,
    t: f64,
    last_command: Option<f64>,
    max_error: f64,
    measured_min: f64,
    measured_max: f64,
    active_cycles: u64,
    stop_after_active: Option<u64>,
    transitions: Vec<(SessionState, SessionState)>,
}

impl JointSine {
    fn new(stop_after_active: Option<u64>) -> Self {
        Self {
            joint: 3,
            amplitude: 0.2,
            omega: std::f64::consts::PI,
            dt: 0.005,
            start: None,
            t: 0.0,
            last_command: None,
            max_error: 0.0,
            measured_min: f64::INFINITY,
            measured_max: f64::NEG_INFINITY,
            active_cycles: 0,
            stop_after_active,
            transitions: Vec::new(),
        }
    }
}

impl ControlStep for JointSine {
    fn on_state_change(&mut self, from: SessionState, to: SessionState) {
        self.transitions.push((from, to));
    }

    fn on_monitor(&mut self, state: &MonitoringSnapshot) {
        if state.session_state == SessionState::CommandingActive {
            // Skip the first 0.2 s of transient before judging tracking.
            if let (Some(c), true) = (self.last_command, self.t > 0.2) {
                let q = state.measured_position[self.joint];
                self.max_error = self.max_error.max((q - c).abs());
                self.measured_min = self.measured_min.min(q);
                self.measured_max = self.measured_max.max(q);
            }
        }
    }

    fn command(&mut self, state: &MonitoringSnapshot, command: &mut ClientCommand) {
        let q0 = *self
            .start
            .get_or_insert(state.ipo_position.unwrap_or(state.measured_position));
        self.t += self.dt;
        self.active_cycles += 1;
        let mut q = q0;
        q[self.joint] += self.amplitude * (self.omega * self.t).sin();
        self.last_command = Some(q[self.joint]);
        command.joint_position = q;
    }

    fn keep_running(&self) -> bool {
        self.stop_after_active
            .is_none_or(|n| self.active_cycles < n)
    }
}

#[test]
fn session_reaches_commanding_active_and_follows_a_joint_sine() {
    let mut client = client();
    let sim = spawn_sim(sim_settings(client.local_addr().unwrap(), 2.0));
    let mut app = JointSine::new(None);
    let stats = client.run(&mut app, Duration::from_secs(6)).unwrap();
    let summary = sim.join().unwrap();

    for state in [
        "MONITORING_WAIT",
        "MONITORING_READY",
        "COMMANDING_WAIT",
        "COMMANDING_ACTIVE",
        "IDLE",
    ] {
        assert!(
            summary.states_reached.iter().any(|s| s == state),
            "{state} not reached: {summary:?}"
        );
    }
    assert_eq!(summary.sequence_errors, 0);
    assert_eq!(summary.decode_errors, 0);
    assert_eq!(summary.limit_violations, 0);
    assert_eq!(stats.decode_errors, 0);
    assert!(summary.answers_received > 100);
    // Every answer the controller counted was sent; the last few may still be
    // in flight when it stops listening if this thread was descheduled.
    assert!(summary.answers_received <= stats.answered);
    assert!(summary.answers_received + 3 >= stats.answered);
    assert!(app
        .transitions
        .contains(&(SessionState::CommandingWait, SessionState::CommandingActive)));
    assert_eq!(client.session_state(), SessionState::Idle);

    // Tracking: joint impedance 2000 N·m/rad, ζ = 0.7, 1 kg·m² gives about
    // 0.02 rad of lag on a 0.2 rad, 0.5 Hz sine; allow 0.05 rad.
    assert!(app.max_error < 0.05, "max tracking error {}", app.max_error);
    assert!(app.measured_max - app.measured_min > 1.6 * app.amplitude * 0.8);
    let range = &summary.commanded_joint_range[3];
    assert!(range.max - range.min > 1.5 * app.amplitude);
    assert!(range.max - range.min <= 2.0 * app.amplitude + 1e-9);
}

#[test]
fn stopping_the_client_drops_the_controller_to_monitoring() {
    let mut client = client();
    let sim = spawn_sim(sim_settings(client.local_addr().unwrap(), 2.0));
    let mut app = JointSine::new(Some(60));
    client.run(&mut app, Duration::from_secs(6)).unwrap();
    drop(client);
    let summary = sim.join().unwrap();
    let active = summary
        .transitions
        .iter()
        .position(|t| t.to == "COMMANDING_ACTIVE")
        .expect("reached COMMANDING_ACTIVE");
    let last = summary
        .transitions
        .iter()
        .rev()
        .find(|t| t.to != "IDLE")
        .unwrap();
    assert!(summary
        .transitions
        .iter()
        .skip(active)
        .any(|t| t.from == "COMMANDING_ACTIVE" && t.to == "MONITORING_WAIT"));
    assert_eq!(last.to, "MONITORING_WAIT", "{:?}", summary.transitions);
    assert_eq!(summary.sequence_errors, 0);
}

/// Tries to jump joint 1 far past its limit.
struct Reckless;

impl ControlStep for Reckless {
    fn command(&mut self, _state: &MonitoringSnapshot, command: &mut ClientCommand) {
        command.joint_position[0] = 10.0;
    }
}

#[test]
fn client_limits_keep_the_controller_free_of_violations_and_stiffness_reaches_it() {
    let mut client = client();
    let mut settings = sim_settings(client.local_addr().unwrap(), 1.5);
    settings.stiffness_bind = Some(SocketAddr::from(([127, 0, 0, 1], 0)));
    let mut sim = SimController::new(settings).unwrap();
    let stiffness_addr = sim.stiffness_addr().unwrap().unwrap();
    let handle = thread::spawn(move || sim.run().unwrap());
    let mut channel =
        StiffnessClient::connect(stiffness_addr, Duration::from_millis(200), 10).unwrap();
    let ack = channel
        .send(&ImpedanceRequest::Joint {
            stiffness: [1500.0; 7],
            damping: [0.8; 7],
        })
        .unwrap();
    assert!(ack.accepted);
    let stats = client.run(&mut Reckless, Duration::from_secs(5)).unwrap();
    let summary = handle.join().unwrap();
    assert!(summary
        .states_reached
        .iter()
        .any(|s| s == "COMMANDING_ACTIVE"));
    assert!(stats.step_clamped > 0 || stats.position_clamped > 0);
    assert_eq!(summary.limit_violations, 0);
    assert_eq!(summary.impedance_updates, 1);
    let upper = iiwa_driver::kinematics::JointLimits::default().upper[0];
    assert!(summary.commanded_joint_range[0].max <= upper);
}

#[test]
fn fri_sim_binary_runs_a_session_and_prints_its_summary() {
    let mut client = client();
    let port = client.local_addr().unwrap().port();
    let json_path =
        std::env::temp_dir().join(format!("fri-sim-test-{}-{port}.json", std::process::id()));
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_fri-sim"))
        .args([
            "--client",
            &format!("127.0.0.1:{port}"),
            "--period-ms",
            "5",
            "--duration-s",
            "1.5",
        ])
        .args(["--lateness-cycles", "10", "--bind", "127.0.0.1:0", "--json"])
        .arg(&json_path)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut app = JointSine::new(None);
    client.run(&mut app, Duration::from_secs(6)).unwrap();
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success());
    let summary: SimSummary = serde_json::from_slice(&output.stdout).unwrap();
    let from_file: SimSummary =
        serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    let _ = std::fs::remove_file(&json_path);
    assert_eq!(summary, from_file);
    assert!(summary
        .states_reached
        .iter()
        .any(|s| s == "COMMANDING_ACTIVE"));
    assert_eq!(
        summary.states_reached.last().map(String::as_str),
        Some("IDLE")
    );
    assert_eq!(summary.sequence_errors, 0);
    assert_eq!(summary.decode_errors, 0);
    assert_eq!(summary.commanded_joint_range.len(), 7);
    // Bad arguments are refused with a usage message.
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_fri-sim"))
        .args(["--period-ms", "0", "--client", "127.0.0.1:1"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}
