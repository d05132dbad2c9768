//! The scenario parser never panics: property tests over structured TOML-ish
//! inputs (real tables and keys with random values of random types, misplaced
//! keys, duplicates, broken syntax) and over random bytes. A scenario that loads
//! must also survive the round trip the campaign relies on (`scenario.toml` is
//! written with `toml::to_string` and read back on resume).
//!
//! The default suite runs 2,000 cases per property; the ignored
//! `*_100k` tests run 100,000 (`cargo test --release --test tools_fuzz_scenario
//! -- --ignored`).

mod common_fuzz;

use common_fuzz::{assert_error_starts, fuzz_sizes, random_bytes, run};
use cruiser::io::scenario::Scenario;
use proptest::prelude::*;
use std::path::Path;

/// Tables and their keys with the kind of value each takes: f float, i integer,
/// b bool, s string, e enum name, 2 pair of floats, v list of floats.
const TABLES: &[(&str, &[(&str, char)])] = &[
    (
        "",
        &[
            ("version", 'i'),
            ("name", 's'),
            ("description", 's'),
            ("seed", 'i'),
            ("backend", 'e'),
        ],
    ),
    (
        "model",
        &[
            ("eps", 'f'),
            ("wall_stiffness_ratio", 'f'),
            ("damping", 'f'),
            ("notch_damping_ratio", 'f'),
            ("gravity", 'f'),
            ("dt", 'f'),
            ("wall_energy", 'e'),
            ("notch_rule", 'e'),
            ("body_stiffness", 'e'),
        ],
    ),
    (
        "packing",
        &[
            ("n_small", 'i'),
            ("n_large", 'i'),
            ("d_small", 'f'),
            ("d_large", 'f'),
            ("packing_fraction", 'f'),
        ],
    ),
    (
        "cruiser",
        &[
            ("enabled", 'b'),
            ("radius_fraction", 'f'),
            ("start", '2'),
            ("heading", '2'),
            ("notch_width", 'f'),
            ("notch_depth", 'f'),
            ("mass_factor", 'f'),
        ],
    ),
    ("detection", &[("skin", 'f'), ("mode", 'e')]),
    (
        "fire",
        &[
            ("n_delay", 'i'),
            ("f_inc", 'f'),
            ("f_dec", 'f'),
            ("alpha0", 'f'),
            ("f_alpha", 'f'),
            ("dt_max_factor", 'f'),
            ("overlap_tolerance", 'f'),
            ("max_steps", 'i'),
        ],
    ),
    (
        "protocol",
        &[
            ("deltas", 'v'),
            ("ejections", 'i'),
            ("configurations", 'i'),
            ("check_interval", 'f'),
            ("relax_check_interval", 'f'),
            ("tolerance", 'f'),
            ("max_time", 'f'),
            ("settle_max_time", 'f'),
            ("hold_cruiser_while_settling", 'b'),
            ("shift_landing", 'e'),
        ],
    ),
    ("run", &[("check_every", 'i'), ("max_overlap", 'f')]),
    (
        "output",
        &[
            ("dir", 's'),
            ("series_stride", 'i'),
            ("trajectory_stride", 'i'),
            ("trajectory_forces", 'b'),
            ("energy_budget", 'b'),
            ("checkpoint_stride", 'i'),
        ],
    ),
];

fn float_lit() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| {
            if v.is_nan() {
                "nan".to_string()
            } else if v.is_infinite() {
                if v > 0.0 { "inf" } else { "-inf" }.to_string()
            } else {
                format!("{v:?}")
            }
        }),
        (-1e3f64..1e3).prop_map(|v| format!("{v:?}")),
        (0.0f64..2.0).prop_map(|v| format!("{v:?}")),
        prop_oneof![
            Just("0.0"),
            Just("-0.0"),
            Just("1e-300"),
            Just("1e308"),
            Just("nan"),
            Just("+inf"),
            Just("-inf"),
            Just("5e-324"),
            Just("1.0e10"),
        ]
        .prop_map(String::from),
    ]
}

fn int_lit() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        (-5i64..50).prop_map(|v| v.to_string()),
        prop_oneof![
            Just("0"),
            Just("1"),
            Just("-1"),
            Just("9223372036854775807"),
            Just("-9223372036854775808"),
            Just("18446744073709551615"),
            Just("0x7fffffff"),
            Just("1_000_000"),
        ]
        .prop_map(String::from),
    ]
}

fn string_lit() -> impl Strategy<Value = String> {
    prop_oneof![
        "[a-z_]{0,12}".prop_map(|s| format!("\"{s}\"")),
        Just("\"rapier\"".to_string()),
        Just("\"native\"".to_string()),
        Just("\"consistent\"".to_string()),
        Just("\"image_pair\"".to_string()),
        Just("\"every_step\"".to_string()),
        Just("\"amortised\"".to_string()),
        Just("\"continuous\"".to_string()),
        Just("\"grain\"".to_string()),
        Just("\"first_free\"".to_string()),
        Just("\"arc\"".to_string()),
        any::<String>().prop_map(|s| format!("{s:?}")),
        Just("'''multi\nline'''".to_string()),
    ]
}

fn scalar() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => float_lit(),
        3 => int_lit(),
        1 => any::<bool>().prop_map(|b| b.to_string()),
        2 => string_lit(),
        1 => Just("1979-05-27T07:32:00Z".to_string()),
    ]
}

fn value() -> impl Strategy<Value = String> {
    let leaf = scalar();
    leaf.prop_recursive(2, 12, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec(("[a-z_]{1,8}", inner), 0..3).prop_map(|v| {
                let kv: Vec<String> = v.into_iter().map(|(k, x)| format!("{k} = {x}")).collect();
                format!("{{ {} }}", kv.join(", "))
            }),
        ]
    })
}

