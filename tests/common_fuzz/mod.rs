//! Mutations of valid files for the file-reader fuzz tests: a valid text is
//! edited line by line (lines and fields deleted, duplicated, swapped, replaced
//! by junk, the file cut at a random byte), so most inputs get deep into a
//! parser instead of failing on the first byte. Also the runs of random bytes,
//! the checks every reader's outcome gets, and the two sizes of every property.
#![allow(dead_code)]

use cruiser::model::particles::Particles;
use proptest::prelude::*;

/// A junk token: numbers at and past the edges, non-numbers, format keywords.
pub fn junk() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop_oneof![
            Just(""), Just(" "), Just("nan"), Just("NaN"), Just("inf"), Just("-inf"),
            Just("1e309"), Just("-1e309"), Just("1e-320"), Just("-0"), Just("0"), Just("-1"),
            Just("1"), Just("2"), Just("1.4"), Just("abc"), Just("18446744073709551616"),
            Just("-9223372036854775809"), Just("0x10"), Just("1,2"), Just(",,,"), Just("true"),
            Just("#"), Just("# time = nan"), Just("# box_side = -1"), Just("# box_side = 0"),
            Just("ITEM: ATOMS id"), Just("ITEM: TIMESTEP"), Just("ITEM: NUMBER OF ATOMS"),
            Just("ITEM: BOX BOUNDS pp pp pp"), Just("Atoms # sphere"), Just("Velocities"),
            Just("atoms"), Just("xlo xhi"), Just("-1e300 1e300 xlo xhi"), Just("3 atoms"),
            Just("99999999999 atoms"), Just("cruiser"), Just("particle"),
        ]
        .prop_map(String::from),
        2 => any::<f64>().prop_map(|v| format!("{v}")),
        1 => any::<i64>().prop_map(|v| v.to_string()),
        2 => "[ -~]{0,16}",
        1 => any::<String>().prop_map(|s| s.chars().take(12).collect()),
    ]
}

/// One edit of a text.
#[derive(Debug, Clone)]
pub enum Edit {
    /// Remove line `i`.
    DeleteLine(prop::sample::Index),
    /// Repeat line `i`.
    DuplicateLine(prop::sample::Index),
    /// Swap two lines.
    SwapLines(prop::sample::Index, prop::sample::Index),
    /// Replace line `i`.
    ReplaceLine(prop::sample::Index, String),
    /// Insert a line before `i`.
    InsertLine(prop::sample::Index, String),
    /// Replace field `j` (split at `,` or whitespace) of line `i`.
    ReplaceField(prop::sample::Index, prop::sample::Index, String),
    /// Remove field `j` of line `i`.
    DeleteField(prop::sample::Index, prop::sample::Index),
    /// Cut the text at a byte (on a char boundary).
    Truncate(prop::sample::Index),
}

pub fn edit() -> impl Strategy<Value = Edit> {
    use prop::sample::Index;
    prop_oneof![
        2 => any::<Index>().prop_map(Edit::DeleteLine),
        1 => any::<Index>().prop_map(Edit::DuplicateLine),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        1 => (any::<Index>(), junk()).prop_map(|(a, s)| Edit::ReplaceLine(a, s)),
        1 => (any::<Index>(), junk()).prop_map(|(a, s)| Edit::InsertLine(a, s)),
        6 => (any::<Index>(), any::<Index>(), junk()).prop_map(|(a, b, s)| Edit::ReplaceField(a, b, s)),
        2 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::DeleteField(a, b)),
        1 => any::<Index>().prop_map(Edit::Truncate),
    ]
}

fn fields(line: &str) -> (Vec<String>, &'static str) {
    if line.contains(',') {
        (line.split(',').map(String::from).collect(), ",")
    } else {
        (line.split(' ').map(String::from).collect(), " ")
    }
}

/// Apply `edits` to `text`.
pub fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut tail = text.ends_with('\n');
    for e in edits {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let n = lines.len();
        match e {
            Edit::DeleteLine(i) => {
                lines.remove(i.index(n));
            }
            Edit::DuplicateLine(i) => {
                let l = lines[i.index(n)].clone();
                lines.insert(i.index(n), l);
            }
            Edit::SwapLines(a, b) => lines.swap(a.index(n), b.index(n)),
            Edit::ReplaceLine(i, s) => lines[i.index(n)] = s.clone(),
            Edit::InsertLine(i, s) => lines.insert(i.index(n), s.clone()),
            Edit::ReplaceField(i, j, s) => {
                let k = i.index(n);
                let (mut f, sep) = fields(&lines[k]);
                let m = f.len();
                f[j.index(m)] = s.clone();
                lines[k] = f.join(sep);
            }
            Edit::DeleteField(i, j) => {
                let k = i.index(n);
                let (mut f, sep) = fields(&lines[k]);
                let m = f.len();
                f.remove(j.index(m));
                lines[k] = f.join(sep);
            }
            Edit::Truncate(i) => {
                let mut s = lines.join("\n");
                let mut cut = i.index(s.len() + 1);
                while !s.is_char_boundary(cut) {
                    cut -= 1;
                }
                s.truncate(cut);
                lines = s.lines().map(String::from).collect();
                tail = false;
            }
        }
    }
    let mut s = lines.join("\n");
    if tail {
        s.push('\n');
    }
    s
}

/// Run `check` over `cases` inputs of `strategy`, no persistence file.
pub fn run<S: Strategy>(cases: u32, strategy: S, check: impl Fn(S::Value)) {
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    });
    runner
        .run(&strategy, |v| {
            check(v);
            Ok(())
        })
        .unwrap();
}

/// Run `check` over `cases` texts of random bytes (up to `max_len` of them, read
/// as lossy UTF-8) each after a prefix from `prefixes`, so some get past a
/// format's first line.
pub fn random_bytes<P: Strategy<Value = &'static str>>(
    cases: u32,
    max_len: usize,
    prefixes: P,
    check: impl Fn(&str),
) {
    let strat = (prop::collection::vec(any::<u8>(), 0..max_len), prefixes);
    run(cases, strat, |(b, prefix)| {
        check(&format!("{prefix}{}", String::from_utf8_lossy(&b)));
    });
}

/// Every particle read from `text` has finite coordinates, velocities, size and
/// mass, a positive size and mass, and an id of its own; `verb` ("loaded",
/// "imported") says how it was read.
pub fn assert_sane_particles(p: &Particles, verb: &str, text: &str) {
    for i in 0..p.len() {
        for v in [p.x[i], p.y[i], p.vx[i], p.vy[i], p.d[i], p.m[i]] {
            assert!(v.is_finite(), "a non-finite value {verb}:\n{text}");
        }
        assert!(p.d[i] > 0.0 && p.m[i] > 0.0, "{text}");
    }
    let mut ids = p.id.clone();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), p.len(), "duplicate ids {verb}:\n{text}");
}

/// The error message `m` starts with `prefix` (the file, and the line where
/// the reader knows it); otherwise the test fails saying `lacks`.
pub fn assert_error_starts(m: &str, prefix: &str, lacks: &str) {
    assert!(m.starts_with(prefix), "{lacks}: {m}");
}

/// The two tests of a fuzz property `$property(cases)`: `$small` runs 2,000
/// cases in the default suite, `$large` 100,000 and is ignored (run with
/// `--ignored`).
macro_rules! fuzz_sizes {
    ($property:ident: $small:ident, $large:ident) => {
        #[test]
        fn $small() {
            $property(2_000);
        }

        #[test]
        #[ignore = "100,000 cases: run with --ignored"]
        fn $large() {
            $property(100_000);
        }
    };
}
pub(crate) use fuzz_sizes;
