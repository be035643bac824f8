//! Malformed spec files: each fixture in `tests/fixtures/bad-specs/` is the valid
//! `tests/fixtures/adxl335-base.toml` with one change (named on the fixture's first line).
//! For each, `parse_spec` must return an error — never panic — that points at the
//! offending place (line, and column where a column means something), names the dotted
//! field, and says what is wrong in words a user can act on.

use std::collections::BTreeSet;
use std::path::PathBuf;

use accelsim::spec::{parse_spec, SpecError};
use proptest::prelude::*;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn read(name: &str) -> String {
    let path = fixtures().join("bad-specs").join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Where the error must point.
enum At {
    /// At the first character of this text, which must occur exactly once in the file:
    /// line and column (columns count characters, as `SpecError` documents).
    Text(&'static str),
    /// On the line of this text; the column is the tokenizer's business (e.g. where a
    /// syntax error is noticed), so only the line is checked.
    LineOf(&'static str),
}

struct Case {
    file: &'static str,
    at: At,
    field: &'static str,
    /// Words the message must contain.
    words: &'static [&'static str],
}

/// 1-based line and character column of the only occurrence of `needle` in `text`.
fn locate(text: &str, needle: &str, file: &str) -> (usize, usize) {
    let hits: Vec<_> = text.match_indices(needle).collect();
    assert_eq!(hits.len(), 1, "{file}: `{needle}` must occur exactly once");
    let before = &text[..hits[0].0];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

const CASES: &[Case] = &[
    Case {
        file: "wrong-dimension-unit.toml",
        at: At::Text("\"300 mV\""),
        field: "sensor.sensitivity.typ",
        words: &[
            "`300 mV`",
            "is a voltage",
            "an analog sensitivity",
            "valid units",
            "mV/g",
        ],
    },
    Case {
        file: "unknown-unit.toml",
        at: At::Text("\"150 furlongs/√Hz\""),
        field: "sensor.noise_density.x",
        words: &["unknown unit", "furlongs/√Hz", "valid units", "ug/rtHz"],
    },
    Case {
        file: "number-without-unit.toml",
        at: At::Text("3.0"),
        field: "analog.reference_supply",
        words: &["has no unit", "string with its unit"],
    },
    Case {
        file: "missing-sensitivity.toml",
        at: At::Text("[sensor]"),
        field: "sensor.sensitivity",
        words: &["missing required field", "sensitivity = "],
    },
    Case {
        file: "missing-noise-density.toml",
        at: At::Text("[sensor]"),
        field: "sensor.noise_density",
        words: &["missing required field", "noise_density = "],
    },
    Case {
        file: "missing-range.toml",
        at: At::Text("[sensor]"),
        field: "sensor.range",
        words: &["missing required field", "range = "],
    },
    Case {
        file: "missing-part-name.toml",
        at: At::Text("[part]"),
        field: "part.name",
        words: &["missing", "name"],
    },
    Case {
        // The [part] table is where output = "analog" asks for the [analog] table.
        file: "missing-analog-table.toml",
        at: At::Text("[part]"),
        field: "analog",
        words: &["missing [analog] table", "reference_supply"],
    },
    Case {
        file: "missing-zero-g.toml",
        at: At::Text("[sensor]"),
        field: "sensor.zero_g",
        words: &["missing", "zero-g voltage", "zero_g_offset"],
    },
    Case {
        file: "min-greater-than-max.toml",
        at: At::Text("{ min = \"330 mV/g\""),
        field: "sensor.sensitivity",
        words: &["out of order", "min ≤ typ ≤ max"],
    },
    Case {
        file: "typ-outside-bounds.toml",
        at: At::Text("{ min = \"1.2 V\", typ = \"1.9 V\""),
        field: "sensor.zero_g.z",
        words: &["out of order", "min ≤ typ ≤ max"],
    },
    Case {
        file: "negative-noise-density.toml",
        at: At::Text("\"-150 µg/√Hz\""),
        field: "sensor.noise_density",
        words: &["-150 ug/rtHz", "beyond the valid range", "0 … 1e6 ug/rtHz"],
    },
    Case {
        file: "huge-noise-density.toml",
        at: At::Text("\"1e300 µg/√Hz\""),
        field: "sensor.noise_density",
        words: &["1e300 ug/rtHz", "beyond the valid range", "(1 g/rtHz)"],
    },
    Case {
        file: "cross-axis-beyond-100-percent.toml",
        at: At::Text("\"±1000 %\""),
        field: "sensor.cross_axis",
        words: &["-1000 %", "beyond the valid range", "−100 … 100 %"],
    },
    Case {
        file: "alignment-beyond-45-degrees.toml",
        at: At::Text("\"±400 deg\""),
        field: "sensor.interaxis_alignment",
        words: &["beyond the valid range", "−45 … 45 deg"],
    },
    Case {
        file: "nonlinearity-beyond-full-scale.toml",
        at: At::Text("\"±300 %FS\""),
        field: "sensor.nonlinearity",
        words: &["-300 %FS", "beyond the valid range", "−100 … 100 %FS"],
    },
    Case {
        file: "temperature-below-absolute-zero.toml",
        at: At::Text("{ min = \"-400 degC\""),
        field: "environment.operating_temperature",
        words: &["-400 degC", "beyond the valid range", "absolute zero"],
    },
    Case {
        file: "zero-range.toml",
        at: At::Text("\"0 g\""),
        field: "sensor.range",
        words: &["no positive full-scale range", "±3 g"],
    },
    Case {
        file: "negative-range.toml",
        at: At::Text("\"-3.6 g\""),
        field: "sensor.range",
        words: &["negative full-scale range", "magnitude", "±3 g"],
    },
    Case {
        file: "si-overflow.toml",
        at: At::Text("\"1e308 g\""),
        field: "sensor.range",
        words: &["not a finite number", "valid units"],
    },
    Case {
        file: "unknown-field-typo.toml",
        at: At::Text("sensitivty = {"),
        field: "sensor.sensitivty",
        // The list of valid names lets the user spot the typo.
        words: &[
            "unknown field `sensitivty`",
            "expected one of",
            "`sensitivity`",
        ],
    },
    Case {
        file: "bad-axes-letter.toml",
        at: At::Text("\"xyq\""),
        field: "part.axes",
        words: &["`xyq` is not a set of axes", "x, y, z once each"],
    },
    Case {
        file: "bad-axes-repeated.toml",
        at: At::Text("\"xx\""),
        field: "part.axes",
        words: &["`xx` is not a set of axes", "x, y, z once each"],
    },
    Case {
        // axes = "xy", but noise_density still has a z entry.
        file: "per-axis-absent-axis.toml",
        at: At::Text("\"300 µg/√Hz\""),
        field: "sensor.noise_density.z",
        words: &["no z axis", "\"xy\""],
    },
    Case {
        file: "per-axis-missing-axis.toml",
        at: At::Text("{ x = \"150 µg/√Hz\", y = \"150 µg/√Hz\" }"),
        field: "sensor.noise_density",
        words: &["no figure for the z axis", "every axis"],
    },
    Case {
        file: "mixed-table.toml",
        at: At::Text("{ min = \"270 mV/g\""),
        field: "sensor.sensitivity",
        words: &["mixes min/typ/max with x/y/z"],
    },
    Case {
        file: "unknown-key-in-figure.toml",
        at: At::Text("{ min = \"270 mV/g\""),
        field: "sensor.sensitivity.typical",
        words: &["unknown key `typical`", "min, typ, max", "x, y, z"],
    },
    Case {
        file: "output-kind-typo.toml",
        at: At::Text("\"analogue\""),
        field: "part.output",
        words: &[
            "`analogue` is not an output type",
            "\"analog\"",
            "\"digital\"",
        ],
    },
    Case {
        file: "syntax-unclosed-string.toml",
        at: At::LineOf("manufacturer = \"Analog Devices"),
        field: "part.manufacturer",
        words: &["invalid basic string"],
    },
    Case {
        // "nan" is not read as a number at all (the number parser takes digits only).
        file: "nan-number.toml",
        at: At::Text("\"nan V\""),
        field: "analog.reference_supply",
        words: &[
            "`nan V`",
            "does not start with a number",
            "valid units for a voltage",
        ],
    },
    Case {
        file: "infinite-number.toml",
        at: At::Text("\"1e999 uF\""),
        field: "analog.filter_capacitor",
        words: &[
            "`1e999 uF` is not a finite number",
            "valid units for a capacitance",
        ],
    },
    Case {
        file: "empty-datasheet.toml",
        at: At::Text("\"\""),
        field: "part.datasheet",
        words: &["name the datasheet"],
    },
    Case {
        file: "empty-part-name.toml",
        at: At::Text("\"   \""),
        field: "part.name",
        words: &["empty name"],
    },
    Case {
        file: "negative-filter-resistor.toml",
        at: At::Text("\"-32 kOhm\""),
        field: "analog.filter_resistor",
        words: &["must be positive", "(got `-32 kOhm`)", "> 0"],
    },
    Case {
        file: "analog-table-on-digital.toml",
        at: At::Text("[analog]"),
        field: "analog",
        words: &["[analog] table on a digital part"],
    },
    Case {
        file: "unconfirmed-list.toml",
        at: At::Text("[\"sensor.nonlinearity\"]"),
        field: "part.unconfirmed",
        words: &["replaced by [sources]", "confirmed = false"],
    },
    Case {
        file: "unknown-source-key.toml",
        at: At::Text("\"Rev. B, Table 1\""),
        field: "sources.\"sensor.sensitivty\"",
        words: &["`sensor.sensitivty` is not a figure", "sensor.sensitivity"],
    },
    Case {
        file: "unconfirmed-source-without-reason.toml",
        at: At::Text("{ source"),
        field: "sources.\"sensor.range\"",
        words: &["confirmed = false needs the reason"],
    },
    Case {
        file: "unknown-grade.toml",
        at: At::Text("\"military\""),
        field: "part.grade",
        words: &["not a grade", "consumer, industrial, tactical, navigation"],
    },
    Case {
        file: "not-given-unknown-field.toml",
        at: At::Text("\"sensor.linearity\""),
        field: "part.not_given",
        words: &["`sensor.linearity` is not a figure", "sensor.nonlinearity"],
    },
    Case {
        file: "odr-on-analog-part.toml",
        at: At::Text("[[odr]]"),
        field: "odr",
        words: &["[[odr]] on an analog part", "ADC"],
    },
];

fn parse_err(file: &str) -> (String, SpecError) {
    let text = read(file);
    match parse_spec(&text, file) {
        Ok(spec) => panic!("{file}: parsed without error as {}", spec.name),
        Err(e) => (text, e),
    }
}

#[test]
fn base_fixture_is_valid() {
    // Otherwise a bad fixture might fail for a reason other than its one change.
    let path = fixtures().join("adxl335-base.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let spec = parse_spec(&text, "adxl335-base.toml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(spec.name, "ADXL335");
}

#[test]
fn every_fixture_has_an_expectation_and_every_expectation_a_fixture() {
    let on_disk: BTreeSet<String> = std::fs::read_dir(fixtures().join("bad-specs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    let listed: BTreeSet<String> = CASES.iter().map(|c| c.file.to_string()).collect();
    assert_eq!(on_disk, listed);
    assert!(CASES.len() >= 18);
}

#[test]
fn each_malformed_spec_gets_its_specific_error() {
    let mut failures = Vec::new();
    for case in CASES {
        let (text, e) = parse_err(case.file);
        let mut wrong = Vec::new();
        match case.at {
            At::Text(needle) => {
                let want = locate(&text, needle, case.file);
                if (e.line, e.column) != want {
                    wrong.push(format!(
                        "at {}:{}, want {}:{}",
                        e.line, e.column, want.0, want.1
                    ));
                }
            }
            At::LineOf(needle) => {
                let want = locate(&text, needle, case.file).0;
                if e.line != want {
                    wrong.push(format!("on line {}, want {want}", e.line));
                }
            }
        }
        if e.field != case.field {
            wrong.push(format!("field `{}`, want `{}`", e.field, case.field));
        }
        for w in case.words {
            if !e.message.contains(w) {
                wrong.push(format!("message lacks `{w}`"));
            }
        }
        if e.file != case.file {
            wrong.push(format!("file `{}`", e.file));
        }
        if !wrong.is_empty() {
            failures.push(format!("{}: {} — got: {e}", case.file, wrong.join("; ")));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn display_of_every_fixture_error_starts_with_file_line_col() {
    let mut names: Vec<String> = std::fs::read_dir(fixtures().join("bad-specs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert!(!names.is_empty());
    for name in names {
        let (text, e) = parse_err(&name);
        let shown = e.to_string();
        let prefix = format!("{name}:{}:{}:", e.line, e.column);
        assert!(shown.starts_with(&prefix), "{shown}");
        // And the position is a real one in the file (1-based, inside it).
        let lines: Vec<&str> = text.split('\n').collect();
        assert!(e.line >= 1 && e.line <= lines.len(), "{shown}");
        assert!(
            e.column >= 1 && e.column <= lines[e.line - 1].chars().count() + 1,
            "{shown}"
        );
    }
}

const ADXL335: &str = include_str!("../catalog/adxl335.toml");

/// If parsing fails, the error must still be well formed: a position inside the text.
fn check_no_panic(text: &str) -> Result<(), TestCaseError> {
    if let Err(e) = parse_spec(text, "fuzz.toml") {
        let lines = text.split('\n').count();
        prop_assert!(e.line >= 1 && e.line <= lines, "{e}");
        prop_assert!(e.column >= 1, "{e}");
        let prefix = format!("fuzz.toml:{}:{}:", e.line, e.column);
        prop_assert!(e.to_string().starts_with(&prefix), "{}", e);
    }
    Ok(())
}

fn remove_char(text: &str, k: usize) -> String {
    let n = text.chars().count();
    text.chars()
        .enumerate()
        .filter(|(i, _)| *i != k % n)
        .map(|(_, c)| c)
        .collect()
}

/// 2000 cases in the test suite; `PROPTEST_CASES=N` for a longer fuzzing run (`just fuzz`).
fn fuzz_cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(fuzz_cases()))]

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        check_no_panic(&String::from_utf8_lossy(&bytes))?;
    }

    #[test]
    fn random_text_never_panics(text in "\\PC{0,200}") {
        check_no_panic(&text)?;
    }

    #[test]
    fn toml_shaped_garbage_never_panics(
        text in "(\\[(part|sensor|analog|environment)\\]\n|[a-z_]{1,12} = (\"[-±0-9.e µ√a-zA-Z/%]{0,12}\"|[0-9.]{1,4}|\\{ ?(min|typ|max|x|y|z) = \"[0-9 a-zA-Z/]{0,8}\" ?\\}|true)\n){0,20}"
    ) {
        check_no_panic(&text)?;
    }

    #[test]
    fn deleting_one_character_of_adxl335_never_panics(k in any::<usize>()) {
        check_no_panic(&remove_char(ADXL335, k))?;
    }

    #[test]
    fn deleting_two_characters_of_adxl335_never_panics(k in any::<usize>(), j in any::<usize>()) {
        check_no_panic(&remove_char(&remove_char(ADXL335, k), j))?;
    }

    #[test]
    fn inserting_a_character_into_adxl335_never_panics(k in any::<usize>(), c in any::<char>()) {
        let n = ADXL335.chars().count();
        let mut chars: Vec<char> = ADXL335.chars().collect();
        chars.insert(k % (n + 1), c);
        check_no_panic(&chars.into_iter().collect::<String>())?;
    }
}

#[test]
fn the_catalog_file_itself_parses() {
    // The mutation tests start from a valid file, so that mutations probe the validator
    // and not only the TOML reader.
    assert!(parse_spec(ADXL335, "adxl335.toml").is_ok());
}

#[test]
fn deleting_each_character_of_adxl335_in_turn_never_panics() {
    // Exhaustive companion of the random deletion above: the file is small enough.
    let n = ADXL335.chars().count();
    for k in 0..n {
        let text = remove_char(ADXL335, k);
        if let Err(e) = parse_spec(&text, "fuzz.toml") {
            assert!(
                e.line >= 1 && e.line <= text.split('\n').count(),
                "{k}: {e}"
            );
        }
    }
}
