//! The FRI protobuf schema as `prost` structs (proto2 semantics).
//!
//! Field numbers, labels and types follow the FRI fact sheet (vendor SDK
//! 1.11–1.16). Two details make the encoding byte-compatible with the vendor:
//! `JointValues.value` and `RobotInfo.driveState` are written **unpacked** (one
//! tag per entry), while `CartesianVector.element` and `Transformation.matrix`
//! are written **packed**. Decoding accepts both forms for every repeated
//! scalar (prost's standard behaviour) and skips unknown fields.
//!
//! Proto2 `required` scalars are modelled as `Option` so that a missing field
//! can be detected (prost itself does not enforce `required`); see
//! [`super::codec`] for the checks. Always set them when encoding.

#![allow(missing_docs)] // Field docs live in the fact sheet; names mirror it 1:1.

/// `MessageHeader.messageIdentifier` of an LBR monitoring message.
pub const MONITORING_MESSAGE_ID: u32 = 0x0024_5142;
/// `MessageHeader.messageIdentifier` of an LBR command message.
pub const COMMAND_MESSAGE_ID: u32 = 0x0003_4001;
/// Maximum size of one FRI datagram in bytes.
pub const MAX_DATAGRAM_LEN: usize = 1500;

/// `FRISessionState`.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    prost::Enumeration,
    serde::Serialize,
    serde::Deserialize,
)]
#[repr(i32)]
pub enum SessionState {
    Idle = 0,
    MonitoringWait = 1,
    MonitoringReady = 2,
    CommandingWait = 3,
    CommandingActive = 4,
}

impl SessionState {
    /// The FRI name, e.g. `"COMMANDING_ACTIVE"`.
    pub fn fri_name(self) -> &'static str {
        match self {
            Self::Idle => "IDLE",
            Self::MonitoringWait => "MONITORING_WAIT",
            Self::MonitoringReady => "MONITORING_READY",
            Self::CommandingWait => "COMMANDING_WAIT",
            Self::CommandingActive => "COMMANDING_ACTIVE",
        }
    }

    /// True in COMMANDING_WAIT and COMMANDING_ACTIVE.
    pub fn is_commanding(self) -> bool {
        matches!(self, Self::CommandingWait | Self::CommandingActive)
    }
}

/// `FRIConnectionQuality`.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    prost::Enumeration,
    serde::Serialize,
    serde::Deserialize,
)]
#[repr(i32)]
pub enum ConnectionQuality {
    Poor = 0,
    Fair = 1,
    Good = 2,
    Excellent = 3,
}

/// `SafetyState`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum SafetyState {
    NormalOperation = 0,
    SafetyStopLevel0 = 1,
    SafetyStopLevel1 = 2,
    SafetyStopLevel2 = 3,
}

/// `OperationMode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum OperationMode {
    TestMode1 = 0,
    TestMode2 = 1,
    AutomaticMode = 2,
}

/// `DriveState`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum DriveState {
    Off = 0,
    Transitioning = 1,
    Active = 2,
}

/// `ControlMode` (the robot application's impedance mode).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum ControlMode {
    PositionControlMode = 0,
    CartesianImpedanceControlMode = 1,
    JointImpedanceControlMode = 2,
    NoControlMode = 3,
}

/// `ClientCommandMode`.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    prost::Enumeration,
    serde::Serialize,
    serde::Deserialize,
)]
#[repr(i32)]
pub enum ClientCommandMode {
    NoCommandMode = 0,
    Position = 1,
    Wrench = 2,
    Torque = 3,
}

/// `OverlayType`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum OverlayType {
    NoOverlay = 0,
    Joint = 1,
    Cartesian = 2,
}

/// `FriIOType`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum FriIoType {
    Boolean = 0,
    Digital = 1,
    Analog = 2,
}

/// `FriIODirection`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum FriIoDirection {
    Input = 0,
    Output = 1,
}

/// `JointValues`: one value per joint, written unpacked like the vendor.
#[derive(Clone, PartialEq, prost::Message)]
pub struct JointValues {
    #[prost(double, repeated, packed = "false", tag = "1")]
    pub value: Vec<f64>,
}

/// `TimeStamp`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct TimeStamp {
    #[prost(uint32, optional, tag = "1")]
    pub sec: Option<u32>,
    #[prost(uint32, optional, tag = "2")]
    pub nanosec: Option<u32>,
}

/// `CartesianVector`: Fx Fy Fz Tx Ty Tz, written packed.
#[derive(Clone, PartialEq, prost::Message)]
pub struct CartesianVector {
    #[prost(double, repeated, tag = "1")]
    pub element: Vec<f64>,
}

/// `Checksum`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Checksum {
    #[prost(int32, optional, tag = "1")]
    pub crc32: Option<i32>,
}

/// `Transformation` (vendor-internal; carried but not interpreted).
#[derive(Clone, PartialEq, prost::Message)]
pub struct Transformation {
    #[prost(string, optional, tag = "1")]
    pub name: Option<String>,
    #[prost(double, repeated, tag = "2")]
    pub matrix: Vec<f64>,
    #[prost(message, optional, tag = "3")]
    pub timestamp: Option<TimeStamp>,
}

