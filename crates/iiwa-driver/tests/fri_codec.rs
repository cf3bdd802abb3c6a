//! FRI wire format: round trips, hand-built byte strings, malformed datagrams.

use iiwa_driver::fri::codec::{
    check_framing, CommandDecoder, CommandEncoder, CommandFrame, MonitoringDecoder,
    MonitoringEncoder, MonitoringFrame,
};
use iiwa_driver::fri::proto::{
    ClientCommandMode, ConnectionQuality, ControlMode, FriCommandMessage, FriMonitoringMessage,
    SessionState, COMMAND_MESSAGE_ID, MAX_DATAGRAM_LEN, MONITORING_MESSAGE_ID,
};
use iiwa_driver::{DriverError, JointVector};
use nalgebra::Vector6;
use proptest::prelude::*;
use prost::Message;

// ---- hand encoding -------------------------------------------------------

fn varint(mut v: u64, out: &mut Vec<u8>) {
    loop {
        let b = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(b);
            return;
        }
        out.push(b | 0x80);
    }
}

fn key(field: u32, wire: u8, out: &mut Vec<u8>) {
    varint(u64::from(field) << 3 | u64::from(wire), out);
}

fn uint_field(field: u32, v: u64, out: &mut Vec<u8>) {
    key(field, 0, out);
    varint(v, out);
}

fn bytes_field(field: u32, payload: &[u8], out: &mut Vec<u8>) {
    key(field, 2, out);
    varint(payload.len() as u64, out);
    out.extend_from_slice(payload);
}

