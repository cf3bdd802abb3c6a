//! The FRI client: the PC side of the wire.
//!
//! Per datagram (vendor SDK semantics): decode and validate → track the
//! session state (notify the application on a change) → count towards
//! `receiveMultiplier` → compute the command (echo in MONITORING_*, echo the
//! interpolator position in COMMANDING_WAIT, the application's limited command
//! in COMMANDING_ACTIVE, nothing in IDLE) → encode and send with the own
//! sequence counter and the reflected one.
//!
//! The cycle path does not allocate: buffers and scratch messages are reused,
//! snapshots are `Copy`. Only the error path (a rejected datagram) allocates.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use nalgebra::Vector6;
use serde::{Deserialize, Serialize};

use super::codec::{
    CommandEncoder, CommandFrame, DatagramBuffer, MonitoringDecoder, MonitoringSnapshot,
};
use super::limiter::{CommandLimiter, LimitReport};
use super::proto::{ClientCommandMode, ConnectionQuality, SessionState, MAX_DATAGRAM_LEN};
use super::stats::{PeriodStats, RunningStats};
use crate::error::{DriverError, Result};
use crate::JointVector;

/// Default UDP port of an FRI client.
pub const DEFAULT_FRI_PORT: u16 = 30200;

/// Client settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ClientSettings {
    /// Local address to bind. Default `0.0.0.0:30200` (all interfaces).
    pub bind_addr: SocketAddr,
    /// Where to send answers. Default `None`: to the sender of each monitoring message.
    pub controller_addr: Option<SocketAddr>,
    /// How long one [`FriClient::step`] waits for a datagram, s. Default 0.1 s.
    pub receive_timeout_s: f64,
    /// Cycle time assumed when a message carries no `sendPeriod`, s. Default 0.001 s
    /// (the smallest FRI period, hence the smallest allowed step).
    pub fallback_period_s: f64,
    /// Limits applied to every COMMANDING_ACTIVE command.
    pub limiter: CommandLimiter,
    /// [`FriClient::run`] returns when the session goes to IDLE after having
    /// been in another state, like the vendor example applications. Default true.
    pub stop_on_idle: bool,
}

impl Default for ClientSettings {
    fn default() -> Self {
        Self {
            bind_addr: SocketAddr::from(([0, 0, 0, 0], DEFAULT_FRI_PORT)),
            controller_addr: None,
            receive_timeout_s: 0.1,
            fallback_period_s: 0.001,
            limiter: CommandLimiter::default(),
            stop_on_idle: true,
        }
    }
}

impl ClientSettings {
    /// Checks timeouts, periods and the limiter.
    ///
    /// # Errors
    /// `InvalidSetting` naming the bad field.
    pub fn validate(&self) -> Result<()> {
        if !(self.receive_timeout_s > 0.0 && self.receive_timeout_s.is_finite()) {
            return Err(DriverError::setting(
                "receive_timeout_s",
                "must be positive",
            ));
        }
        if !(self.fallback_period_s > 0.0 && self.fallback_period_s <= 0.1) {
            return Err(DriverError::setting(
                "fallback_period_s",
                "must be in (0, 0.1] s",
            ));
        }
        self.limiter.validate()
    }
}

/// The application's command for one COMMANDING_ACTIVE cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClientCommand {
    /// Joint position command, rad. Pre-filled with the previous command.
    pub joint_position: JointVector,
    /// Wrench overlay (N, N·m), sent only when the robot application runs
    /// in client command mode WRENCH. Pre-filled with `None`.
    pub wrench: Option<Vector6<f64>>,
    /// Joint torque overlay (N·m), sent only in client command mode TORQUE.
    /// Pre-filled with `None`.
    pub torque: Option<JointVector>,
}