/// `FriIOValue` (carried but not interpreted).
#[derive(Clone, PartialEq, prost::Message)]
pub struct FriIoValue {
    #[prost(string, optional, tag = "1")]
    pub name: Option<String>,
    #[prost(enumeration = "FriIoType", optional, tag = "2")]
    pub r#type: Option<i32>,
    #[prost(enumeration = "FriIoDirection", optional, tag = "3")]
    pub direction: Option<i32>,
    #[prost(uint64, optional, tag = "4")]
    pub digital_value: Option<u64>,
    #[prost(double, optional, tag = "5")]
    pub analog_value: Option<f64>,
}

/// `MessageHeader`; all three fields are required.
#[derive(Clone, PartialEq, prost::Message)]
pub struct MessageHeader {
    #[prost(uint32, optional, tag = "1")]
    pub message_identifier: Option<u32>,
    #[prost(uint32, optional, tag = "2")]
    pub sequence_counter: Option<u32>,
    #[prost(uint32, optional, tag = "3")]
    pub reflected_sequence_counter: Option<u32>,
}

/// `ConnectionInfo`; `sessionState` and `quality` are required.
#[derive(Clone, PartialEq, prost::Message)]
pub struct ConnectionInfo {
    #[prost(enumeration = "SessionState", optional, tag = "1")]
    pub session_state: Option<i32>,
    #[prost(enumeration = "ConnectionQuality", optional, tag = "2")]
    pub quality: Option<i32>,
    #[prost(uint32, optional, tag = "3")]
    pub send_period: Option<u32>,
    #[prost(uint32, optional, tag = "4")]
    pub receive_multiplier: Option<u32>,
}

/// `RobotInfo`; `driveState` is written unpacked like the vendor.
#[derive(Clone, PartialEq, prost::Message)]
pub struct RobotInfo {
    #[prost(int32, optional, tag = "1")]
    pub number_of_joints: Option<i32>,
    #[prost(enumeration = "SafetyState", optional, tag = "2")]
    pub safety_state: Option<i32>,
    #[prost(enumeration = "DriveState", repeated, packed = "false", tag = "5")]
    pub drive_state: Vec<i32>,
    #[prost(enumeration = "OperationMode", optional, tag = "6")]
    pub operation_mode: Option<i32>,
    #[prost(enumeration = "ControlMode", optional, tag = "7")]
    pub control_mode: Option<i32>,
}

/// `MessageMonitorData`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct MessageMonitorData {
    #[prost(message, optional, tag = "1")]
    pub measured_joint_position: Option<JointValues>,
    #[prost(message, optional, tag = "2")]
    pub measured_torque: Option<JointValues>,
    #[prost(message, optional, tag = "3")]
    pub commanded_joint_position: Option<JointValues>,
    #[prost(message, optional, tag = "4")]
    pub commanded_torque: Option<JointValues>,
    #[prost(message, optional, tag = "5")]
    pub external_torque: Option<JointValues>,
    #[prost(message, repeated, tag = "8")]
    pub read_io_request: Vec<FriIoValue>,
    #[prost(message, optional, tag = "15")]
    pub timestamp: Option<TimeStamp>,
}

/// `MessageIpoData`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct MessageIpoData {
    #[prost(message, optional, tag = "1")]
    pub joint_position: Option<JointValues>,
    #[prost(enumeration = "ClientCommandMode", optional, tag = "10")]
    pub client_command_mode: Option<i32>,
    #[prost(enumeration = "OverlayType", optional, tag = "11")]
    pub overlay_type: Option<i32>,
    #[prost(double, optional, tag = "12")]
    pub tracking_performance: Option<f64>,
}

/// `MessageEndOf`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct MessageEndOf {
    #[prost(int32, optional, tag = "1")]
    pub message_length: Option<i32>,
    #[prost(message, optional, tag = "2")]
    pub message_checksum: Option<Checksum>,
}

/// `FRIMonitoringMessage` (controller → client).
#[derive(Clone, PartialEq, prost::Message)]
pub struct FriMonitoringMessage {
    #[prost(message, optional, tag = "1")]
    pub header: Option<MessageHeader>,
    #[prost(message, optional, tag = "2")]
    pub robot_info: Option<RobotInfo>,
    #[prost(message, optional, tag = "3")]
    pub monitor_data: Option<MessageMonitorData>,
    #[prost(message, optional, tag = "4")]
    pub connection_info: Option<ConnectionInfo>,
    #[prost(message, optional, tag = "5")]
    pub ipo_data: Option<MessageIpoData>,
    #[prost(message, repeated, tag = "6")]
    pub requested_transformations: Vec<Transformation>,
    #[prost(message, optional, tag = "15")]
    pub end_of_message_data: Option<MessageEndOf>,
}

/// `MessageCommandData`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct MessageCommandData {
    #[prost(message, optional, tag = "1")]
    pub joint_position: Option<JointValues>,
    #[prost(message, optional, tag = "2")]
    pub cartesian_wrench_feed_forward: Option<CartesianVector>,
    #[prost(message, optional, tag = "3")]
    pub joint_torque: Option<JointValues>,
    #[prost(message, repeated, tag = "4")]
    pub commanded_transformations: Vec<Transformation>,
    #[prost(message, repeated, tag = "5")]
    pub write_io_request: Vec<FriIoValue>,
}

/// `FRICommandMessage` (client → controller).
#[derive(Clone, PartialEq, prost::Message)]
pub struct FriCommandMessage {
    #[prost(message, optional, tag = "1")]
    pub header: Option<MessageHeader>,
    #[prost(message, optional, tag = "2")]
    pub command_data: Option<MessageCommandData>,
    #[prost(message, optional, tag = "15")]
    pub end_of_message_data: Option<MessageEndOf>,
}
