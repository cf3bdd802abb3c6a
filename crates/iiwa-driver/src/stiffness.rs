//! The stiffness channel: set Cartesian or joint impedance at run time.
//!
//! FRI carries no stiffness, so a second, application-level channel runs
//! beside it (paper Sec. VII: stiffness streamed with the joint positions).
//!
//! # Protocol (version 1)
//! - Transport: UDP, one JSON object per datagram (UTF-8, ≤ 1024 bytes).
//!   Default server port [`DEFAULT_STIFFNESS_PORT`] = 30300.
//! - Request, client → server:
//!   `{"version":1,"seq":N,"mode":"cartesian","stiffness":[kx,ky,kz,ka,kb,kc],"damping":[dx,dy,dz,da,db,dc]}`
//!   with translational stiffness in N/m (0–5000), rotational in N·m/rad
//!   (0–300) and damping ratios (0.1–1.0), or
//!   `{"version":1,"seq":N,"mode":"joint","stiffness":[7 × N·m/rad, 0–10000],"damping":[7 ratios, 0.1–1.0]}`.
//! - Reply, server → client (to the request's source address):
//!   `{"version":1,"seq":N,"accepted":true}` or
//!   `{"version":1,"seq":N,"accepted":false,"reason":"..."}`.
//! - `seq` is chosen by the client (incrementing); the server echoes it. A
//!   client retries a request whose reply did not arrive within its timeout;
//!   applying the same request twice is harmless (settings are absolute).
//! - The ranges follow the KUKA Sunrise impedance controllers' accepted ranges.

use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::{DriverError, Result};

/// Default UDP port of the stiffness channel server.
pub const DEFAULT_STIFFNESS_PORT: u16 = 30300;
/// Protocol version spoken by this crate.
pub const STIFFNESS_PROTOCOL_VERSION: u32 = 1;
const MAX_LEN: usize = 1024;

/// An impedance setting.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum ImpedanceRequest {
    /// Cartesian impedance at the end effector.
    Cartesian {
        /// x, y, z in N/m (0–5000), then a, b, c rotations in N·m/rad (0–300).
        stiffness: [f64; 6],
        /// Damping ratios per axis (0.1–1.0).
        damping: [f64; 6],
    },
    /// Joint impedance.
    Joint {
        /// Per joint, N·m/rad (0–10000).
        stiffness: [f64; 7],
        /// Damping ratios per joint (0.1–1.0).
        damping: [f64; 7],
    },
}

fn check_range(values: &[f64], lo: f64, hi: f64, what: &str) -> Result<()> {
    match values
        .iter()
        .position(|v| !(v.is_finite() && *v >= lo && *v <= hi))
    {
        Some(i) => Err(DriverError::StiffnessChannel {
            reason: format!("{what}[{i}] = {} outside [{lo}, {hi}]", values[i]),
        }),
        None => Ok(()),
    }
}

impl ImpedanceRequest {
    /// Checks the ranges documented in the module docs.
    ///
    /// # Errors
    /// `StiffnessChannel` naming the offending entry.
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::Cartesian { stiffness, damping } => {
                check_range(&stiffness[..3], 0.0, 5000.0, "stiffness")?;
                check_range(&stiffness[3..], 0.0, 300.0, "stiffness")?;
                check_range(damping, 0.1, 1.0, "damping")
            }
            Self::Joint { stiffness, damping } => {
                check_range(stiffness, 0.0, 10000.0, "stiffness")?;
                check_range(damping, 0.1, 1.0, "damping")
            }
        }
    }
}

/// One request datagram.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StiffnessMessage {
    /// Protocol version (1).
    pub version: u32,
    /// Client-chosen sequence number, echoed in the reply.
    pub seq: u32,
    /// The setting.
    #[serde(flatten)]
    pub request: ImpedanceRequest,
}

/// One reply datagram.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StiffnessAck {
    /// Protocol version (1).
    pub version: u32,
    /// The request's `seq`.
    pub seq: u32,
    /// Whether the setting was applied.
    pub accepted: bool,
    /// Why not, when rejected.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Parses and validates one request datagram.