/// Repeated doubles, one tag per value (the vendor's JointValues form).
fn doubles_unpacked(field: u32, values: &[f64]) -> Vec<u8> {
    let mut out = Vec::new();
    for v in values {
        key(field, 1, &mut out);
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Repeated doubles in one length-delimited field (packed).
fn doubles_packed(field: u32, values: &[f64]) -> Vec<u8> {
    let payload: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut out = Vec::new();
    bytes_field(field, &payload, &mut out);
    out
}

fn header(id: u32, seq: u32, reflected: u32) -> Vec<u8> {
    let mut h = Vec::new();
    uint_field(1, u64::from(id), &mut h);
    uint_field(2, u64::from(seq), &mut h);
    uint_field(3, u64::from(reflected), &mut h);
    let mut out = Vec::new();
    bytes_field(1, &h, &mut out);
    out
}

const Q: [f64; 7] = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7];

/// A hand-built monitoring message: header, monitorData.measuredJointPosition,
/// connectionInfo, ipoData.jointPosition; joint values packed or unpacked.
fn hand_monitoring(packed: bool, joints: &[f64], state: u64) -> Vec<u8> {
    let jv = |v: &[f64]| {
        if packed {
            doubles_packed(1, v)
        } else {
            doubles_unpacked(1, v)
        }
    };
    let mut out = header(MONITORING_MESSAGE_ID, 42, 41);
    let mut md = Vec::new();
    bytes_field(1, &jv(joints), &mut md);
    bytes_field(3, &md, &mut out);
    let mut ci = Vec::new();
    uint_field(1, state, &mut ci);
    uint_field(2, 3, &mut ci);
    uint_field(3, 2, &mut ci);
    uint_field(4, 1, &mut ci);
    bytes_field(4, &ci, &mut out);
    let mut ipo = Vec::new();
    bytes_field(1, &jv(joints), &mut ipo);
    bytes_field(5, &ipo, &mut out);
    out
}

fn hand_command(packed: bool, joints: &[f64]) -> Vec<u8> {
    let mut out = header(COMMAND_MESSAGE_ID, 7, 42);
    let jv = if packed {
        doubles_packed(1, joints)
    } else {
        doubles_unpacked(1, joints)
    };
    let mut cd = Vec::new();
    bytes_field(1, &jv, &mut cd);
    bytes_field(2, &cd, &mut out);
    out
}

// ---- hand-built decoding and byte compatibility ---------------------------

#[test]
fn hand_built_monitoring_decodes_in_both_forms() {
    for packed in [false, true] {
        let bytes = hand_monitoring(packed, &Q, 4);
        let s = MonitoringDecoder::new().decode(&bytes).unwrap();
        assert_eq!(s.sequence_counter, 42);
        assert_eq!(s.reflected_sequence_counter, 41);
        assert_eq!(s.session_state, SessionState::CommandingActive);
        assert_eq!(s.quality, ConnectionQuality::Excellent);
        assert_eq!(s.send_period_ms, Some(2));
        assert_eq!(s.receive_multiplier, Some(1));
        assert_eq!(s.measured_position, JointVector::from(Q));
        assert_eq!(s.ipo_position, Some(JointVector::from(Q)));
        assert_eq!(s.commanded_position, None);
    }
}

#[test]
fn hand_built_command_decodes_in_both_forms() {
    for packed in [false, true] {
        let s = CommandDecoder::new()
            .decode(&hand_command(packed, &Q))
            .unwrap();
        assert_eq!((s.sequence_counter, s.reflected_sequence_counter), (7, 42));
        assert_eq!(s.joint_position, Some(JointVector::from(Q)));
    }
}

#[test]
fn command_encoding_is_byte_identical_to_the_vendor_form() {
    let mut buf = [0u8; MAX_DATAGRAM_LEN];
    let n = CommandEncoder::new()
        .encode(
            &CommandFrame {
                sequence_counter: 7,
                reflected_sequence_counter: 42,
                joint_position: Some(JointVector::from(Q)),
                wrench: None,
                torque: None,
            },
            &mut buf,
        )
        .unwrap();
    // Joint values unpacked: tag 0x09 before every double.
    assert_eq!(&buf[..n], hand_command(false, &Q).as_slice());

    // A wrench overlay is packed (CartesianVector.element).
    let w = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3];
    let n = CommandEncoder::new()
        .encode(
            &CommandFrame {
                sequence_counter: 7,
                reflected_sequence_counter: 42,
                joint_position: Some(JointVector::from(Q)),
                wrench: Some(Vector6::from(w)),
                torque: None,
            },
            &mut buf,
        )
        .unwrap();
    let mut expected = header(COMMAND_MESSAGE_ID, 7, 42);
    let mut cd = Vec::new();
    bytes_field(1, &doubles_unpacked(1, &Q), &mut cd);
    bytes_field(2, &doubles_packed(1, &w), &mut cd);
    bytes_field(2, &cd, &mut expected);
    assert_eq!(&buf[..n], expected.as_slice());
}

fn frame(seed: f64) -> MonitoringFrame {
    let v = |k: f64| JointVector::from_fn(|i, _| (seed + k + i as f64 * 0.37).sin());
    MonitoringFrame {
        sequence_counter: 1000,
        reflected_sequence_counter: 999,
        session_state: SessionState::MonitoringReady,
        quality: ConnectionQuality::Good,
        send_period_ms: 1,
        receive_multiplier: 2,
        measured_position: v(0.0),
        measured_torque: v(1.0) * 50.0,
        commanded_position: v(2.0),
        commanded_torque: v(3.0) * 40.0,
        external_torque: v(4.0),
        ipo_position: v(5.0),
        client_command_mode: ClientCommandMode::Position,
        control_mode: ControlMode::JointImpedanceControlMode,
        tracking_performance: 0.75,
        timestamp: (1_700_000_000, 123_456_789),
    }
}

