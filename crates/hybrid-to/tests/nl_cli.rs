//! The `hybrid-to-nl` executable under the AMPL solver protocol.

use std::path::PathBuf;
use std::process::Command;

const PYOMO_HS71: &str = include_str!("peers/data/pyomo_hs71.nl");

fn exe() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hybrid-to-nl"));
    c.env_remove("HYBRID_TO_NL_OPTIONS");
    c
}

fn scratch(name: &str, contents: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hybrid-to-nl-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.nl"));
    std::fs::write(&path, contents).unwrap();
    path
}

/// (message lines, duals, primal, solve_result_num) of a `.sol` file.
fn read_sol(path: &std::path::Path) -> (Vec<String>, Vec<f64>, Vec<f64>, u32) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let mut message = Vec::new();
    for l in lines.by_ref() {
        if l == "Options" {
            break;
        }
        if !l.is_empty() {
            message.push(l.to_string());
        }
    }
    let nopts: usize = lines.next().unwrap().parse().unwrap();
    let mut z: Vec<usize> = Vec::new();
    for _ in 0..nopts + 4 {
        z.push(lines.next().unwrap().parse().unwrap());
    }
    let (nd, nx) = (z[nopts + 1], z[nopts + 3]);
    let duals = (0..nd)
        .map(|_| lines.next().unwrap().parse().unwrap())
        .collect();
    let primal = (0..nx)
        .map(|_| lines.next().unwrap().parse().unwrap())
        .collect();
    let objno: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    assert_eq!(objno[0], "objno");
    (message, duals, primal, objno[2].parse().unwrap())
}

#[test]
fn solves_a_pyomo_file_and_writes_the_sol_file() {
    let nl = scratch("hs71", PYOMO_HS71);
    let out = exe().arg(&nl).arg("-AMPL").output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    assert!(stdout.contains("Optimal Solution Found"), "{stdout}");
    let (message, duals, x, code) = read_sol(&nl.with_extension("sol"));
    assert_eq!(code, 0);
    assert!(message[0].starts_with("hybrid-to-nl"));
    assert_eq!((duals.len(), x.len()), (4, 4));
    let f = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2];
    assert!((f - 17.0140173).abs() < 1e-6, "{f}");
    // The active constraints' duals: c1 (>= 25) is active with a positive
    // AMPL dual (raising its bound raises the optimum), c3 and c4 are inactive.
    assert!(
        duals[0] > 0.0 && duals[2].abs() < 1e-6 && duals[3].abs() < 1e-6,
        "{duals:?}"
    );
}

#[test]
fn options_from_environment_and_command_line() {
    let nl = scratch("opts", PYOMO_HS71);
    let out = exe()
        .arg(&nl)
        .arg("-AMPL")
        .arg("max_iter=1")
        .env(
            "HYBRID_TO_NL_OPTIONS",
            "algorithm=sqp max_iter=500 print_level=1",
        )
        .output()
        .unwrap();
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("Maximum Number of Iterations"), "{stdout}");
    assert!(stdout.lines().count() > 1, "print_level=1 adds statistics");
    let (_, _, _, code) = read_sol(&nl.with_extension("sol"));
    assert_eq!(code, 400);
    let sqp = exe()
        .arg(&nl)
        .arg("-AMPL")
        .arg("algorithm=sqp")
        .output()
        .unwrap();
    assert!(sqp.status.success());
    let stdout = String::from_utf8_lossy(&sqp.stdout);
    assert!(stdout.contains("SQP"), "{stdout}");
}

#[test]
fn bad_input_fails_with_a_message() {
    let nl = scratch("badopt", PYOMO_HS71);
    let out = exe().arg(&nl).arg("-AMPL").arg("tol=-1").output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("tol"));
    let integer = PYOMO_HS71.replace(" 0 0 0 0 0 \t# discrete", " 0 2 0 0 0 \t# discrete");
    let nl = scratch("integer", &integer);
    let out = exe().arg(&nl).arg("-AMPL").output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("integer"));
    let out = exe().arg("/nonexistent/x.nl").output().unwrap();
    assert!(!out.status.success());
    let out = exe().output().unwrap();
    assert!(!out.status.success());
}