///
/// # Errors
/// `StiffnessChannel` for bad JSON, a wrong version or out-of-range values.
pub fn parse_request(bytes: &[u8]) -> Result<StiffnessMessage> {
    if bytes.len() > MAX_LEN {
        return Err(DriverError::StiffnessChannel {
            reason: format!("datagram of {} bytes exceeds {MAX_LEN}", bytes.len()),
        });
    }
    let msg: StiffnessMessage =
        serde_json::from_slice(bytes).map_err(|e| DriverError::StiffnessChannel {
            reason: format!("bad request: {e}"),
        })?;
    if msg.version != STIFFNESS_PROTOCOL_VERSION {
        return Err(DriverError::StiffnessChannel {
            reason: format!("unsupported version {}", msg.version),
        });
    }
    msg.request.validate()?;
    Ok(msg)
}

/// Best-effort `seq` of a request that failed to parse, for the rejection reply.
fn salvage_seq(bytes: &[u8]) -> u32 {
    serde_json::from_slice::<serde_json::Value>(bytes)
        .ok()
        .and_then(|v| v.get("seq").and_then(serde_json::Value::as_u64))
        .and_then(|s| u32::try_from(s).ok())
        .unwrap_or(0)
}

/// The client side: sends settings and waits for the acknowledgement.
#[derive(Debug)]
pub struct StiffnessClient {
    socket: UdpSocket,
    server: SocketAddr,
    seq: u32,
    retries: u32,
}

impl StiffnessClient {
    /// Binds an ephemeral local port (same address family as `server`).
    /// `timeout` is the wait for one reply; `retries` extra attempts follow a timeout.
    ///
    /// # Errors
    /// `Io` when binding fails, `InvalidArgument` for a zero timeout.
    pub fn connect(server: SocketAddr, timeout: Duration, retries: u32) -> Result<Self> {
        if timeout.is_zero() {
            return Err(DriverError::argument("timeout", "must be positive"));
        }
        let local: SocketAddr = if server.is_ipv4() {
            SocketAddr::from(([0, 0, 0, 0], 0))
        } else {
            SocketAddr::from(([0u16; 8], 0))
        };
        let socket = UdpSocket::bind(local)
            .map_err(|e| DriverError::io("binding the stiffness client", Some(local), e))?;
        socket
            .set_read_timeout(Some(timeout))
            .map_err(|e| DriverError::io("setting the stiffness client timeout", None, e))?;
        Ok(Self {
            socket,
            server,
            seq: 0,
            retries,
        })
    }

    /// Sends `request` and returns the server's reply (accepted or not).
    ///
    /// # Errors
    /// `StiffnessChannel` when the request is invalid locally or no reply
    /// arrives after all retries; `Io` for socket failures.
    pub fn send(&mut self, request: &ImpedanceRequest) -> Result<StiffnessAck> {
        request.validate()?;
        self.seq = self.seq.wrapping_add(1);
        let msg = StiffnessMessage {
            version: STIFFNESS_PROTOCOL_VERSION,
            seq: self.seq,
            request: *request,
        };
        let bytes = serde_json::to_vec(&msg).map_err(|e| DriverError::StiffnessChannel {
            reason: e.to_string(),
        })?;
        let mut buf = [0u8; MAX_LEN];
        for _ in 0..=self.retries {
            self.socket.send_to(&bytes, self.server).map_err(|e| {
                DriverError::io("sending a stiffness request", Some(self.server), e)
            })?;
            loop {
                match self.socket.recv_from(&mut buf) {
                    Ok((n, _)) => {
                        let Ok(ack) =
                            serde_json::from_slice::<StiffnessAck>(buf.get(..n).unwrap_or(&[]))
                        else {
                            continue;
                        };
                        if ack.seq == self.seq {
                            return Ok(ack);
                        }
                    }
                    Err(e)
                        if matches!(
                            e.kind(),
                            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                        ) =>
                    {
                        break
                    }
                    Err(e) => {
                        return Err(DriverError::io(
                            "receiving a stiffness reply",
                            Some(self.server),
                            e,
                        ))
                    }
                }
            }
        }
        Err(DriverError::StiffnessChannel {
            reason: format!(
                "no reply from {} after {} attempts",
                self.server,
                self.retries + 1
            ),
        })
    }
}

/// The server side (robot application or `fri-sim`): non-blocking polling.
#[derive(Debug)]
pub struct StiffnessServer {
    socket: UdpSocket,
    rejected: u64,
}

impl StiffnessServer {
    /// Binds `addr` (port 0 for an ephemeral port) in non-blocking mode.
    ///
    /// # Errors
    /// `Io` when binding fails.
    pub fn bind(addr: SocketAddr) -> Result<Self> {
        let socket = UdpSocket::bind(addr)
            .map_err(|e| DriverError::io("binding the stiffness server", Some(addr), e))?;
        socket.set_nonblocking(true).map_err(|e| {
            DriverError::io("making the stiffness server non-blocking", Some(addr), e)
        })?;
        Ok(Self {
            socket,
            rejected: 0,
        })
    }

