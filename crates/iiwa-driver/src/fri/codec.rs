//! Encoding and validating decoding of FRI datagrams without per-cycle allocation.
//!
//! Decoders keep one scratch message whose vectors keep their capacity between
//! datagrams, and return a small `Copy` snapshot with fixed-size joint vectors.
//! Encoders write into a caller-provided 1500-byte buffer.
//!
//! Validation order for an incoming datagram: size (≤ 1500 bytes) → wire-level
//! scan for truncation → message id → protobuf decode → required fields →
//! joint counts (7) → finiteness.

use nalgebra::Vector6;
use prost::Message;

use super::proto::{
    CartesianVector, ClientCommandMode, ConnectionInfo, ConnectionQuality, ControlMode, DriveState,
    FriCommandMessage, FriMonitoringMessage, JointValues, MessageCommandData, MessageHeader,
    MessageIpoData, MessageMonitorData, OperationMode, OverlayType, RobotInfo, SafetyState,
    SessionState, TimeStamp, COMMAND_MESSAGE_ID, MAX_DATAGRAM_LEN, MONITORING_MESSAGE_ID,
};
use crate::error::{DriverError, Result};
use crate::JointVector;

/// Number of joints of an LBR iiwa.
pub const NUM_JOINTS: usize = 7;

/// A datagram buffer of the FRI maximum size.
pub type DatagramBuffer = [u8; MAX_DATAGRAM_LEN];

/// Checks the top-level protobuf framing: every field's tag, varint, fixed-size
/// payload or length-delimited payload must end inside the datagram.
///
/// A datagram cut inside a nested message is caught here too, because the
/// enclosing top-level field's length then runs past the end.
pub fn check_framing(bytes: &[u8]) -> Result<()> {
    let len = bytes.len();
    let mut pos = 0usize;
    while pos < len {
        let field_start = pos;
        let truncated = DriverError::Truncated {
            offset: field_start,
            len,
        };
        let key = read_varint(bytes, &mut pos).ok_or(truncated)?;
        let payload = match key & 0x7 {
            0 => {
                read_varint(bytes, &mut pos).ok_or(DriverError::Truncated {
                    offset: field_start,
                    len,
                })?;
                0
            }
            1 => 8,
            2 => {
                let l = read_varint(bytes, &mut pos).ok_or(DriverError::Truncated {
                    offset: field_start,
                    len,
                })?;
                usize::try_from(l).unwrap_or(usize::MAX)
            }
            5 => 4,
            other => {
                return Err(DriverError::Malformed {
                    reason: format!("unsupported wire type {other} at byte {field_start}"),
                })
            }
        };
        if payload > len - pos {
            return Err(DriverError::Truncated {
                offset: field_start,
                len,
            });
        }
        pos += payload;
    }
    Ok(())
}

/// Reads one varint; `None` when the bytes end first or it exceeds 10 bytes.
fn read_varint(bytes: &[u8], pos: &mut usize) -> Option<u64> {
    let mut value = 0u64;
    for shift in 0..10 {
        let b = *bytes.get(*pos)?;
        *pos += 1;
        value |= u64::from(b & 0x7f) << (7 * shift);
        if b & 0x80 == 0 {
            return Some(value);
        }
    }
    None
}

fn check_size(bytes: &[u8]) -> Result<()> {
    if bytes.len() > MAX_DATAGRAM_LEN {
        return Err(DriverError::DatagramTooLong { len: bytes.len() });
    }
    Ok(())
}

/// Just the header of either message: lets the id be checked before the body
/// is interpreted (a command message decoded as a monitoring message must
/// report a wrong id, not a wire-type clash).
#[derive(Clone, PartialEq, prost::Message)]
struct HeaderOnly {
    #[prost(message, optional, tag = "1")]
    header: Option<MessageHeader>,
}

fn check_id(bytes: &[u8], expected: u32) -> Result<()> {
    let h = HeaderOnly::decode(bytes).map_err(malformed)?;
    match h.header.and_then(|h| h.message_identifier) {
        Some(found) if found != expected => Err(DriverError::WrongMessageId { expected, found }),
        _ => Ok(()),
    }
}

fn malformed(e: prost::DecodeError) -> DriverError {
    DriverError::Malformed {
        reason: e.to_string(),
    }
}

