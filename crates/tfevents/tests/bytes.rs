//! The events file built from `data/scalars.input.json` must equal the committed
//! `data/scalars.tfevents` byte for byte, and TensorBoard must have read those points back
//! (`data/scalars.expected.json`, written by `tools/tensorboard_check.py golden`).
//!
//! `UPDATE_GOLDEN=1 cargo test -p tb-tfevents --test bytes` rewrites `scalars.tfevents`; then
//! run `tools/.venv-tb/bin/python tools/tensorboard_check.py golden` to refresh
//! `scalars.expected.json` (`tools/make_tb_venv.sh` creates that venv).

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde_json::Value;
use tb_tfevents::{EventsFile, Scalar};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn read_json(name: &str) -> Value {
    let path = data(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A JSON number, or one of the strings "nan", "inf", "-inf".
fn number(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_f64().unwrap(),
        Value::String(s) => match s.as_str() {
            "nan" => f64::NAN,
            "inf" => f64::INFINITY,
            "-inf" => f64::NEG_INFINITY,
            _ => panic!("not a number: {s:?}"),
        },
        _ => panic!("not a number: {v}"),
    }
}

struct Point {
    tag: String,
    step: i64,
    value: f32,
    wall_time: f64,
}

struct Input {
    file_wall_time: f64,
    points: Vec<Point>,
}

fn input() -> Input {
    let json = read_json("scalars.input.json");
    let points = json["points"]
        .as_array()
        .expect("points")
        .iter()
        .map(|p| Point {
            tag: p["tag"].as_str().expect("tag").to_owned(),
            step: p["step"].as_i64().expect("step"),
            value: number(&p["value"]) as f32,
            wall_time: number(&p["wall_time"]),
        })
        .collect();
    Input { file_wall_time: number(&json["file_wall_time"]), points }
}

fn build(input: &Input) -> Vec<u8> {
    let mut events = EventsFile::new(input.file_wall_time);
    for p in &input.points {
        events.push(&Scalar { tag: &p.tag, step: p.step, value: p.value, wall_time: p.wall_time });
    }
    events.into_bytes()
}

#[test]
fn bytes_match_golden() {
    let bytes = build(&input());
    let path = data("scalars.tfevents");
    if std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1") {
        std::fs::write(&path, &bytes).unwrap();
        eprintln!("wrote {}; now run tools/tensorboard_check.py golden", path.display());
        return;
    }
    let golden = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if bytes != golden {
        let at = bytes
            .iter()
            .zip(&golden)
            .position(|(a, b)| a != b)
            .unwrap_or(bytes.len().min(golden.len()));
        panic!(
            "events bytes differ from {} at offset {at} (built {} bytes, golden {}); \
             if the change is intended, rerun with UPDATE_GOLDEN=1 and the golden tool",
            path.display(),
            bytes.len(),
            golden.len()
        );
    }
}

/// NaN matches any NaN; everything else compares by bits, so -0.0 != 0.0.
fn same_f32(a: f32, b: f32) -> bool {
    (a.is_nan() && b.is_nan()) || a.to_bits() == b.to_bits()
}

#[test]
fn tensorboard_read_back_the_input() {
    let input = input();
    let expected = read_json("scalars.expected.json");
    assert_eq!(expected["file_version"], "brain.Event:2");
    assert_eq!(
        number(&expected["first_event_timestamp"]).to_bits(),
        input.file_wall_time.to_bits()
    );

    let mut want: BTreeMap<&str, Vec<&Point>> = BTreeMap::new();
    for p in &input.points {
        want.entry(&p.tag).or_default().push(p);
    }
    let got = expected["scalars"].as_object().expect("scalars");
    let got_tags: Vec<&str> = got.keys().map(String::as_str).collect();
    let want_tags: Vec<&str> = want.keys().copied().collect();
    assert_eq!(got_tags, want_tags, "tags TensorBoard read");

    for (tag, points) in &want {
        let read = got[*tag].as_array().expect("points of a tag");
        assert_eq!(read.len(), points.len(), "{tag}: number of points");
        for (r, p) in read.iter().zip(points) {
            let r = r.as_array().expect("[step, value, wall_time]");
            let (step, value, wall_time) =
                (r[0].as_i64().expect("step"), number(&r[1]), number(&r[2]));
            assert_eq!(step, p.step, "{tag}: step");
            // TensorBoard widens the stored f32 to f64 exactly, so this rounding is lossless.
            assert!(
                value.is_nan() || value as f32 as f64 == value,
                "{tag} step {step}: value {value} is not an f32"
            );
            assert!(
                same_f32(value as f32, p.value),
                "{tag} step {step}: read {value}, wrote {}",
                p.value
            );
            assert_eq!(wall_time.to_bits(), p.wall_time.to_bits(), "{tag} step {step}: wall_time");
        }
    }
}
