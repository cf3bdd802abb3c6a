//! The simulated FRI controller: the robot's side of the wire.
//!
//! Every `period_ms` it sends one monitoring message to the client address,
//! encoded exactly as the vendor controller does (so any FRI client, including
//! the vendor SDK's example applications, can talk to it); it reads the
//! answers, judges connection quality from their age, runs the session state
//! machine ([`SessionSettings`]), integrates the [`RobotModel`] towards the
//! commanded joint positions, serves the stiffness channel if configured, and
//! after `duration_s` sends IDLE and returns a [`SimSummary`].

mod model;
mod session;

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

pub use model::{RobotModel, RobotModelParams};
use session::Session;
pub use session::SessionSettings;

use super::codec::{CommandDecoder, DatagramBuffer, MonitoringEncoder, MonitoringFrame};
use super::proto::{ClientCommandMode, ControlMode, SessionState, MAX_DATAGRAM_LEN};
use super::stats::RunningStats;
use crate::error::{DriverError, Result};
use crate::kinematics::{ArmKinematics, EndFrame};
use crate::stiffness::{ImpedanceRequest, StiffnessServer};
use crate::JointVector;

/// Settings of the simulated controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct SimSettings {
    /// Where the FRI client listens. Default `127.0.0.1:30200`.
    pub client_addr: SocketAddr,
    /// Local address to send from. Default `0.0.0.0:0` (ephemeral).
    pub bind_addr: SocketAddr,
    /// FRI `sendPeriod`, ms, 1–100. Default 5.
    pub period_ms: u32,
    /// `receiveMultiplier` (≥ 1). Default 1.
    pub receive_multiplier: u32,
    /// Session length before IDLE, s (> 0). Default 10.
    pub duration_s: f64,
    /// IDLE messages sent at the end. Default 5.
    pub idle_messages: u32,
    /// State machine timing.
    pub session: SessionSettings,
    /// The simulated robot.
    pub model: RobotModelParams,
    /// Client command mode of the simulated robot application. Default POSITION.
    pub client_command_mode: ClientCommandMode,
    /// Address for the stiffness channel server. Default `None` (no server).
    pub stiffness_bind: Option<SocketAddr>,
    /// A COMMANDING_ACTIVE step larger than `step_tolerance · v_max · period ·
    /// multiplier` counts as a limit violation. Default 1.05.
    pub step_tolerance: f64,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            client_addr: SocketAddr::from(([127, 0, 0, 1], super::client::DEFAULT_FRI_PORT)),
            bind_addr: SocketAddr::from(([0, 0, 0, 0], 0)),
            period_ms: 5,
            receive_multiplier: 1,
            duration_s: 10.0,
            idle_messages: 5,
            session: SessionSettings::default(),
            model: RobotModelParams::default(),
            client_command_mode: ClientCommandMode::Position,
            stiffness_bind: None,
            step_tolerance: 1.05,
        }
    }
}

impl SimSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// `InvalidSetting` naming the bad field.
    pub fn validate(&self) -> Result<()> {
        if !(1..=100).contains(&self.period_ms) {
            return Err(DriverError::setting("period_ms", "must be 1–100 ms"));
        }
        if self.receive_multiplier == 0 {
            return Err(DriverError::setting("receive_multiplier", "must be ≥ 1"));
        }
        if !(self.duration_s > 0.0 && self.duration_s.is_finite()) {
            return Err(DriverError::setting("duration_s", "must be positive"));
        }
        if !(self.step_tolerance >= 1.0 && self.step_tolerance.is_finite()) {
            return Err(DriverError::setting("step_tolerance", "must be ≥ 1"));
        }
        self.session.validate()?;
        self.model.validate()
    }
}

/// Range of one joint's commanded positions, rad.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointRange {
    /// Smallest commanded position.
    pub min: f64,
    /// Largest commanded position.
    pub max: f64,
}

/// One session state change.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateTransition {
    /// Index of the first message sent in the new state.
    pub cycle: u64,
    /// Previous state (FRI name).
    pub from: String,
    /// New state (FRI name).
    pub to: String,
}