#[test]
fn monitoring_encoding_writes_joint_values_and_drive_states_unpacked() {
    let mut buf = [0u8; MAX_DATAGRAM_LEN];
    let n = MonitoringEncoder::new()
        .encode(&frame(0.3), &mut buf)
        .unwrap();
    let raw = FriMonitoringMessage::decode(&buf[..n]).unwrap();
    let measured = raw
        .monitor_data
        .as_ref()
        .unwrap()
        .measured_joint_position
        .as_ref()
        .unwrap();
    let expected_jv = doubles_unpacked(1, &measured.value);
    // The encoded JointValues sub-message must equal the unpacked hand form.
    assert!(buf[..n]
        .windows(expected_jv.len())
        .any(|w| w == expected_jv.as_slice()));
    // driveState: seven separate varints with tag (5 << 3 | 0) = 0x28.
    let drive: Vec<u8> = (0..7).flat_map(|_| [0x28u8, 0x02]).collect();
    assert!(buf[..n].windows(drive.len()).any(|w| w == drive.as_slice()));
}

#[test]
fn unknown_fields_are_ignored() {
    let mut bytes = hand_monitoring(false, &Q, 1);
    uint_field(99, 12345, &mut bytes);
    bytes_field(100, b"vendor extension", &mut bytes);
    assert!(MonitoringDecoder::new().decode(&bytes).is_ok());
}

// ---- malformed classes ------------------------------------------------------

#[test]
fn truncated_datagrams_are_rejected() {
    let bytes = hand_monitoring(false, &Q, 2);
    let mut boundaries = vec![0usize];
    let mut pos = 0;
    // Top-level field boundaries of the hand-built message.
    while pos < bytes.len() {
        let mut p = pos + 1;
        let mut len = 0usize;
        let mut shift = 0;
        loop {
            let b = bytes[p];
            len |= usize::from(b & 0x7f) << shift;
            p += 1;
            shift += 7;
            if b & 0x80 == 0 {
                break;
            }
        }
        pos = p + len;
        boundaries.push(pos);
    }
    let mut dec = MonitoringDecoder::new();
    for cut in 1..bytes.len() {
        let r = dec.decode(&bytes[..cut]);
        if boundaries.contains(&cut) {
            // A cut between fields is a shorter valid encoding; it may only pass
            // if everything the driver requires is already there.
            if cut < boundaries[3] {
                assert!(
                    matches!(r, Err(DriverError::MissingField { .. })),
                    "cut {cut}: {r:?}"
                );
            }
        } else {
            assert!(
                matches!(r, Err(DriverError::Truncated { .. })),
                "cut {cut}: {r:?}"
            );
        }
    }
    assert!(matches!(
        dec.decode(&[]),
        Err(DriverError::MissingField { field: "header" })
    ));
}

#[test]
fn oversized_datagrams_are_rejected() {
    let mut bytes = hand_monitoring(false, &Q, 2);
    bytes_field(100, &[0u8; 1500], &mut bytes);
    assert!(matches!(
        MonitoringDecoder::new().decode(&bytes),
        Err(DriverError::DatagramTooLong { .. })
    ));
    assert!(matches!(
        CommandDecoder::new().decode(&bytes),
        Err(DriverError::DatagramTooLong { .. })
    ));
}

#[test]
fn wrong_message_ids_are_rejected() {
    let r = MonitoringDecoder::new().decode(&hand_command(false, &Q));
    assert!(matches!(
        r,
        Err(DriverError::WrongMessageId {
            expected: MONITORING_MESSAGE_ID,
            found: COMMAND_MESSAGE_ID
        })
    ));
    let r = CommandDecoder::new().decode(&hand_monitoring(false, &Q, 1));
    assert!(matches!(r, Err(DriverError::WrongMessageId { .. })));
}