/// Converts a decoded joint array: empty means absent; otherwise exactly 7 finite values.
fn joints(values: Option<&JointValues>, field: &'static str) -> Result<Option<JointVector>> {
    let Some(v) = values.map(|j| j.value.as_slice()).filter(|v| !v.is_empty()) else {
        return Ok(None);
    };
    if v.len() != NUM_JOINTS {
        return Err(DriverError::WrongJointCount {
            field,
            expected: NUM_JOINTS,
            found: v.len(),
        });
    }
    finite(v, field)?;
    Ok(Some(JointVector::from_column_slice(v)))
}

fn finite(values: &[f64], field: &'static str) -> Result<()> {
    match values.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(DriverError::NonFinite { field, index }),
        None => Ok(()),
    }
}

fn enum_value<E: TryFrom<i32>>(value: Option<i32>, field: &'static str) -> Result<Option<E>> {
    value
        .map(|v| E::try_from(v).map_err(|_| DriverError::UnknownEnumValue { field, value: v }))
        .transpose()
}

fn header_fields(header: Option<&MessageHeader>, expected_id: u32) -> Result<(u32, u32)> {
    let h = header.ok_or(DriverError::MissingField { field: "header" })?;
    let id = h.message_identifier.ok_or(DriverError::MissingField {
        field: "header.messageIdentifier",
    })?;
    let seq = h.sequence_counter.ok_or(DriverError::MissingField {
        field: "header.sequenceCounter",
    })?;
    let reflected = h
        .reflected_sequence_counter
        .ok_or(DriverError::MissingField {
            field: "header.reflectedSequenceCounter",
        })?;
    if id != expected_id {
        return Err(DriverError::WrongMessageId {
            expected: expected_id,
            found: id,
        });
    }
    Ok((seq, reflected))
}

/// Clears a joint array but keeps its allocation.
fn reset_joints(values: &mut Option<JointValues>) {
    if let Some(v) = values {
        v.value.clear();
    }
}

/// Fills a joint array, reusing its allocation.
fn set_joints(slot: &mut Option<JointValues>, values: Option<&JointVector>) {
    match values {
        Some(q) => {
            let v = slot.get_or_insert_with(JointValues::default);
            v.value.clear();
            v.value.extend_from_slice(q.as_slice());
        }
        None => *slot = None,
    }
}

// ---------------------------------------------------------------------------
// Monitoring message (controller → client)
// ---------------------------------------------------------------------------

/// A validated monitoring message: what a client needs each cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MonitoringSnapshot {
    /// The controller's own `sequenceCounter`.
    pub sequence_counter: u32,
    /// The controller's `reflectedSequenceCounter` (last client counter it saw).
    pub reflected_sequence_counter: u32,
    /// FRI session state.
    pub session_state: SessionState,
    /// Connection quality as judged by the controller.
    pub quality: ConnectionQuality,
    /// `sendPeriod` in ms, when present.
    pub send_period_ms: Option<u32>,
    /// `receiveMultiplier`, when present.
    pub receive_multiplier: Option<u32>,
    /// Measured joint positions in rad (required by this driver).
    pub measured_position: JointVector,
    /// Joint positions the controller currently commands, rad.
    pub commanded_position: Option<JointVector>,
    /// Measured joint torques, N·m.
    pub measured_torque: Option<JointVector>,
    /// Commanded joint torques, N·m.
    pub commanded_torque: Option<JointVector>,
    /// Estimated external joint torques, N·m.
    pub external_torque: Option<JointVector>,
    /// Interpolator joint positions (`ipoData.jointPosition`), rad.
    pub ipo_position: Option<JointVector>,
    /// The client command mode the robot application selected.
    pub client_command_mode: Option<ClientCommandMode>,
    /// Overlay type of the robot application's motion.
    pub overlay_type: Option<OverlayType>,
    /// Tracking performance in [0, 1].
    pub tracking_performance: Option<f64>,
    /// Safety state.
    pub safety_state: Option<SafetyState>,
    /// Impedance control mode of the robot application.
    pub control_mode: Option<ControlMode>,
    /// Controller time stamp (s, ns).
    pub timestamp: Option<(u32, u32)>,
}

/// Decodes monitoring datagrams into snapshots, reusing one scratch message.
#[derive(Debug, Default)]
pub struct MonitoringDecoder {
    scratch: FriMonitoringMessage,
}

impl MonitoringDecoder {
    /// A decoder with empty scratch space (it grows on the first datagram).
    pub fn new() -> Self {
        Self::default()
    }