/// What a simulated session did (printed as JSON by `fri-sim`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimSummary {
    /// States reached, in order of first arrival (FRI names).
    pub states_reached: Vec<String>,
    /// Every state change.
    pub transitions: Vec<StateTransition>,
    /// Monitoring messages sent (including the final IDLE ones).
    pub cycles_sent: u64,
    /// Valid command messages received.
    pub answers_received: u64,
    /// Answers whose own counter did not advance by one, or whose reflected
    /// counter was unknown, repeated or went backwards.
    pub sequence_errors: u64,
    /// Datagrams that failed to decode.
    pub decode_errors: u64,
    /// Answers older than the lateness allowance.
    pub late_answers: u64,
    /// COMMANDING_ACTIVE commands outside the joint limits or stepping too far.
    pub limit_violations: u64,
    /// Impedance settings applied from the stiffness channel.
    pub impedance_updates: u64,
    /// Stiffness-channel requests rejected.
    pub stiffness_rejected: u64,
    /// Range of the commanded joint trajectory per joint (empty if never commanded).
    pub commanded_joint_range: Vec<JointRange>,
    /// Largest |q − q_cmd| over COMMANDING_ACTIVE cycles, rad.
    pub max_tracking_error_rad: f64,
    /// How late each monitoring message left against its schedule, s.
    pub send_lateness_s: RunningStats,
    /// Joint positions at the end, rad.
    pub final_position: Vec<f64>,
    /// The period used, ms.
    pub period_ms: u32,
}

/// The simulated controller.
#[derive(Debug)]
pub struct SimController {
    settings: SimSettings,
    socket: UdpSocket,
    stiffness: Option<StiffnessServer>,
    robot: RobotModel,
    arm: ArmKinematics,
    session: Session,
    encoder: MonitoringEncoder,
    decoder: CommandDecoder,
    tx: Box<DatagramBuffer>,
    rx: Box<[u8; 2048]>,
    seq: u32,
    sent_any: bool,
    newest_reflected: Option<u32>,
    last_client_seq: Option<u32>,
    active_since_seq: Option<u32>,
    noted_state: Option<SessionState>,
    q_cmd: JointVector,
    tau_overlay: JointVector,
    summary: SimSummary,
}

impl SimController {
    /// Validates the settings and binds the sockets.
    ///
    /// # Errors
    /// `InvalidSetting`, or `Io` when binding fails.
    pub fn new(settings: SimSettings) -> Result<Self> {
        settings.validate()?;
        let socket = UdpSocket::bind(settings.bind_addr).map_err(|e| {
            DriverError::io("binding the controller socket", Some(settings.bind_addr), e)
        })?;
        socket
            .set_nonblocking(true)
            .map_err(|e| DriverError::io("making the controller socket non-blocking", None, e))?;
        let stiffness = settings
            .stiffness_bind
            .map(StiffnessServer::bind)
            .transpose()?;
        let arm = ArmKinematics::iiwa14()?;
        let robot = RobotModel::new(settings.model, arm.clone())?;
        let q_cmd = robot.q;
        Ok(Self {
            session: Session::new(settings.session, settings.receive_multiplier),
            summary: SimSummary {
                period_ms: settings.period_ms,
                ..SimSummary::default()
            },
            settings,
            socket,
            stiffness,
            robot,
            arm,
            encoder: MonitoringEncoder::new(),
            decoder: CommandDecoder::new(),
            tx: Box::new([0u8; MAX_DATAGRAM_LEN]),
            rx: Box::new([0u8; 2048]),
            seq: 0,
            sent_any: false,
            newest_reflected: None,
            last_client_seq: None,
            active_since_seq: None,
            noted_state: None,
            q_cmd,
            tau_overlay: JointVector::zeros(),
        })
    }

    /// The local address monitoring messages come from.
    ///
    /// # Errors
    /// `Io` if the OS cannot report it.
    pub fn local_addr(&self) -> Result<SocketAddr> {
        self.socket
            .local_addr()
            .map_err(|e| DriverError::io("reading the controller address", None, e))
    }

    /// The stiffness channel's address, when configured.
    ///
    /// # Errors
    /// `Io` if the OS cannot report it.
    pub fn stiffness_addr(&self) -> Result<Option<SocketAddr>> {
        self.stiffness
            .as_ref()
            .map(StiffnessServer::local_addr)
            .transpose()
    }

    /// Runs the whole session (blocking) and returns the summary.
    ///
    /// # Errors
    /// `Io` for socket failures, `Encode` if a message cannot be encoded.
    pub fn run(&mut self) -> Result<SimSummary> {
        self.run_until(None)
    }