#[test]
fn missing_required_fields_are_rejected() {
    // Header without sequenceCounter.
    let mut h = Vec::new();
    uint_field(1, u64::from(COMMAND_MESSAGE_ID), &mut h);
    uint_field(3, 1, &mut h);
    let mut bytes = Vec::new();
    bytes_field(1, &h, &mut bytes);
    assert!(matches!(
        CommandDecoder::new().decode(&bytes),
        Err(DriverError::MissingField {
            field: "header.sequenceCounter"
        })
    ));
    // Monitoring message without connectionInfo.sessionState.
    let mut m = header(MONITORING_MESSAGE_ID, 1, 0);
    let mut md = Vec::new();
    bytes_field(1, &doubles_unpacked(1, &Q), &mut md);
    bytes_field(3, &md, &mut m);
    let mut ci = Vec::new();
    uint_field(2, 2, &mut ci);
    bytes_field(4, &ci, &mut m);
    assert!(matches!(
        MonitoringDecoder::new().decode(&m),
        Err(DriverError::MissingField {
            field: "connectionInfo.sessionState"
        })
    ));
}

#[test]
fn wrong_joint_counts_are_rejected() {
    let six = &Q[..6];
    assert!(matches!(
        MonitoringDecoder::new().decode(&hand_monitoring(false, six, 1)),
        Err(DriverError::WrongJointCount {
            expected: 7,
            found: 6,
            ..
        })
    ));
    let eight = [0.0; 8];
    assert!(matches!(
        CommandDecoder::new().decode(&hand_command(true, &eight)),
        Err(DriverError::WrongJointCount { found: 8, .. })
    ));
}

#[test]
fn non_finite_values_are_rejected() {
    let mut q = Q;
    q[2] = f64::NAN;
    assert!(matches!(
        MonitoringDecoder::new().decode(&hand_monitoring(false, &q, 1)),
        Err(DriverError::NonFinite { index: 2, .. })
    ));
    q[2] = f64::INFINITY;
    assert!(matches!(
        CommandDecoder::new().decode(&hand_command(false, &q)),
        Err(DriverError::NonFinite { index: 2, .. })
    ));
    let mut buf = [0u8; MAX_DATAGRAM_LEN];
    let mut f = frame(0.1);
    f.measured_position[0] = f64::NAN;
    assert!(MonitoringEncoder::new().encode(&f, &mut buf).is_err());
}

#[test]
fn unknown_enum_values_are_rejected() {
    assert!(matches!(
        MonitoringDecoder::new().decode(&hand_monitoring(false, &Q, 9)),
        Err(DriverError::UnknownEnumValue { value: 9, .. })
    ));
}

#[test]
fn decoder_reuse_does_not_leak_fields_between_datagrams() {
    let mut dec = MonitoringDecoder::new();
    let mut buf = [0u8; MAX_DATAGRAM_LEN];
    let n = MonitoringEncoder::new()
        .encode(&frame(0.2), &mut buf)
        .unwrap();
    assert!(dec.decode(&buf[..n]).unwrap().commanded_position.is_some());
    // The hand-built message has no commandedJointPosition.
    assert_eq!(
        dec.decode(&hand_monitoring(false, &Q, 1))
            .unwrap()
            .commanded_position,
        None
    );
}

// ---- property tests ----------------------------------------------------------

fn joints() -> impl Strategy<Value = JointVector> {
    proptest::array::uniform7(-1.0e3f64..1.0e3).prop_map(JointVector::from)
}

fn session_state() -> impl Strategy<Value = SessionState> {
    prop_oneof![
        Just(SessionState::Idle),
        Just(SessionState::MonitoringWait),
        Just(SessionState::MonitoringReady),
        Just(SessionState::CommandingWait),
        Just(SessionState::CommandingActive),
    ]
}