    /// The bound address.
    ///
    /// # Errors
    /// `Io` if the OS cannot report it.
    pub fn local_addr(&self) -> Result<SocketAddr> {
        self.socket
            .local_addr()
            .map_err(|e| DriverError::io("reading the stiffness server address", None, e))
    }

    /// Requests rejected so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Handles all pending requests, replies to each, and returns the last
    /// valid setting (if any arrived).
    ///
    /// # Errors
    /// `Io` for socket failures other than "nothing pending".
    pub fn poll(&mut self) -> Result<Option<ImpedanceRequest>> {
        let mut buf = [0u8; MAX_LEN + 1];
        let mut latest = None;
        loop {
            let (n, from) = match self.socket.recv_from(&mut buf) {
                Ok(v) => v,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(latest),
                Err(e) => return Err(DriverError::io("receiving a stiffness request", None, e)),
            };
            let bytes = buf.get(..n).unwrap_or(&[]);
            let ack = match parse_request(bytes) {
                Ok(msg) => {
                    latest = Some(msg.request);
                    StiffnessAck {
                        version: STIFFNESS_PROTOCOL_VERSION,
                        seq: msg.seq,
                        accepted: true,
                        reason: None,
                    }
                }
                Err(e) => {
                    self.rejected += 1;
                    StiffnessAck {
                        version: STIFFNESS_PROTOCOL_VERSION,
                        seq: salvage_seq(bytes),
                        accepted: false,
                        reason: Some(e.to_string()),
                    }
                }
            };
            if let Ok(reply) = serde_json::to_vec(&ack) {
                // A lost reply is the client's to retry; do not fail the server.
                let _ = self.socket.send_to(&reply, from);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_json_shape_is_the_documented_one() {
        let msg = StiffnessMessage {
            version: 1,
            seq: 7,
            request: ImpedanceRequest::Cartesian {
                stiffness: [1000.0, 1000.0, 500.0, 100.0, 100.0, 100.0],
                damping: [0.7; 6],
            },
        };
        let s = serde_json::to_string(&msg).unwrap();
        assert!(s.contains("\"mode\":\"cartesian\""), "{s}");
        assert_eq!(parse_request(s.as_bytes()).unwrap(), msg);
    }

    #[test]
    fn invalid_requests_are_rejected() {
        assert!(parse_request(b"{").is_err());
        let bad = r#"{"version":1,"seq":1,"mode":"joint","stiffness":[1,2,3,4,5,6,-7],"damping":[0.7,0.7,0.7,0.7,0.7,0.7,0.7]}"#;
        assert!(parse_request(bad.as_bytes()).is_err());
        let v2 = r#"{"version":2,"seq":1,"mode":"joint","stiffness":[1,2,3,4,5,6,7],"damping":[0.7,0.7,0.7,0.7,0.7,0.7,0.7]}"#;
        assert!(parse_request(v2.as_bytes()).is_err());
        assert_eq!(salvage_seq(bad.as_bytes()), 1);
    }

    #[test]
    fn client_and_server_talk_over_loopback() {
        let mut server = StiffnessServer::bind("127.0.0.1:0".parse().unwrap()).unwrap();
        let addr = server.local_addr().unwrap();
        let handle = std::thread::spawn(move || {
            let mut got = Vec::new();
            for _ in 0..400 {
                if let Some(r) = server.poll().unwrap() {
                    got.push(r);
                    // Requests arriving together are coalesced: the last one wins.
                    if matches!(r, ImpedanceRequest::Cartesian { .. }) {
                        break;
                    }
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            got
        });
        let mut client = StiffnessClient::connect(addr, Duration::from_millis(500), 3).unwrap();
        let joint = ImpedanceRequest::Joint {
            stiffness: [800.0; 7],
            damping: [0.7; 7],
        };
        assert!(client.send(&joint).unwrap().accepted);
        let cart = ImpedanceRequest::Cartesian {
            stiffness: [2000.0, 2000.0, 2000.0, 200.0, 200.0, 200.0],
            damping: [1.0; 6],
        };
        assert!(client.send(&cart).unwrap().accepted);
        let got = handle.join().unwrap();
        assert_eq!(got.last(), Some(&cart));
        assert!(got.len() <= 2 && (got.len() == 1 || got[0] == joint));
    }
}