    /// As [`Self::run`], ending early (with IDLE) when `stop` becomes true.
    ///
    /// # Errors
    /// As [`Self::run`].
    pub fn run_until(&mut self, stop: Option<&AtomicBool>) -> Result<SimSummary> {
        let period = Duration::from_millis(u64::from(self.settings.period_ms));
        let dt = period.as_secs_f64();
        let duration = Duration::from_secs_f64(self.settings.duration_s);
        let start = Instant::now();
        let mut k: u32 = 0;
        self.note_state(self.session.state);
        loop {
            let deadline = start + period * k;
            let now = Instant::now();
            if deadline > now {
                std::thread::sleep(deadline - now);
            }
            self.summary.send_lateness_s.push(
                Instant::now()
                    .saturating_duration_since(deadline)
                    .as_secs_f64(),
            );
            self.receive_answers(dt)?;
            self.poll_stiffness()?;
            if deadline - start >= duration || stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                break;
            }
            let age = self.newest_reflected.map(|r| self.seq.wrapping_sub(r));
            let quality = self.session.quality(age);
            let before = self.session.state;
            let state = self.session.advance(quality);
            if state != before {
                if state == SessionState::CommandingActive {
                    self.active_since_seq = Some(self.seq);
                } else {
                    self.active_since_seq = None;
                }
                self.note_state(state);
            }
            if state == SessionState::CommandingActive {
                let err = (self.robot.q - self.q_cmd).amax();
                self.summary.max_tracking_error_rad = self.summary.max_tracking_error_rad.max(err);
            }
            self.robot.step(&self.q_cmd, &self.tau_overlay, dt);
            self.send(state, quality)?;
            k = k.saturating_add(1);
        }
        self.note_state(SessionState::Idle);
        for i in 0..self.settings.idle_messages {
            let deadline = start + duration + period * i;
            let now = Instant::now();
            if deadline > now {
                std::thread::sleep(deadline - now);
            }
            self.receive_answers(dt)?;
            self.send(SessionState::Idle, super::proto::ConnectionQuality::Poor)?;
        }
        self.summary.final_position = self.robot.q.iter().copied().collect();
        self.summary.stiffness_rejected =
            self.stiffness.as_ref().map_or(0, StiffnessServer::rejected);
        Ok(self.summary.clone())
    }

    fn note_state(&mut self, state: SessionState) {
        if self.noted_state == Some(state) {
            return;
        }
        if let Some(prev) = self.noted_state {
            self.summary.transitions.push(StateTransition {
                cycle: self.summary.cycles_sent,
                from: prev.fri_name().to_string(),
                to: state.fri_name().to_string(),
            });
        }
        self.noted_state = Some(state);
        let name = state.fri_name().to_string();
        if !self.summary.states_reached.contains(&name) {
            self.summary.states_reached.push(name);
        }
    }

    fn poll_stiffness(&mut self) -> Result<()> {
        if let Some(server) = &mut self.stiffness {
            if let Some(req) = server.poll()? {
                if self.robot.set_impedance(req).is_ok() {
                    self.summary.impedance_updates += 1;
                }
            }
        }
        Ok(())
    }

    fn receive_answers(&mut self, dt: f64) -> Result<()> {
        loop {
            let n = match self.socket.recv_from(&mut self.rx[..]) {
                Ok((n, _)) => n,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(()),
                // A client that is not (yet) listening makes Linux report ICMP
                // "port unreachable" on the next receive; that is not our failure.
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => continue,
                Err(e) => return Err(DriverError::io("receiving a command message", None, e)),
            };
            let Ok(cmd) = self.decoder.decode(self.rx.get(..n).unwrap_or(&[])) else {
                self.summary.decode_errors += 1;
                continue;
            };
            self.summary.answers_received += 1;
            let last_sent = self.seq.wrapping_sub(1);
            if let Some(prev) = self.last_client_seq {
                if cmd.sequence_counter != prev.wrapping_add(1) {
                    self.summary.sequence_errors += 1;
                }
            }
            self.last_client_seq = Some(cmd.sequence_counter);
            let reflected = cmd.reflected_sequence_counter;
            let age_now = last_sent.wrapping_sub(reflected);
            let unknown = !self.sent_any || age_now > u32::MAX / 2;
            let not_newer = self.newest_reflected.is_some_and(|r| {
                reflected.wrapping_sub(r) == 0 || reflected.wrapping_sub(r) > u32::MAX / 2
            });
            if unknown || not_newer {
                self.summary.sequence_errors += 1;
                continue;
            }
            self.newest_reflected = Some(reflected);
            if self.session.is_late(age_now.saturating_add(1)) {
                self.summary.late_answers += 1;
            }
            let applies = self.session.state == SessionState::CommandingActive
                && self
                    .active_since_seq
                    .is_some_and(|s| reflected.wrapping_sub(s) < u32::MAX / 2);
            if applies {
                self.apply_command(cmd.joint_position, cmd.wrench, cmd.torque, dt);
            }
        }
    }

    fn apply_command(
        &mut self,
        q: Option<JointVector>,
        wrench: Option<nalgebra::Vector6<f64>>,
        torque: Option<JointVector>,
        dt: f64,
    ) {
        if let Some(q) = q {
            let limits = *self.arm.limits();
            let step_dt = dt * f64::from(self.settings.receive_multiplier);
            let mut violation = false;
            let mut next = q;
            for i in 0..7 {
                if q[i] < limits.lower[i] || q[i] > limits.upper[i] {
                    violation = true;
                    next[i] = q[i].clamp(limits.lower[i], limits.upper[i]);
                }
                let max_step =
                    self.settings.step_tolerance * limits.max_velocity[i] * step_dt + 1e-9;
                let step = next[i] - self.q_cmd[i];
                if step.abs() > max_step {
                    violation = true;
                    next[i] = self.q_cmd[i] + step.clamp(-max_step, max_step);
                }
            }
            self.summary.limit_violations += u64::from(violation);
            self.q_cmd = next;
            let range = &mut self.summary.commanded_joint_range;
            if range.is_empty() {
                range.extend(next.iter().map(|&v| JointRange { min: v, max: v }));
            }
            for (r, &v) in range.iter_mut().zip(next.iter()) {
                r.min = r.min.min(v);
                r.max = r.max.max(v);
            }
        }
        self.tau_overlay = match self.settings.client_command_mode {
            ClientCommandMode::Wrench => wrench
                .map(|w| {
                    self.arm
                        .pose_jacobian(&self.robot.q, EndFrame::Flange)
                        .jacobian
                        .transpose()
                        * w
                })
                .unwrap_or_else(JointVector::zeros),
            ClientCommandMode::Torque => torque.unwrap_or_else(JointVector::zeros),
            _ => JointVector::zeros(),
        };
    }

    fn send(
        &mut self,
        state: SessionState,
        quality: super::proto::ConnectionQuality,
    ) -> Result<()> {
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        let control_mode = match self.robot.impedance() {
            ImpedanceRequest::Joint { .. } => ControlMode::JointImpedanceControlMode,
            ImpedanceRequest::Cartesian { .. } => ControlMode::CartesianImpedanceControlMode,
        };
        let frame = MonitoringFrame {
            sequence_counter: self.seq,
            reflected_sequence_counter: self.last_client_seq.unwrap_or(0),
            session_state: state,
            quality,
            send_period_ms: self.settings.period_ms,
            receive_multiplier: self.settings.receive_multiplier,
            measured_position: self.robot.q,
            measured_torque: self.robot.tau + self.robot.external_torque(),
            commanded_position: self.q_cmd,
            commanded_torque: self.robot.tau,
            external_torque: *self.robot.external_torque(),
            ipo_position: self.q_cmd,
            client_command_mode: self.settings.client_command_mode,
            control_mode,
            tracking_performance: 1.0,
            timestamp: (
                u32::try_from(now.as_secs()).unwrap_or(u32::MAX),
                now.subsec_nanos(),
            ),
        };
        let len = self.encoder.encode(&frame, &mut self.tx)?;
        match self
            .socket
            .send_to(self.tx.get(..len).unwrap_or(&[]), self.settings.client_addr)
        {
            Ok(_) => {}
            // No client yet: keep sending, as the real controller does.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => {}
            Err(e) => {
                return Err(DriverError::io(
                    "sending a monitoring message",
                    Some(self.settings.client_addr),
                    e,
                ))
            }
        }
        self.seq = self.seq.wrapping_add(1);
        self.sent_any = true;
        self.summary.cycles_sent += 1;
        Ok(())
    }
}