    /// The raw message of the last successful decode (for fields the snapshot omits).
    pub fn last_message(&self) -> &FriMonitoringMessage {
        &self.scratch
    }

    fn reset(&mut self) {
        let m = &mut self.scratch;
        m.header = None;
        if let Some(r) = &mut m.robot_info {
            r.number_of_joints = None;
            r.safety_state = None;
            r.drive_state.clear();
            r.operation_mode = None;
            r.control_mode = None;
        }
        if let Some(d) = &mut m.monitor_data {
            reset_joints(&mut d.measured_joint_position);
            reset_joints(&mut d.measured_torque);
            reset_joints(&mut d.commanded_joint_position);
            reset_joints(&mut d.commanded_torque);
            reset_joints(&mut d.external_torque);
            d.read_io_request.clear();
            d.timestamp = None;
        }
        m.connection_info = None;
        if let Some(i) = &mut m.ipo_data {
            reset_joints(&mut i.joint_position);
            i.client_command_mode = None;
            i.overlay_type = None;
            i.tracking_performance = None;
        }
        m.requested_transformations.clear();
        m.end_of_message_data = None;
    }

    /// Decodes and validates one monitoring datagram.
    ///
    /// # Errors
    /// `DatagramTooLong`, `Truncated`, `Malformed`, `WrongMessageId`,
    /// `MissingField` (header fields, `connectionInfo.sessionState`/`quality`,
    /// `monitorData.measuredJointPosition`), `WrongJointCount`, `NonFinite`,
    /// `UnknownEnumValue`.
    pub fn decode(&mut self, bytes: &[u8]) -> Result<MonitoringSnapshot> {
        check_size(bytes)?;
        check_framing(bytes)?;
        check_id(bytes, MONITORING_MESSAGE_ID)?;
        self.reset();
        self.scratch.merge(bytes).map_err(malformed)?;
        validate_monitoring(&self.scratch)
    }
}

/// Validates a decoded monitoring message (see [`MonitoringDecoder::decode`]).
pub fn validate_monitoring(m: &FriMonitoringMessage) -> Result<MonitoringSnapshot> {
    let (sequence_counter, reflected_sequence_counter) =
        header_fields(m.header.as_ref(), MONITORING_MESSAGE_ID)?;
    let info = m
        .connection_info
        .as_ref()
        .ok_or(DriverError::MissingField {
            field: "connectionInfo",
        })?;
    let session_state = enum_value(info.session_state, "connectionInfo.sessionState")?.ok_or(
        DriverError::MissingField {
            field: "connectionInfo.sessionState",
        },
    )?;
    let quality =
        enum_value(info.quality, "connectionInfo.quality")?.ok_or(DriverError::MissingField {
            field: "connectionInfo.quality",
        })?;
    let mut safety_state = None;
    let mut control_mode = None;
    if let Some(r) = &m.robot_info {
        if let Some(n) = r.number_of_joints {
            if n != NUM_JOINTS as i32 {
                return Err(DriverError::WrongJointCount {
                    field: "robotInfo.numberOfJoints",
                    expected: NUM_JOINTS,
                    found: usize::try_from(n).unwrap_or(0),
                });
            }
        }
        if !r.drive_state.is_empty() && r.drive_state.len() != NUM_JOINTS {
            return Err(DriverError::WrongJointCount {
                field: "robotInfo.driveState",
                expected: NUM_JOINTS,
                found: r.drive_state.len(),
            });
        }
        safety_state = enum_value(r.safety_state, "robotInfo.safetyState")?;
        control_mode = enum_value(r.control_mode, "robotInfo.controlMode")?;
    }
    let d = m.monitor_data.as_ref();
    let measured_position = joints(
        d.and_then(|d| d.measured_joint_position.as_ref()),
        "monitorData.measuredJointPosition",
    )?
    .ok_or(DriverError::MissingField {
        field: "monitorData.measuredJointPosition",
    })?;
    let commanded_position = joints(
        d.and_then(|d| d.commanded_joint_position.as_ref()),
        "monitorData.commandedJointPosition",
    )?;
    let measured_torque = joints(
        d.and_then(|d| d.measured_torque.as_ref()),
        "monitorData.measuredTorque",
    )?;
    let commanded_torque = joints(
        d.and_then(|d| d.commanded_torque.as_ref()),
        "monitorData.commandedTorque",
    )?;
    let external_torque = joints(
        d.and_then(|d| d.external_torque.as_ref()),
        "monitorData.externalTorque",
    )?;
    let timestamp = d
        .and_then(|d| d.timestamp.as_ref())
        .and_then(|t| Some((t.sec?, t.nanosec?)));
    let ipo = m.ipo_data.as_ref();
    let ipo_position = joints(
        ipo.and_then(|i| i.joint_position.as_ref()),
        "ipoData.jointPosition",
    )?;
    let client_command_mode = enum_value(
        ipo.and_then(|i| i.client_command_mode),
        "ipoData.clientCommandMode",
    )?;
    let overlay_type = enum_value(ipo.and_then(|i| i.overlay_type), "ipoData.overlayType")?;
    let tracking_performance = ipo.and_then(|i| i.tracking_performance);
    if let Some(t) = tracking_performance {
        finite(&[t], "ipoData.trackingPerformance")?;
    }
    Ok(MonitoringSnapshot {
        sequence_counter,
        reflected_sequence_counter,
        session_state,
        quality,
        send_period_ms: info.send_period,
        receive_multiplier: info.receive_multiplier,
        measured_position,
        commanded_position,
        measured_torque,
        commanded_torque,
        external_torque,
        ipo_position,
        client_command_mode,
        overlay_type,
        tracking_performance,
        safety_state,
        control_mode,
        timestamp,
    })
}

