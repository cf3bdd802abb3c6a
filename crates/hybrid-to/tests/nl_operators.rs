//! Every supported `.nl` operator on hand-written files, in both encodings,
//! and the rejection of unsupported constructs.

use hybrid_to::nl::{read_nl, NlError, Sense};

const X: [f64; 2] = [0.7, 0.3];

/// A text `.nl` file of 2 free variables at `X`, no constraint, and the
/// objective given as expression lines.
fn text_model(objective: &str, maximize: bool) -> String {
    format!(
        "g3 1 1 0\n 2 0 1 0 0\n 0 1\n 0 0\n 0 2 0\n 0 0 0 1\n 0 0 0 0 0\n 0 2\n 0 0\n 0 0 0 0 0\n\
         O0 {}\n{objective}\nx2\n0 {}\n1 {}\nb\n3\n3\n",
        u8::from(maximize),
        X[0],
        X[1]
    )
}

/// One expression item in both encodings.
enum Item {
    Op(u32),
    Num(f64),
    Var(u32),
    Count(u32),
}

fn text_expr(items: &[Item]) -> String {
    items
        .iter()
        .map(|i| match i {
            Item::Op(k) => format!("o{k}"),
            Item::Num(v) => format!("n{v}"),
            Item::Var(k) => format!("v{k}"),
            Item::Count(k) => format!("{k}"),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn binary_model(items: &[Item]) -> Vec<u8> {
    let mut out =
        b"b3 1 1 0\n 2 0 1 0 0\n 0 1\n 0 0\n 0 2 0\n 0 0 0 1\n 0 0 0 0 0\n 0 2\n 0 0\n 0 0 0 0 0\n"
            .to_vec();
    out.push(b'O');
    out.extend(0i32.to_le_bytes());
    out.extend(0i32.to_le_bytes());
    for i in items {
        match i {
            Item::Op(k) => {
                out.push(b'o');
                out.extend((*k as i32).to_le_bytes());
            }
            Item::Num(v) => {
                out.push(b'n');
                out.extend(v.to_le_bytes());
            }
            Item::Var(k) => {
                out.push(b'v');
                out.extend((*k as i32).to_le_bytes());
            }
            Item::Count(k) => out.extend((*k as i32).to_le_bytes()),
        }
    }
    out.push(b'x');
    out.extend(2i32.to_le_bytes());
    for (j, v) in X.iter().enumerate() {
        out.extend((j as i32).to_le_bytes());
        out.extend(v.to_le_bytes());
    }
    out.push(b'b');
    out.extend([b'3', b'3']);
    out
}

fn check(items: &[Item], expected: f64, what: &str) {
    let text = text_model(&text_expr(items), false);
    let model = read_nl(text.as_bytes()).unwrap_or_else(|e| panic!("{what} (text): {e}"));
    let f = model.problem.objective_at(&model.problem.x0);
    assert!(
        (f - expected).abs() <= 1e-14 * expected.abs().max(1.0),
        "{what} (text): {f} vs {expected}"
    );
    let bin = binary_model(items);
    let model = read_nl(&bin).unwrap_or_else(|e| panic!("{what} (binary): {e}"));
    assert!(model.header.binary);
    let f = model.problem.objective_at(&model.problem.x0);
    assert!(
        (f - expected).abs() <= 1e-14 * expected.abs().max(1.0),
        "{what} (binary): {f} vs {expected}"
    );
}

#[test]
fn binary_operators() {
    use Item::*;
    let (a, b) = (X[0], X[1]);
    let cases: [(u32, f64, &str); 7] = [
        (0, a + b, "plus"),
        (1, a - b, "minus"),
        (2, a * b, "mult"),
        (3, a / b, "div"),
        (5, a.powf(b), "pow"),
        (48, a.atan2(b), "atan2"),
        (76, a.powf(b), "x^c form"),
    ];
    for (op, expected, what) in cases {
        check(&[Op(op), Var(0), Var(1)], expected, what);
    }
    check(&[Op(78), Num(2.5), Var(0)], 2.5f64.powf(a), "c^x");
    check(&[Op(76), Var(0), Num(3.0)], a.powi(3), "x^3");
}

#[test]
fn unary_operators() {
    use Item::*;
    let a = X[0];
    let cases: [(u32, f64, &str); 19] = [
        (15, a.abs(), "abs"),
        (16, -a, "neg"),
        (37, a.tanh(), "tanh"),
        (38, a.tan(), "tan"),
        (39, a.sqrt(), "sqrt"),
        (40, a.sinh(), "sinh"),
        (41, a.sin(), "sin"),
        (42, a.log10(), "log10"),
        (43, a.ln(), "log"),
        (44, a.exp(), "exp"),
        (45, a.cosh(), "cosh"),
        (46, a.cos(), "cos"),
        (47, a.atanh(), "atanh"),
        (49, a.atan(), "atan"),
        (50, a.asinh(), "asinh"),
        (51, a.asin(), "asin"),
        (53, a.acos(), "acos"),
        (77, a * a, "square"),
        (16, -a, "neg again"),
    ];
    for (op, expected, what) in cases {
        check(&[Op(op), Var(0)], expected, what);
    }
    // acosh needs an argument >= 1.
    check(
        &[Op(52), Op(0), Var(0), Num(1.5)],
        (a + 1.5).acosh(),
        "acosh",
    );
}

#[test]
fn sums_numbers_and_nesting() {
    use Item::*;
    let (a, b) = (X[0], X[1]);
    check(
        &[
            Op(54),
            Count(4),
            Var(0),
            Var(1),
            Num(-2.0),
            Op(2),
            Var(0),
            Var(1),
        ],
        a + b - 2.0 + a * b,
        "sumlist",
    );
    check(&[Num(3.25)], 3.25, "constant objective");
    check(
        &[
            Op(3),
            Op(44),
            Op(16),
            Var(1),
            Op(0),
            Num(1.0),
            Op(5),
            Var(0),
            Num(2.0),
        ],
        (-b).exp() / (1.0 + a * a),
        "nested",
    );
}

#[test]
fn short_and_long_constants_in_text() {
    let text = text_model("o0\ns3\nl-4", false);
    let m = read_nl(text.as_bytes()).unwrap();
    assert_eq!(m.problem.objective_at(&m.problem.x0), -1.0);
}

#[test]
fn maximisation_and_linear_objective_part() {
    let text = text_model("o2\nv0\nv1", true).replace("b\n3\n3\n", "b\n3\n3\nG0 2\n0 2\n1 -1\n");
    let m = read_nl(text.as_bytes()).unwrap();
    assert_eq!(m.problem.sense, Sense::Maximize);
    let f = m.problem.objective_at(&X);
    assert!((f - (X[0] * X[1] + 2.0 * X[0] - X[1])).abs() < 1e-15);
}

#[test]
fn constraints_ranges_common_expressions_and_duals() {
    // v2 = 3 x0 + x1^2; c0: v2 + x0 in [1, 4]; c1: x0 - x1 = 0.5 (linear only);
    // c2: free; initial duals for c0 and c1.
    let text =
        "g3 1 1 0\n 2 3 1 1 1\n 1 1\n 0 0\n 2 2 2\n 0 0 0 1\n 0 0 0 0 0\n 5 2\n 0 0\n 1 0 0 0 0\n\
V2 1 0\n0 3\no5\nv1\nn2\n\
C0\nv2\nC1\nn0\nC2\no2\nv0\nv2\n\
O0 0\no0\nv2\nn10\n\
d2\n0 1.5\n1 -2\n\
x2\n0 1\n1 2\n\
r\n0 1 4\n4 0.5\n3\n\
b\n2 0\n1 5\n\
k1\n2\n\
J0 1\n0 1\nJ1 2\n0 1\n1 -1\nJ2 2\n0 0\n1 0\n\
G0 1\n0 0\n";
    let m = read_nl(text.as_bytes()).unwrap();
    let p = &m.problem;
    assert_eq!(p.n, 2);
    let v2 = 3.0 + 4.0;
    assert_eq!(p.objective_at(&p.x0), v2 + 10.0);
    assert_eq!(p.constraints_at(&p.x0), vec![v2 + 1.0, 1.0 - 2.0, 1.0 * v2]);
    let c = &p.constraints;
    assert_eq!((c[0].lower, c[0].upper), (1.0, 4.0));
    assert_eq!((c[1].lower, c[1].upper), (0.5, 0.5));
    assert_eq!((c[2].lower, c[2].upper), (f64::NEG_INFINITY, f64::INFINITY));
    assert_eq!(p.x_lower, vec![0.0, f64::NEG_INFINITY]);
    assert_eq!(p.x_upper, vec![f64::INFINITY, 5.0]);
    // AMPL duals of a minimisation are -λ.
    assert_eq!(p.lambda0, Some(vec![-1.5, 2.0, 0.0]));
    assert_eq!(m.header.options, vec![1, 1, 0]);
}

#[test]
fn suffixes_are_skipped() {
    let text = text_model("v0", false).replace(
        "x2\n",
        "S0 2 sosno\n0 1\n1 2\nS4 1 scaling_factor\n0 0.5\nS3 1 objpriority\n0 7\nx2\n",
    );
    let m = read_nl(text.as_bytes()).unwrap();
    assert_eq!(m.problem.objective_at(&X), X[0]);
}

fn unsupported(text: &str) -> String {
    match read_nl(text.as_bytes()) {
        Err(NlError::Unsupported { construct }) => construct,
        other => panic!("expected Unsupported, got {other:?}"),
    }
}

#[test]
fn unsupported_constructs_are_named() {
    let integer = text_model("v0", false).replace(" 0 0 0 0 0\n 0 2\n", " 0 1 0 0 0\n 0 2\n");
    assert!(unsupported(&integer).contains("integer"));
    let logical = text_model("v0", false).replace(" 2 0 1 0 0\n", " 2 0 1 0 0 1\n");
    assert!(unsupported(&logical).contains("logical constraints"));
    let compl = text_model("v0", false).replace(" 0 1\n 0 0\n", " 0 1 1 0\n 0 0\n");
    assert!(unsupported(&compl).contains("complementarity"));
    let funcs = text_model("v0", false).replace(" 0 0 0 1\n", " 0 1 0 1\n");
    assert!(unsupported(&funcs).contains("imported functions"));
    for (op, name) in [
        (35, "if"),
        (21, "and"),
        (22, "<"),
        (11, "min"),
        (13, "floor"),
        (34, "not"),
    ] {
        let text = text_model(&format!("o{op}\nv0\nv1"), false);
        let c = unsupported(&text);
        assert!(c.contains(name) && c.contains(&format!("o{op}")), "{c}");
    }
}

#[test]
fn malformed_text_reports_the_line() {
    let good = text_model("o0\nv0\nv1", false);
    // Line 12 is `o0`: replace it by an unknown opcode.
    let bad = good.replace("o0\n", "o999\n");
    match read_nl(bad.as_bytes()) {
        Err(NlError::Text { line, message }) => {
            assert_eq!(line, 12, "{message}");
            assert!(message.contains("999"));
        }
        other => panic!("{other:?}"),
    }
    let bad = good.replace("v1\n", "v7\n");
    assert!(matches!(
        read_nl(bad.as_bytes()),
        Err(NlError::Text { line: 14, .. })
    ));
    let truncated = &good[..good.len() - 4];
    assert!(matches!(
        read_nl(truncated.as_bytes()),
        Err(NlError::Text { .. })
    ));
    assert!(matches!(
        read_nl(b"g3 1 1 0\n 2 0 1\n"),
        Err(NlError::Text { line: 3, .. })
    ));
}

#[test]
fn malformed_binary_reports_the_offset() {
    use Item::*;
    let good = binary_model(&[Op(0), Var(0), Var(1)]);
    let header_len = good
        .iter()
        .enumerate()
        .filter(|(_, &b)| b == b'\n')
        .nth(9)
        .unwrap()
        .0
        + 1;
    // The opcode sits after 'O', two ints and 'o'.
    let mut bad = good.clone();
    bad[header_len + 10..header_len + 14].copy_from_slice(&999i32.to_le_bytes());
    match read_nl(&bad) {
        Err(NlError::Binary { offset, message }) => {
            assert_eq!(offset, header_len + 14, "{message}");
        }
        other => panic!("{other:?}"),
    }
    let truncated = &good[..good.len() - 1];
    assert!(matches!(read_nl(truncated), Err(NlError::Binary { .. })));
}
