//! Mutated and truncated `.nl` files never panic the reader: each gives a
//! model or a typed error with a line (text) or byte offset (binary).

use hybrid_to::nl::{read_nl, NlError};
use proptest::prelude::*;

const PYOMO_HS71: &str = include_str!("peers/data/pyomo_hs71.nl");

/// The Pyomo file's problem in the binary encoding (hand-encoded).
fn binary_file() -> Vec<u8> {
    let mut out =
        b"b3 1 1 0\n 2 1 1 0 0\n 1 1\n 0 0\n 2 2 2\n 0 0 0 1\n 0 0 0 0 0\n 2 2\n 0 0\n 1 0 0 0 0\n"
            .to_vec();
    let int = |out: &mut Vec<u8>, v: i32| out.extend(v.to_le_bytes());
    let dbl = |out: &mut Vec<u8>, v: f64| out.extend(v.to_le_bytes());
    // V2: x0 * x1 with one linear term 2 x0.
    out.push(b'V');
    int(&mut out, 2);
    int(&mut out, 1);
    int(&mut out, 0);
    int(&mut out, 0);
    dbl(&mut out, 2.0);
    out.push(b'o');
    int(&mut out, 2);
    out.push(b'v');
    int(&mut out, 0);
    out.push(b'v');
    int(&mut out, 1);
    // C0: sin(v2)
    out.push(b'C');
    int(&mut out, 0);
    out.push(b'o');
    int(&mut out, 41);
    out.push(b'v');
    int(&mut out, 2);
    // O0 min: o54 3 (v2, x1^2, 1.5)
    out.push(b'O');
    int(&mut out, 0);
    int(&mut out, 0);
    out.push(b'o');
    int(&mut out, 54);
    int(&mut out, 3);
    out.push(b'v');
    int(&mut out, 2);
    out.push(b'o');
    int(&mut out, 5);
    out.push(b'v');
    int(&mut out, 1);
    out.push(b'n');
    dbl(&mut out, 2.0);
    out.push(b's');
    out.extend(3i16.to_le_bytes());
    out.push(b'r');
    out.push(b'0');
    dbl(&mut out, -1.0);
    dbl(&mut out, 1.0);
    out.push(b'b');
    out.push(b'2');
    dbl(&mut out, 0.0);
    out.push(b'3');
    out.push(b'k');
    int(&mut out, 1);
    int(&mut out, 1);
    out.push(b'J');
    int(&mut out, 0);
    int(&mut out, 2);
    int(&mut out, 0);
    dbl(&mut out, 0.0);
    int(&mut out, 1);
    dbl(&mut out, 0.0);
    out
}

fn assert_typed(result: Result<hybrid_to::nl::NlModel, NlError>, binary: bool) {
    match result {
        Ok(m) => {
            // Whatever was read must be consistent.
            assert_eq!(m.problem.x0.len(), m.problem.n);
            assert_eq!(m.problem.x_lower.len(), m.problem.n);
            let _ = m.problem.objective_at(&m.problem.x0);
            let _ = m.problem.constraints_at(&m.problem.x0);
        }
        Err(NlError::Text { line, .. }) => assert!(line >= 1),
        Err(NlError::Binary { offset, .. }) => assert!(binary && offset > 0),
        Err(NlError::Unsupported { .. }) => {}
        Err(other) => panic!("unexpected error kind {other:?}"),
    }
}

#[test]
fn the_unmutated_files_read() {
    assert!(read_nl(PYOMO_HS71.as_bytes()).is_ok());
    let m = read_nl(&binary_file()).unwrap();
    let x = [0.5, 2.0];
    let v2 = 0.5 * 2.0 + 2.0 * 0.5;
    assert_eq!(m.problem.objective_at(&x), v2 + 4.0 + 3.0);
    assert_eq!(m.problem.constraints_at(&x), vec![v2.sin()]);
}

#[test]
fn every_truncation_of_the_text_file_is_an_error_or_a_prefix_model() {
    let data = PYOMO_HS71.as_bytes();
    for len in 0..data.len() {
        assert_typed(read_nl(&data[..len]), false);
    }
}

#[test]
fn every_truncation_of_the_binary_file_is_typed() {
    let data = binary_file();
    let mut read = 0;
    for len in 0..data.len() {
        let r = read_nl(&data[..len]);
        read += usize::from(r.is_ok());
        assert_typed(r, true);
    }
    // Only cuts at the boundaries of the two optional trailing segments read.
    assert_eq!(read, 2);
}

proptest! {
    #[test]
    fn mutated_text_files_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6)
    ) {
        let mut data = PYOMO_HS71.as_bytes().to_vec();
        for (i, b) in edits {
            let k = i.index(data.len());
            data[k] = b;
        }
        assert_typed(read_nl(&data), false);
    }

    #[test]
    fn mutated_binary_files_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6)
    ) {
        let mut data = binary_file();
        for (i, b) in edits {
            let k = i.index(data.len());
            data[k] = b;
        }
        assert_typed(read_nl(&data), true);
    }

    #[test]
    fn text_files_with_lines_dropped_never_panic(drop in any::<prop::sample::Index>()) {
        let lines: Vec<&str> = PYOMO_HS71.lines().collect();
        let k = drop.index(lines.len());
        let text: String = lines
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != k)
            .map(|(_, l)| format!("{l}\n"))
            .collect();
        assert_typed(read_nl(text.as_bytes()), false);
    }
}
