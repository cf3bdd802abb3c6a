//! `fri-sim`: a simulated KUKA Sunrise controller speaking FRI over UDP.
//!
//! ```text
//! fri-sim --client HOST:PORT --period-ms P --duration-s D [--json FILE]
//!         [--multiplier N] [--lateness-cycles L] [--bind ADDR] [--stiffness-port PORT]
//! ```
//!
//! Sends monitoring messages to the client at the given period, runs the FRI
//! session states, simulates a joint-impedance iiwa 14 following the client's
//! commands, ends with IDLE after the duration and prints a JSON summary to
//! stdout (and to FILE with `--json`). With `--stiffness-port` it also serves
//! the stiffness channel (see the crate README) on that UDP port.

use std::net::{SocketAddr, ToSocketAddrs};
use std::process::ExitCode;

use iiwa_driver::fri::sim::{SimController, SimSettings};

const USAGE: &str = "usage: fri-sim --client HOST:PORT --period-ms P --duration-s D [--json FILE] \
[--multiplier N] [--lateness-cycles L] [--bind ADDR] [--stiffness-port PORT]";

struct Args {
    settings: SimSettings,
    json: Option<String>,
}

fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    s.to_socket_addrs()
        .map_err(|e| format!("bad address `{s}`: {e}"))?
        .next()
        .ok_or_else(|| format!("address `{s}` resolves to nothing"))
}

fn parse_args() -> Result<Args, String> {
    let mut settings = SimSettings::default();
    let mut json = None;
    let mut client_given = false;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--client" => {
                settings.client_addr = parse_addr(&value()?)?;
                client_given = true;
            }
            "--period-ms" => {
                settings.period_ms = value()?.parse().map_err(|e| format!("--period-ms: {e}"))?
            }
            "--duration-s" => {
                settings.duration_s = value()?.parse().map_err(|e| format!("--duration-s: {e}"))?
            }
            "--multiplier" => {
                settings.receive_multiplier =
                    value()?.parse().map_err(|e| format!("--multiplier: {e}"))?
            }
            "--lateness-cycles" => {
                settings.session.lateness_cycles = value()?
                    .parse()
                    .map_err(|e| format!("--lateness-cycles: {e}"))?
            }
            "--bind" => settings.bind_addr = parse_addr(&value()?)?,
            "--stiffness-port" => {
                let port: u16 = value()?
                    .parse()
                    .map_err(|e| format!("--stiffness-port: {e}"))?;
                settings.stiffness_bind = Some(SocketAddr::from(([0, 0, 0, 0], port)));
            }
            "--json" => json = Some(value()?),
            "-h" | "--help" => return Err(USAGE.to_string()),
            other => return Err(format!("unknown argument `{other}`\n{USAGE}")),
        }
    }
    if !client_given {
        return Err(format!("--client is required\n{USAGE}"));
    }
    settings.validate().map_err(|e| e.to_string())?;
    Ok(Args { settings, json })
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(msg) => {
            eprintln!("{msg}");
            return ExitCode::from(2);
        }
    };
    let result = SimController::new(args.settings).and_then(|mut sim| {
        if let Ok(Some(addr)) = sim.stiffness_addr() {
            eprintln!("fri-sim: stiffness channel on {addr}");
        }
        sim.run()
    });
    let summary = match result {
        Ok(s) => s,
        Err(e) => {
            eprintln!("fri-sim: {e}");
            return ExitCode::FAILURE;
        }
    };
    let text = match serde_json::to_string_pretty(&summary) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("fri-sim: cannot serialise the summary: {e}");
            return ExitCode::FAILURE;
        }
    };
    println!("{text}");
    if let Some(path) = args.json {
        if let Err(e) = std::fs::write(&path, &text) {
            eprintln!("fri-sim: cannot write {path}: {e}");
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}