/// The application's control step, called by the client.
pub trait ControlStep {
    /// The session state changed from `from` to `to`.
    fn on_state_change(&mut self, _from: SessionState, _to: SessionState) {}
    /// Every valid monitoring message (before any command is computed).
    fn on_monitor(&mut self, _state: &MonitoringSnapshot) {}
    /// Fill `command` for a COMMANDING_ACTIVE answer. It is limited before sending.
    fn command(&mut self, state: &MonitoringSnapshot, command: &mut ClientCommand);
    /// Return false to make [`FriClient::run`] stop. Default: always true.
    fn keep_running(&self) -> bool {
        true
    }
}

/// What one [`FriClient::step`] did.
#[derive(Debug)]
pub enum CycleOutcome {
    /// A command message was sent.
    Answered {
        /// Session state of the answered message.
        state: SessionState,
        /// What the limiter changed (clean outside COMMANDING_ACTIVE).
        limits: LimitReport,
    },
    /// A valid message that is not answered (receiveMultiplier or IDLE).
    NotAnswered {
        /// Session state of the message.
        state: SessionState,
    },
    /// No datagram within the receive timeout.
    Timeout,
    /// An invalid datagram, not answered.
    Rejected(DriverError),
}

/// Counters and timing of a client.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ClientStats {
    /// Valid monitoring messages received.
    pub received: u64,
    /// Command messages sent.
    pub answered: u64,
    /// Datagrams rejected by the decoder.
    pub decode_errors: u64,
    /// Receive timeouts.
    pub timeouts: u64,
    /// Monitoring messages missed, from gaps in the controller's sequence counter.
    pub missed_cycles: u64,
    /// Commands with at least one joint clamped to its position range.
    pub position_clamped: u64,
    /// Commands with at least one joint clamped to its step limit.
    pub step_clamped: u64,
    /// Commands refused (previous command held).
    pub refused: u64,
    /// Overlays the application set but the robot's client command mode did not allow.
    pub overlays_ignored: u64,
    /// Session state changes seen.
    pub state_changes: u64,
    /// Messages per connection quality: POOR, FAIR, GOOD, EXCELLENT.
    pub quality_counts: [u64; 4],
    /// Latest connection quality.
    pub last_quality: Option<ConnectionQuality>,
    /// Latest session state.
    pub last_state: Option<SessionState>,
    /// Arrival timing of monitoring messages against their `sendPeriod`.
    pub arrival: PeriodStats,
    /// Time from receiving a datagram to sending the answer, s.
    pub turnaround: RunningStats,
}

/// Passes an overlay through when the robot's client command mode allows it
/// and it is finite; otherwise drops it and counts it as ignored.
fn gate_overlay<const N: usize>(
    overlay: Option<nalgebra::SVector<f64, N>>,
    allowed: bool,
    ignored: &mut u64,
) -> Option<nalgebra::SVector<f64, N>> {
    let value = overlay?;
    if allowed && value.iter().all(|x| x.is_finite()) {
        Some(value)
    } else {
        *ignored += 1;
        None
    }
}

/// An FRI client bound to a UDP port.
#[derive(Debug)]
pub struct FriClient {
    settings: ClientSettings,
    socket: UdpSocket,
    rx: Box<[u8; 2048]>,
    tx: Box<DatagramBuffer>,
    decoder: MonitoringDecoder,
    encoder: CommandEncoder,
    state: SessionState,
    seen_non_idle: bool,
    sequence_counter: u32,
    last_controller_seq: Option<u32>,
    receive_count: u32,
    last_command: JointVector,
    last_arrival: Option<Instant>,
    stats: ClientStats,
}