/// Everything the simulated controller puts into one monitoring message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MonitoringFrame {
    /// The controller's `sequenceCounter`.
    pub sequence_counter: u32,
    /// Last client `sequenceCounter` received.
    pub reflected_sequence_counter: u32,
    /// Session state.
    pub session_state: SessionState,
    /// Connection quality.
    pub quality: ConnectionQuality,
    /// `sendPeriod`, ms.
    pub send_period_ms: u32,
    /// `receiveMultiplier`.
    pub receive_multiplier: u32,
    /// Measured joint positions, rad.
    pub measured_position: JointVector,
    /// Measured joint torques, N·m.
    pub measured_torque: JointVector,
    /// Commanded joint positions, rad.
    pub commanded_position: JointVector,
    /// Commanded joint torques, N·m.
    pub commanded_torque: JointVector,
    /// External joint torques, N·m.
    pub external_torque: JointVector,
    /// Interpolator joint positions, rad.
    pub ipo_position: JointVector,
    /// Client command mode of the robot application.
    pub client_command_mode: ClientCommandMode,
    /// Control mode of the robot application.
    pub control_mode: ControlMode,
    /// Tracking performance in [0, 1].
    pub tracking_performance: f64,
    /// Controller time (s, ns).
    pub timestamp: (u32, u32),
}

/// Encodes monitoring messages the way the vendor controller does.
#[derive(Debug, Default)]
pub struct MonitoringEncoder {
    scratch: FriMonitoringMessage,
}

