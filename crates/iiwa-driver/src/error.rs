//! The crate's one error type.

use std::net::SocketAddr;

/// Everything that can go wrong in `iiwa-driver`: malformed FRI datagrams,
/// invalid settings, bad user input (NaN, wrong sizes), URDF problems and I/O.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DriverError {
    /// A datagram larger than the FRI maximum of 1500 bytes.
    #[error("datagram of {len} bytes exceeds the FRI maximum of 1500 bytes")]
    DatagramTooLong {
        /// Received length in bytes (at least 1501).
        len: usize,
    },
    /// The datagram ends inside a protobuf field (tag, length or payload).
    #[error("datagram truncated: field starting at byte {offset} runs past the end ({len} bytes)")]
    Truncated {
        /// Byte offset of the field that is cut off.
        offset: usize,
        /// Datagram length in bytes.
        len: usize,
    },
    /// The bytes are not a valid protobuf encoding of the expected message.
    #[error("malformed FRI message: {reason}")]
    Malformed {
        /// The protobuf decoder's explanation.
        reason: String,
    },
    /// `MessageHeader.messageIdentifier` is not the one expected for this direction.
    #[error("wrong message identifier {found:#x}, expected {expected:#x}")]
    WrongMessageId {
        /// Identifier required (0x245142 monitoring, 0x34001 command).
        expected: u32,
        /// Identifier found in the datagram.
        found: u32,
    },
    /// A field the protocol (or this driver) requires is absent.
    #[error("required field `{field}` is missing")]
    MissingField {
        /// Dotted protobuf path of the field.
        field: &'static str,
    },
    /// A joint array does not have one entry per joint.
    #[error("field `{field}` has {found} entries, expected {expected}")]
    WrongJointCount {
        /// Dotted protobuf path (or parameter name) of the field.
        field: &'static str,
        /// Entries required.
        expected: usize,
        /// Entries found.
        found: usize,
    },
    /// A floating-point value is NaN or infinite.
    #[error("field `{field}` entry {index} is not finite")]
    NonFinite {
        /// Dotted protobuf path (or parameter name) of the field.
        field: &'static str,
        /// Index of the offending entry.
        index: usize,
    },
    /// An enumeration field carries a number outside the protocol's range.
    #[error("field `{field}` has unknown enumeration value {value}")]
    UnknownEnumValue {
        /// Dotted protobuf path of the field.
        field: &'static str,
        /// Value found.
        value: i32,
    },
    /// A message could not be encoded into the 1500-byte datagram buffer.
    #[error("cannot encode FRI message: {reason}")]
    Encode {
        /// The encoder's explanation.
        reason: String,
    },
    /// A settings struct failed `validate()`.
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting {
        /// Name of the setting.
        name: &'static str,
        /// Why it was rejected.
        reason: String,
    },
    /// A function argument is out of its domain (e.g. non-positive stiffness).
    #[error("invalid argument `{name}`: {reason}")]
    InvalidArgument {
        /// Name of the argument.
        name: &'static str,
        /// Why it was rejected.
        reason: String,
    },
    /// The URDF text could not be parsed or does not describe a 7-joint serial chain.
    #[error("URDF error: {reason}")]
    Urdf {
        /// What was wrong.
        reason: String,
    },
    /// The stiffness channel received or produced an invalid request.
    #[error("stiffness channel: {reason}")]
    StiffnessChannel {
        /// What was wrong.
        reason: String,
    },
    /// The QP solver could not be set up.
    #[error("QP setup failed: {reason}")]
    QpSetup {
        /// Clarabel's explanation.
        reason: String,
    },
    /// A socket operation failed.
    #[error("I/O error on {context}: {source}")]
    Io {
        /// What the driver was doing.
        context: &'static str,
        /// Address involved, when known.
        addr: Option<SocketAddr>,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
}

impl DriverError {
    /// Wraps an I/O error with what the driver was doing.
    pub(crate) fn io(
        context: &'static str,
        addr: Option<SocketAddr>,
        source: std::io::Error,
    ) -> Self {
        Self::Io {
            context,
            addr,
            source,
        }
    }

    /// `InvalidSetting` with a formatted reason.
    pub(crate) fn setting(name: &'static str, reason: impl Into<String>) -> Self {
        Self::InvalidSetting {
            name,
            reason: reason.into(),
        }
    }

    /// `InvalidArgument` with a formatted reason.
    pub(crate) fn argument(name: &'static str, reason: impl Into<String>) -> Self {
        Self::InvalidArgument {
            name,
            reason: reason.into(),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = DriverError> = std::result::Result<T, E>;