impl FriClient {
    /// Validates the settings and binds the socket.
    ///
    /// # Errors
    /// `InvalidSetting`, or `Io` when the port cannot be bound.
    pub fn bind(settings: ClientSettings) -> Result<Self> {
        settings.validate()?;
        let socket = UdpSocket::bind(settings.bind_addr).map_err(|e| {
            DriverError::io("binding the FRI client socket", Some(settings.bind_addr), e)
        })?;
        socket
            .set_read_timeout(Some(Duration::from_secs_f64(settings.receive_timeout_s)))
            .map_err(|e| DriverError::io("setting the receive timeout", None, e))?;
        Ok(Self {
            settings,
            socket,
            rx: Box::new([0u8; 2048]),
            tx: Box::new([0u8; MAX_DATAGRAM_LEN]),
            decoder: MonitoringDecoder::new(),
            encoder: CommandEncoder::new(),
            state: SessionState::Idle,
            seen_non_idle: false,
            sequence_counter: 0,
            last_controller_seq: None,
            receive_count: 0,
            last_command: JointVector::zeros(),
            last_arrival: None,
            stats: ClientStats::default(),
        })
    }

    /// The bound local address (useful with port 0).
    ///
    /// # Errors
    /// `Io` if the OS cannot report it.
    pub fn local_addr(&self) -> Result<SocketAddr> {
        self.socket
            .local_addr()
            .map_err(|e| DriverError::io("reading the local address", None, e))
    }

    /// Counters and timing so far.
    pub fn stats(&self) -> &ClientStats {
        &self.stats
    }

    /// Current session state (IDLE before the first message).
    pub fn session_state(&self) -> SessionState {
        self.state
    }

    /// The last joint position command sent, rad.
    pub fn last_command(&self) -> &JointVector {
        &self.last_command
    }