impl MonitoringEncoder {
    /// A new encoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Encodes `frame` into `out`; returns the number of bytes written.
    ///
    /// # Errors
    /// `NonFinite` for NaN/∞ in any array, `Encode` if the message does not fit.
    pub fn encode(&mut self, frame: &MonitoringFrame, out: &mut DatagramBuffer) -> Result<usize> {
        for (v, field) in [
            (&frame.measured_position, "measuredJointPosition"),
            (&frame.measured_torque, "measuredTorque"),
            (&frame.commanded_position, "commandedJointPosition"),
            (&frame.commanded_torque, "commandedTorque"),
            (&frame.external_torque, "externalTorque"),
            (&frame.ipo_position, "ipoData.jointPosition"),
        ] {
            finite(v.as_slice(), field)?;
        }
        finite(&[frame.tracking_performance], "trackingPerformance")?;
        let m = &mut self.scratch;
        m.header = Some(MessageHeader {
            message_identifier: Some(MONITORING_MESSAGE_ID),
            sequence_counter: Some(frame.sequence_counter),
            reflected_sequence_counter: Some(frame.reflected_sequence_counter),
        });
        let r = m.robot_info.get_or_insert_with(RobotInfo::default);
        r.number_of_joints = Some(NUM_JOINTS as i32);
        r.safety_state = Some(SafetyState::NormalOperation as i32);
        r.drive_state.clear();
        r.drive_state
            .extend(std::iter::repeat_n(DriveState::Active as i32, NUM_JOINTS));
        r.operation_mode = Some(OperationMode::AutomaticMode as i32);
        r.control_mode = Some(frame.control_mode as i32);
        let d = m
            .monitor_data
            .get_or_insert_with(MessageMonitorData::default);
        set_joints(
            &mut d.measured_joint_position,
            Some(&frame.measured_position),
        );
        set_joints(&mut d.measured_torque, Some(&frame.measured_torque));
        set_joints(
            &mut d.commanded_joint_position,
            Some(&frame.commanded_position),
        );
        set_joints(&mut d.commanded_torque, Some(&frame.commanded_torque));
        set_joints(&mut d.external_torque, Some(&frame.external_torque));
        d.read_io_request.clear();
        d.timestamp = Some(TimeStamp {
            sec: Some(frame.timestamp.0),
            nanosec: Some(frame.timestamp.1),
        });
        m.connection_info = Some(ConnectionInfo {
            session_state: Some(frame.session_state as i32),
            quality: Some(frame.quality as i32),
            send_period: Some(frame.send_period_ms),
            receive_multiplier: Some(frame.receive_multiplier),
        });
        let i = m.ipo_data.get_or_insert_with(MessageIpoData::default);
        set_joints(&mut i.joint_position, Some(&frame.ipo_position));
        i.client_command_mode = Some(frame.client_command_mode as i32);
        i.overlay_type = Some(OverlayType::Joint as i32);
        i.tracking_performance = Some(frame.tracking_performance);
        m.requested_transformations.clear();
        m.end_of_message_data = None;
        encode_into(&self.scratch, out)
    }
}

fn encode_into<M: Message>(msg: &M, out: &mut DatagramBuffer) -> Result<usize> {
    let mut slice: &mut [u8] = &mut out[..];
    msg.encode(&mut slice).map_err(|e| DriverError::Encode {
        reason: e.to_string(),
    })?;
    Ok(MAX_DATAGRAM_LEN - slice.len())
}

// ---------------------------------------------------------------------------
// Command message (client → controller)
// ---------------------------------------------------------------------------

/// One command message: what a client sends and what the controller decodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandFrame {
    /// The client's own `sequenceCounter`.
    pub sequence_counter: u32,
    /// `sequenceCounter` of the monitoring message being answered.
    pub reflected_sequence_counter: u32,
    /// Joint position command, rad.
    pub joint_position: Option<JointVector>,
    /// Cartesian wrench overlay (Fx Fy Fz in N, Tx Ty Tz in N·m).
    pub wrench: Option<Vector6<f64>>,
    /// Joint torque overlay, N·m.
    pub torque: Option<JointVector>,
}

/// Encodes command messages the way the vendor client does.
#[derive(Debug, Default)]
pub struct CommandEncoder {
    scratch: FriCommandMessage,
}

impl CommandEncoder {
    /// A new encoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Encodes `frame` into `out`; returns the number of bytes written.
    ///
    /// # Errors
    /// `NonFinite` for NaN/∞ values, `Encode` if the message does not fit.
    pub fn encode(&mut self, frame: &CommandFrame, out: &mut DatagramBuffer) -> Result<usize> {
        if let Some(q) = &frame.joint_position {
            finite(q.as_slice(), "commandData.jointPosition")?;
        }
        if let Some(w) = &frame.wrench {
            finite(w.as_slice(), "commandData.cartesianWrenchFeedForward")?;
        }
        if let Some(t) = &frame.torque {
            finite(t.as_slice(), "commandData.jointTorque")?;
        }
        let m = &mut self.scratch;
        m.header = Some(MessageHeader {
            message_identifier: Some(COMMAND_MESSAGE_ID),
            sequence_counter: Some(frame.sequence_counter),
            reflected_sequence_counter: Some(frame.reflected_sequence_counter),
        });
        let c = m
            .command_data
            .get_or_insert_with(MessageCommandData::default);
        set_joints(&mut c.joint_position, frame.joint_position.as_ref());
        match &frame.wrench {
            Some(w) => {
                let v = c
                    .cartesian_wrench_feed_forward
                    .get_or_insert_with(CartesianVector::default);
                v.element.clear();
                v.element.extend_from_slice(w.as_slice());
            }
            None => c.cartesian_wrench_feed_forward = None,
        }
        set_joints(&mut c.joint_torque, frame.torque.as_ref());
        c.commanded_transformations.clear();
        c.write_io_request.clear();
        m.end_of_message_data = None;
        encode_into(&self.scratch, out)
    }
}