proptest! {
    #[test]
    fn monitoring_round_trip(
        seq in any::<u32>(), refl in any::<u32>(), state in session_state(), quality in 0i32..4,
        period in 1u32..100, mult in 1u32..10,
        a in joints(), b in joints(), c in joints(), d in joints(), e in joints(), f in joints(),
        perf in 0.0f64..1.0, sec in any::<u32>(), nsec in 0u32..1_000_000_000,
    ) {
        let frame = MonitoringFrame {
            sequence_counter: seq,
            reflected_sequence_counter: refl,
            session_state: state,
            quality: ConnectionQuality::try_from(quality).unwrap(),
            send_period_ms: period,
            receive_multiplier: mult,
            measured_position: a,
            measured_torque: b,
            commanded_position: c,
            commanded_torque: d,
            external_torque: e,
            ipo_position: f,
            client_command_mode: ClientCommandMode::Position,
            control_mode: ControlMode::CartesianImpedanceControlMode,
            tracking_performance: perf,
            timestamp: (sec, nsec),
        };
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        let n = MonitoringEncoder::new().encode(&frame, &mut buf).unwrap();
        let s = MonitoringDecoder::new().decode(&buf[..n]).unwrap();
        prop_assert_eq!(s.sequence_counter, seq);
        prop_assert_eq!(s.reflected_sequence_counter, refl);
        prop_assert_eq!(s.session_state, state);
        prop_assert_eq!(s.quality as i32, quality);
        prop_assert_eq!(s.send_period_ms, Some(period));
        prop_assert_eq!(s.receive_multiplier, Some(mult));
        prop_assert_eq!(s.measured_position, a);
        prop_assert_eq!(s.measured_torque, Some(b));
        prop_assert_eq!(s.commanded_position, Some(c));
        prop_assert_eq!(s.commanded_torque, Some(d));
        prop_assert_eq!(s.external_torque, Some(e));
        prop_assert_eq!(s.ipo_position, Some(f));
        prop_assert_eq!(s.tracking_performance, Some(perf));
        prop_assert_eq!(s.timestamp, Some((sec, nsec)));
        prop_assert_eq!(s.control_mode, Some(ControlMode::CartesianImpedanceControlMode));
        // And prost's own message round trip is the identity.
        let raw = FriMonitoringMessage::decode(&buf[..n]).unwrap();
        prop_assert_eq!(FriMonitoringMessage::decode(raw.encode_to_vec().as_slice()).unwrap(), raw);
    }

    #[test]
    fn command_round_trip(
        seq in any::<u32>(), refl in any::<u32>(), q in proptest::option::of(joints()),
        w in proptest::option::of(proptest::array::uniform6(-500.0f64..500.0)),
        t in proptest::option::of(joints()),
    ) {
        let frame = CommandFrame {
            sequence_counter: seq,
            reflected_sequence_counter: refl,
            joint_position: q,
            wrench: w.map(Vector6::from),
            torque: t,
        };
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        let n = CommandEncoder::new().encode(&frame, &mut buf).unwrap();
        let s = CommandDecoder::new().decode(&buf[..n]).unwrap();
        prop_assert_eq!(s.sequence_counter, seq);
        prop_assert_eq!(s.reflected_sequence_counter, refl);
        prop_assert_eq!(s.joint_position, q);
        prop_assert_eq!(s.wrench, frame.wrench);
        prop_assert_eq!(s.torque, t);
        let raw = FriCommandMessage::decode(&buf[..n]).unwrap();
        prop_assert_eq!(FriCommandMessage::decode(raw.encode_to_vec().as_slice()).unwrap(), raw);
    }

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..1600)) {
        let _ = MonitoringDecoder::new().decode(&bytes);
        let _ = CommandDecoder::new().decode(&bytes);
        let _ = check_framing(&bytes);
    }

    #[test]
    fn corrupted_valid_messages_never_panic(
        idx in any::<prop::sample::Index>(), byte in any::<u8>(), cut in any::<prop::sample::Index>(),
    ) {
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        let n = MonitoringEncoder::new().encode(&frame(0.5), &mut buf).unwrap();
        let mut bytes = buf[..n].to_vec();
        let i = idx.index(n);
        bytes[i] = byte;
        bytes.truncate(cut.index(n) + 1);
        let _ = MonitoringDecoder::new().decode(&bytes);
    }
}