    /// Waits for one datagram and handles it.
    ///
    /// # Errors
    /// `Io` for socket failures other than a timeout, `Encode` if an answer
    /// cannot be encoded. Invalid datagrams are not errors: they come back as
    /// [`CycleOutcome::Rejected`] and are counted.
    pub fn step<C: ControlStep + ?Sized>(&mut self, app: &mut C) -> Result<CycleOutcome> {
        let (n, from) = match self.socket.recv_from(&mut self.rx[..]) {
            Ok(v) => v,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                self.stats.timeouts += 1;
                return Ok(CycleOutcome::Timeout);
            }
            Err(e) => return Err(DriverError::io("receiving a monitoring message", None, e)),
        };
        let arrived = Instant::now();
        let bytes = self.rx.get(..n).unwrap_or(&[]);
        let snap = match self.decoder.decode(bytes) {
            Ok(s) => s,
            Err(e) => {
                self.stats.decode_errors += 1;
                tracing::debug!(error = %e, "rejected FRI datagram");
                return Ok(CycleOutcome::Rejected(e));
            }
        };
        self.note_arrival(&snap, arrived);
        app.on_monitor(&snap);
        if snap.session_state != self.state {
            let old = self.state;
            self.state = snap.session_state;
            self.stats.state_changes += 1;
            tracing::debug!(
                from = old.fri_name(),
                to = snap.session_state.fri_name(),
                "FRI state"
            );
            app.on_state_change(old, snap.session_state);
            if snap.session_state.is_commanding() != old.is_commanding() {
                self.receive_count = 0;
            }
        }
        if snap.session_state != SessionState::Idle {
            self.seen_non_idle = true;
        }
        if snap.session_state == SessionState::Idle {
            self.receive_count = 0;
            return Ok(CycleOutcome::NotAnswered {
                state: snap.session_state,
            });
        }
        let multiplier = snap.receive_multiplier.unwrap_or(1).max(1);
        self.receive_count += 1;
        if self.receive_count < multiplier {
            return Ok(CycleOutcome::NotAnswered {
                state: snap.session_state,
            });
        }
        self.receive_count = 0;
        let (frame, limits) = self.compute_command(app, &snap, multiplier);
        let len = self.encoder.encode(&frame, &mut self.tx)?;
        let to = self.settings.controller_addr.unwrap_or(from);
        self.socket
            .send_to(self.tx.get(..len).unwrap_or(&[]), to)
            .map_err(|e| DriverError::io("sending a command message", Some(to), e))?;
        self.sequence_counter = self.sequence_counter.wrapping_add(1);
        self.stats.answered += 1;
        self.stats.turnaround.push(arrived.elapsed().as_secs_f64());
        Ok(CycleOutcome::Answered {
            state: snap.session_state,
            limits,
        })
    }

    fn note_arrival(&mut self, snap: &MonitoringSnapshot, arrived: Instant) {
        self.stats.received += 1;
        self.stats.quality_counts[snap.quality as usize] += 1;
        self.stats.last_quality = Some(snap.quality);
        self.stats.last_state = Some(snap.session_state);
        if let Some(prev) = self.last_controller_seq {
            let gap = snap.sequence_counter.wrapping_sub(prev);
            if gap > 1 && gap < u32::MAX / 2 {
                self.stats.missed_cycles += u64::from(gap - 1);
            }
        }
        self.last_controller_seq = Some(snap.sequence_counter);
        if let Some(prev) = self.last_arrival {
            self.stats
                .arrival
                .push((arrived - prev).as_secs_f64(), self.period_s(snap));
        }
        self.last_arrival = Some(arrived);
    }

    fn period_s(&self, snap: &MonitoringSnapshot) -> f64 {
        snap.send_period_ms
            .filter(|&p| p > 0)
            .map_or(self.settings.fallback_period_s, |p| f64::from(p) * 1e-3)
    }

    fn compute_command<C: ControlStep + ?Sized>(
        &mut self,
        app: &mut C,
        snap: &MonitoringSnapshot,
        multiplier: u32,
    ) -> (CommandFrame, LimitReport) {
        let echo_commanded = snap.commanded_position.unwrap_or(snap.measured_position);
        let mut limits = LimitReport::default();
        let mut wrench = None;
        let mut torque = None;
        let joint_position = match snap.session_state {
            SessionState::CommandingActive => {
                let mut cmd = ClientCommand {
                    joint_position: self.last_command,
                    wrench: None,
                    torque: None,
                };
                app.command(snap, &mut cmd);
                let dt = self.period_s(snap) * f64::from(multiplier);
                let (q, report) =
                    self.settings
                        .limiter
                        .apply(&self.last_command, &cmd.joint_position, dt);
                limits = report;
                self.stats.position_clamped += u64::from(report.position_clamped > 0);
                self.stats.step_clamped += u64::from(report.step_clamped > 0);
                self.stats.refused += u64::from(report.refused);
                let mode = snap.client_command_mode;
                let ignored = &mut self.stats.overlays_ignored;
                wrench = gate_overlay(cmd.wrench, mode == Some(ClientCommandMode::Wrench), ignored);
                torque = gate_overlay(cmd.torque, mode == Some(ClientCommandMode::Torque), ignored);
                q
            }
            SessionState::CommandingWait => snap.ipo_position.unwrap_or(echo_commanded),
            _ => echo_commanded,
        };
        self.last_command = joint_position;
        (
            CommandFrame {
                sequence_counter: self.sequence_counter,
                reflected_sequence_counter: snap.sequence_counter,
                joint_position: Some(joint_position),
                wrench,
                torque,
            },
            limits,
        )
    }

    /// Runs [`Self::step`] until `max_duration` elapses, the application's
    /// `keep_running` returns false, or (with `stop_on_idle`) the session
    /// returns to IDLE. Returns the statistics.
    ///
    /// # Errors
    /// As [`Self::step`].
    pub fn run<C: ControlStep + ?Sized>(
        &mut self,
        app: &mut C,
        max_duration: Duration,
    ) -> Result<ClientStats> {
        let start = Instant::now();
        while start.elapsed() < max_duration && app.keep_running() {
            let outcome = self.step(app)?;
            if self.settings.stop_on_idle
                && self.seen_non_idle
                && matches!(
                    outcome,
                    CycleOutcome::NotAnswered {
                        state: SessionState::Idle
                    }
                )
            {
                break;
            }
        }
        Ok(self.stats)
    }
}