/// Decodes command datagrams, reusing one scratch message.
#[derive(Debug, Default)]
pub struct CommandDecoder {
    scratch: FriCommandMessage,
}

impl CommandDecoder {
    /// A new decoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Decodes and validates one command datagram.
    ///
    /// # Errors
    /// `DatagramTooLong`, `Truncated`, `Malformed`, `WrongMessageId`,
    /// `MissingField` (header fields), `WrongJointCount` (joint arrays ≠ 7,
    /// wrench ≠ 6), `NonFinite`.
    pub fn decode(&mut self, bytes: &[u8]) -> Result<CommandFrame> {
        check_size(bytes)?;
        check_framing(bytes)?;
        check_id(bytes, COMMAND_MESSAGE_ID)?;
        let m = &mut self.scratch;
        m.header = None;
        if let Some(c) = &mut m.command_data {
            reset_joints(&mut c.joint_position);
            if let Some(w) = &mut c.cartesian_wrench_feed_forward {
                w.element.clear();
            }
            reset_joints(&mut c.joint_torque);
            c.commanded_transformations.clear();
            c.write_io_request.clear();
        }
        m.end_of_message_data = None;
        m.merge(bytes).map_err(malformed)?;
        validate_command(m)
    }
}

/// Validates a decoded command message (see [`CommandDecoder::decode`]).
pub fn validate_command(m: &FriCommandMessage) -> Result<CommandFrame> {
    let (sequence_counter, reflected_sequence_counter) =
        header_fields(m.header.as_ref(), COMMAND_MESSAGE_ID)?;
    let c = m.command_data.as_ref();
    let joint_position = joints(
        c.and_then(|c| c.joint_position.as_ref()),
        "commandData.jointPosition",
    )?;
    let torque = joints(
        c.and_then(|c| c.joint_torque.as_ref()),
        "commandData.jointTorque",
    )?;
    let wrench = match c
        .and_then(|c| c.cartesian_wrench_feed_forward.as_ref())
        .map(|w| w.element.as_slice())
        .filter(|w| !w.is_empty())
    {
        None => None,
        Some(w) if w.len() != 6 => {
            return Err(DriverError::WrongJointCount {
                field: "commandData.cartesianWrenchFeedForward",
                expected: 6,
                found: w.len(),
            })
        }
        Some(w) => {
            finite(w, "commandData.cartesianWrenchFeedForward")?;
            Some(Vector6::from_column_slice(w))
        }
    };
    Ok(CommandFrame {
        sequence_counter,
        reflected_sequence_counter,
        joint_position,
        wrench,
        torque,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_detects_cut_varint_and_payload() {
        // field 1, wire type 0, varint 300 = [0xac, 0x02]
        assert!(check_framing(&[0x08, 0xac, 0x02]).is_ok());
        assert!(matches!(
            check_framing(&[0x08, 0xac]),
            Err(DriverError::Truncated { offset: 0, len: 2 })
        ));
        // field 2, length 3, only 2 bytes follow
        assert!(matches!(
            check_framing(&[0x12, 0x03, 0x01, 0x02]),
            Err(DriverError::Truncated { .. })
        ));
        // fixed64 cut
        assert!(matches!(
            check_framing(&[0x09, 0, 0, 0]),
            Err(DriverError::Truncated { .. })
        ));
        assert!(matches!(
            check_framing(&[0x0b]),
            Err(DriverError::Malformed { .. })
        ));
    }

    #[test]
    fn command_round_trip_is_allocation_stable() {
        let mut enc = CommandEncoder::new();
        let mut dec = CommandDecoder::new();
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        let frame = CommandFrame {
            sequence_counter: 5,
            reflected_sequence_counter: 9,
            joint_position: Some(JointVector::from_fn(|i, _| i as f64 * 0.1)),
            wrench: None,
            torque: None,
        };
        for _ in 0..3 {
            let n = enc.encode(&frame, &mut buf).unwrap();
            let back = dec.decode(&buf[..n]).unwrap();
            assert_eq!(
                back,
                CommandFrame {
                    sequence_counter: 5,
                    reflected_sequence_counter: 9,
                    joint_position: frame.joint_position,
                    wrench: None,
                    torque: None,
                }
            );
        }
    }
}
