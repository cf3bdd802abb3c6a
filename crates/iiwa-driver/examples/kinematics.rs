//! Forward kinematics and Jacobian of the iiwa 14 flange for given joint vectors.
//!
//! ```text
//! cargo run -p iiwa-driver --example kinematics -- [--input FILE] [--out DIR]
//! echo '[[0,0,0,0,0,0,0]]' | cargo run -p iiwa-driver --example kinematics
//! ```
//!
//! Reads a JSON array of 7-element joint vectors (rad) from `--input FILE` or
//! stdin; with no input (a terminal or empty stdin) it uses the five check
//! configurations of `iiwa14.md`. Writes to stdout a JSON array with, per
//! vector, `{"q", "position": [x, y, z], "rotation": 3×3 row-major,
//! "jacobian": 6 rows × 7 (linear rows first, base axes)}` for the flange, and
//! the same file to `DIR/kinematics.json` with `--out`. A short summary goes
//! to stderr.

use std::io::{IsTerminal, Read};

use anyhow::{bail, Context, Result};
use iiwa_driver::kinematics::{ArmKinematics, EndFrame};
use iiwa_driver::JointVector;
use serde::Serialize;

#[derive(Serialize)]
struct FlangeKinematics {
    q: [f64; 7],
    position: [f64; 3],
    rotation: [[f64; 3]; 3],
    jacobian: [[f64; 7]; 6],
}

fn check_configurations() -> Vec<[f64; 7]> {
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 90.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0],
        [10.0, -20.0, 30.0, -40.0, 50.0, 60.0, -70.0],
        [-45.0, 60.0, -120.0, 90.0, 150.0, -100.0, 170.0],
    ]
    .into_iter()
    .map(|q| q.map(f64::to_radians))
    .collect()
}

fn main() -> Result<()> {
    let mut input = None;
    let mut out_dir = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--input" => input = Some(args.next().context("--input needs a file")?),
            "--out" => out_dir = Some(args.next().context("--out needs a directory")?),
            other => bail!("unknown argument `{other}` (use --input FILE, --out DIR)"),
        }
    }
    let text = match &input {
        Some(path) => std::fs::read_to_string(path).with_context(|| format!("reading {path}"))?,
        None if std::io::stdin().is_terminal() => String::new(),
        None => {
            let mut s = String::new();
            std::io::stdin()
                .read_to_string(&mut s)
                .context("reading stdin")?;
            s
        }
    };
    let configs: Vec<Vec<f64>> = if text.trim().is_empty() {
        eprintln!("no input: using the five check configurations of iiwa14.md");
        check_configurations()
            .into_iter()
            .map(|q| q.to_vec())
            .collect()
    } else {
        serde_json::from_str(&text).context("input must be a JSON array of 7-element arrays")?
    };
    let arm = ArmKinematics::iiwa14()?;
    let mut results = Vec::with_capacity(configs.len());
    for (k, q) in configs.iter().enumerate() {
        if q.len() != 7 {
            bail!("entry {k} has {} values, expected 7", q.len());
        }
        if q.iter().any(|x| !x.is_finite()) {
            bail!("entry {k} has a non-finite value");
        }
        let qv = JointVector::from_column_slice(q);
        let pj = arm.pose_jacobian(&qv, EndFrame::Flange);
        results.push(FlangeKinematics {
            q: std::array::from_fn(|i| q[i]),
            position: [pj.position.x, pj.position.y, pj.position.z],
            rotation: std::array::from_fn(|i| std::array::from_fn(|j| pj.rotation[(i, j)])),
            jacobian: std::array::from_fn(|i| std::array::from_fn(|j| pj.jacobian[(i, j)])),
        });
    }
    let json = serde_json::to_string_pretty(&results)?;
    println!("{json}");
    if let Some(dir) = out_dir {
        std::fs::create_dir_all(&dir)?;
        let path = std::path::Path::new(&dir).join("kinematics.json");
        std::fs::write(&path, &json)?;
        eprintln!("wrote {}", path.display());
    }
    for r in &results {
        eprintln!(
            "q = {:>8.3?} rad -> flange ({:9.3}, {:9.3}, {:9.3}) mm",
            r.q,
            r.position[0] * 1e3,
            r.position[1] * 1e3,
            r.position[2] * 1e3
        );
    }
    Ok(())
}