/// A value of the key's own kind (often in or near its valid range).
fn typed(kind: char) -> BoxedStrategy<String> {
    match kind {
        'f' => float_lit().boxed(),
        'i' => int_lit().boxed(),
        'b' => any::<bool>().prop_map(|b| b.to_string()).boxed(),
        's' => string_lit().boxed(),
        'e' => string_lit().boxed(),
        '2' => (float_lit(), float_lit())
            .prop_map(|(a, b)| format!("[{a}, {b}]"))
            .boxed(),
        _ => prop::collection::vec(float_lit(), 0..5)
            .prop_map(|v| format!("[{}]", v.join(", ")))
            .boxed(),
    }
}

/// One key line: a real key of a real table (sometimes a typo), with a value of
/// its kind six times in seven and of any kind otherwise.
fn entry() -> impl Strategy<Value = (usize, String)> {
    (0..TABLES.len(), any::<prop::sample::Index>(), 0u8..50)
        .prop_flat_map(|(t, k, twist)| {
            let keys = TABLES[t].1;
            let (key, kind) = keys[k.index(keys.len())];
            let v = prop_oneof![6 => typed(kind), 1 => value().boxed()];
            (Just(t), Just(key), Just(twist), v)
        })
        .prop_map(|(t, key, twist, v)| {
            let key = key.to_string();
            let key = match twist {
                0 => format!("{key}x"),    // typo: unknown key
                1 => key.to_uppercase(),   // wrong case
                2 => format!("\"{key}\""), // quoted key (valid TOML)
                3 => format!("{key}.sub"), // dotted key
                _ => key,
            };
            (t, format!("{key} = {v}"))
        })
}

/// A TOML-ish scenario: usually `version = 1`, entries grouped under their
/// tables, sometimes a stray line of junk or a broken header.
fn scenario_text() -> impl Strategy<Value = String> {
    (
        prop_oneof![
            6 => Just("version = 1\n".to_string()),
            1 => int_lit().prop_map(|v| format!("version = {v}\n")),
            1 => Just(String::new()),
        ],
        prop::collection::vec(entry(), 0..10),
        prop::option::weighted(
            0.2,
            prop_oneof![
                Just("[model".to_string()),
                Just("[[protocol]]".to_string()),
                Just("[unknown]".to_string()),
                Just("= 3".to_string()),
                Just("\"unterminated".to_string()),
                Just("[packing]\n[packing]".to_string()),
                Just("deltas = [1, \"a\"]".to_string()),
                "[ -~]{0,20}",
            ],
        ),
        any::<bool>(),
    )
        .prop_map(|(head, entries, junk, shuffle)| {
            let mut s = head;
            let mut by_table: Vec<Vec<String>> = vec![Vec::new(); TABLES.len()];
            for (t, line) in entries {
                by_table[t].push(line);
            }
            for l in &by_table[0] {
                s.push_str(l);
                s.push('\n');
            }
            for (t, lines) in by_table.iter().enumerate().skip(1) {
                if lines.is_empty() {
                    continue;
                }
                s.push_str(&format!("[{}]\n", TABLES[t].0));
                for l in lines {
                    s.push_str(l);
                    s.push('\n');
                }
            }
            if let Some(j) = junk {
                if shuffle {
                    s.insert_str(0, &format!("{j}\n"));
                } else {
                    s.push_str(&j);
                    s.push('\n');
                }
            }
            s
        })
}

fn check(text: &str) {
    let p = Path::new("fuzz.toml");
    match Scenario::parse(text, p) {
        Ok(s) => {
            // What the campaign writes as scenario.toml must load again, equal.
            let out = toml::to_string(&s).expect("a valid scenario serialises");
            let back = Scenario::parse(&out, p)
                .unwrap_or_else(|e| panic!("re-reading the written scenario failed: {e}\n{out}"));
            // Compared as text: a disabled cruiser's fields are not range-checked,
            // so `radius_fraction = nan` loads, and NaN != NaN in a struct compare.
            let again = toml::to_string(&back).expect("serialises again");
            assert_eq!(again, out, "round trip changed the scenario");
        }
        Err(e) => {
            assert_error_starts(&e.to_string(), "fuzz.toml", "error does not name the file");
        }
    }
}

fn structured(cases: u32) {
    run(cases, scenario_text(), |t| check(&t));
}

fn bytes(cases: u32) {
    let prefixes = prop_oneof![
        Just(""),
        Just("version = 1\n"),
        Just("version = 1\n[model]\n")
    ];
    random_bytes(cases, 400, prefixes, check);
}

fuzz_sizes!(structured: structured_inputs_never_panic_2k, structured_inputs_never_panic_100k);
fuzz_sizes!(bytes: random_bytes_never_panic_2k, random_bytes_never_panic_100k);

#[test]
fn generator_hits_valid_scenarios_too() {
    // The structured generator is only useful if some inputs get past the parser
    // into validation and some validate: count both over a fixed seed.
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let strat = scenario_text();
    let (mut ok, mut range, mut parse) = (0, 0, 0);
    for _ in 0..2_000 {
        let t = strat.new_tree(&mut runner).unwrap().current();
        match Scenario::parse(&t, Path::new("g.toml")) {
            Ok(_) => ok += 1,
            Err(cruiser::io::scenario::ScenarioError::Range { .. }) => range += 1,
            Err(_) => parse += 1,
        }
    }
    eprintln!("of 2000 structured inputs: {ok} valid, {range} range errors, {parse} parse errors");
    assert!(ok >= 20 && range >= 20, "ok {ok}, range errors {range}");
}
