//! Generated hostile input at the command's edges: `--set` keys and values,
//! scenario files with a hostile value at any key, damaged recordings to
//! replay, text that is not UTF-8 and output paths of every kind. The
//! promise checked on every input: exit 0 with a complete summary whose
//! command statistics are finite, or 1 (a run or file failure) or 2 (bad
//! input, nothing written) with a `pneu-sim: ` message naming what is
//! wrong; never a signal, a panic or a value dropped unseen.

mod cli_support;

use cli_support::{command, files, pneu_sim, run_ok, summary, text};
use proptest::prelude::*;
use std::ffi::OsStr;
use std::path::Path;
use std::process::Output;

/// A short run's arguments: reference-cylinder for 20 ms, no log.
const SHORT: &[&str] = &[
    "run",
    "reference-cylinder",
    "--duration",
    "0.02",
    "--no-log",
    "--summary",
    "s.json",
];

/// Checks the promise for the output `out` of a run in `dir` that writes
/// the summary `s.json` (and, unless `--no-log`, logs): returns the status
/// and stderr. `names` are texts of which one must appear in a bad-input
/// message (the key, the option).
fn promise(dir: &Path, out: &Output, names: &[&str], context: &str) -> (i32, String) {
    let err = text(&out.stderr);
    let code = out
        .status
        .code()
        .unwrap_or_else(|| panic!("{context}: killed by a signal: {err}"));
    assert!(!err.contains("panicked"), "{context}: {err}");
    // A message may go on over several lines (a TOML parser's quote).
    assert!(
        err.is_empty() || err.starts_with("pneu-sim: "),
        "{context}: {err}"
    );
    match code {
        0 => {
            let s = summary(&dir.join("s.json"));
            for (k, v) in s["metrics"].as_object().unwrap() {
                if k.contains("u_") {
                    let u = v.as_f64();
                    assert!(u.is_some_and(f64::is_finite), "{context}: {k} = {v}");
                }
            }
        }
        1 => assert!(!err.is_empty(), "{context}: status 1 without a message"),
        2 => {
            assert!(
                names.iter().any(|n| err.contains(n)),
                "{context}: the message names none of {names:?}: {err}"
            );
            let written: Vec<String> = files(dir)
                .into_iter()
                .filter(|f| f != "s.json" && !f.ends_with(".toml") && !f.starts_with("rec"))
                .collect();
            assert!(written.is_empty(), "{context}: bad input wrote {written:?}");
            assert!(
                !dir.join("s.json").exists(),
                "{context}: bad input wrote the summary"
            );
        }
        other => panic!("{context}: status {other}: {err}"),
    }
    (code, err)
}

/// Hostile TOML value texts: non-finite, extreme and signed-zero numbers,
/// integers beyond 64 bits, wrong types, empty and nested containers,
/// tables with and without `kind`, text that tries to set a second key,
/// unterminated syntax and long text.
fn hostile_value() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "nan",
            "-nan",
            "inf",
            "-inf",
            "+inf",
            "-0.0",
            "0",
            "1e308",
            "-1e308",
            "5e-324",
            "2.2250738585072014e-308",
            "9223372036854775807",
            "-9223372036854775808",
            "9223372036854775808",
            "18446744073709551616",
            "1e400",
            "true",
            "\"\"",
            "\"x\"",
            "[]",
            "[nan]",
            "[1, \"a\"]",
            "[[[]]]",
            "{}",
            "{ kind = \"none\" }",
            "{ kind = 1 }",
            "{ a = 1 }",
            "{ mass = nan }",
            "{ tau = -1.0, extra = { y = 2 } }",
            "1\nseed = 3",
            "1 # comment",
            "\"a\"\n[plant]\nmass = 1",
            "{ a = ",
            "[1, 2",
            "'''x'''",
            "\"\\u0000\"",
            "1979-05-27T07:32:00Z",
            "0x10",
            "1_000",
        ])
        .prop_map(str::to_owned),
        (-1e300..1e300f64).prop_map(|x| format!("{x:e}")),
        any::<i64>().prop_map(|i| i.to_string()),
        "[a-z{}=\\[\\]\"., 0-9]{0,24}",
        (1usize..20_000).prop_map(|n| "9".repeat(n)),
    ]
}

/// A key path: a real key of reference-cylinder (leaf or table, so a table
/// prefix is hit too), a real key with a hostile index or an extra part,
/// or generated text.
fn hostile_key() -> impl Strategy<Value = String> {
    let real = prop::sample::select(real_keys());
    prop_oneof![
        real.clone(),
        (
            real.clone(),
            prop::sample::select(vec![
                "[0]",
                "[1]",
                "[18446744073709551615]",
                "[99999999999999999999]",
                "[-1]",
                "[]",
                ".x",
                ".kind",
                "..",
                "[0].kind"
            ])
        )
            .prop_map(|(k, s)| format!("{k}{s}")),
        "[a-z_.\\[\\]0-9 -]{0,30}",
        (1usize..200).prop_map(|n| format!("plant{}", ".a".repeat(n))),
    ]
}

/// Every key path (tables and leaves, array entries by index) of
/// reference-cylinder, from its file.
fn real_keys() -> Vec<String> {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/reference-cylinder.toml"),
    )
    .unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let mut out = Vec::new();
    walk("", &toml::Value::Table(table), &mut out);
    out.retain(|k| !k.is_empty());
    out
}

fn walk(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
    out.push(prefix.to_owned());
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                let here = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                walk(&here, x, out);
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                walk(&format!("{prefix}[{i}]"), x, out);
            }
        }
        _ => {}
    }
}

/// The first dotted part of `key` (what a message about it names at least).
fn head(key: &str) -> &str {
    key.split(['.', '[']).next().unwrap_or(key).trim()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// `--set KEY=VALUE` with hostile keys and values, one or two of them
    /// (the same key twice included): a run with finite commands, or bad
    /// input naming `--set`, the key or its section.
    #[test]
    fn hostile_set_overrides_keep_the_promise(
        sets in prop::collection::vec((hostile_key(), hostile_value()), 1..3),
        twice in any::<bool>(),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let mut args: Vec<String> = SHORT.iter().map(|s| (*s).to_owned()).collect();
        let mut names = vec!["--set".to_owned()];
        for (k, v) in &sets {
            args.extend(["--set".to_owned(), format!("{k}={v}")]);
            if twice {
                args.extend(["--set".to_owned(), format!("{k}={v}")]);
            }
            names.push(head(k).to_owned());
        }
        let out = command(dir.path(), &[]).args(&args).output().unwrap();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        promise(dir.path(), &out, &names, &format!("{sets:?}"));
    }

    /// A scenario file with one key (any table or leaf, an array entry
    /// included) set to a hostile value: a run with finite commands, or
    /// bad input naming the file.
    #[test]
    fn scenario_files_with_a_hostile_value_anywhere_keep_the_promise(
        key in prop::sample::select(real_keys()),
        value in hostile_value(),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/reference-cylinder.toml"),
        )
        .unwrap();
        let mut table: toml::Table = toml::from_str(&text).unwrap();
        let set = pneu_sim::config::Override::parse(&format!("{key}={value}"));
        let file = match set.map(|o| o.apply(&mut table)) {
            Ok(Ok(())) => toml::to_string(&table).unwrap(),
            // The value does not fit the tree: written into the text
            // instead, after the key's line.
            _ => format!("{text}\n{key} = {value}\n"),
        };
        std::fs::write(dir.path().join("hostile.toml"), file).unwrap();
        let mut args = SHORT.to_vec();
        args[1] = "hostile.toml";
        let out = pneu_sim(dir.path(), &args);
        // Parse errors name the file; checks of the values the key.
        promise(dir.path(), &out, &["hostile.toml", head(&key)], &format!("{key} = {value}"));
    }
}

/// A recording of reference-cylinder (0.3 s, 300 ticks) in `dir` as
/// `rec.mcap`, and the summary of replaying it intact.
fn recording(dir: &Path) -> serde_json::Value {
    run_ok(
        dir,
        "run reference-cylinder --duration 0.3 --out rec.mcap --summary rec.json",
    );
    replay(dir, "rec.mcap");
    let s = summary(&dir.join("s.json"));
    std::fs::remove_file(dir.join("s.json")).unwrap();
    s
}

/// Replays `file` through reference-cylinder (0.3 s), the controller
/// replaced by an inline table with `kind`.
fn replay(dir: &Path, file: &str) -> Output {
    let set = format!("controller={{ kind = \"replay\", file = \"{file}\" }}");
    pneu_sim(
        dir,
        &[
            "run",
            "reference-cylinder",
            "--duration",
            "0.3",
            "--no-log",
            "--summary",
            "s.json",
            "--set",
            &set,
        ],
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// A recording cut at any offset, with bytes flipped or spliced in:
    /// refused naming `controller.file`, or replayed to the very state the
    /// intact recording gives (a damage the reader skips changes nothing).
    #[test]
    fn damaged_recordings_are_refused_or_replay_unchanged(
        cut in 0.0..1.0f64,
        flips in prop::collection::vec((0.0..1.0f64, 1u8..=255), 0..4),
        splice in prop::option::of((0.0..1.0f64, prop::collection::vec(any::<u8>(), 1..64))),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let intact = recording(dir.path());
        let mut bytes = std::fs::read(dir.path().join("rec.mcap")).unwrap();
        let damaged = !flips.is_empty() || splice.is_some() || cut < 0.999;
        for (at, x) in &flips {
            let i = ((bytes.len() - 1) as f64 * at) as usize;
            bytes[i] ^= x;
        }
        if let Some((at, b)) = &splice {
            let i = ((bytes.len() - 1) as f64 * at) as usize;
            bytes.splice(i..i, b.iter().copied());
        }
        if cut < 0.999 {
            bytes.truncate((bytes.len() as f64 * cut) as usize);
        }
        std::fs::write(dir.path().join("rec_bad.mcap"), &bytes).unwrap();
        let out = replay(dir.path(), "rec_bad.mcap");
        let (code, _) = promise(dir.path(), &out, &["controller.file"], "damaged recording");
        prop_assert!(code == 0 || code == 2, "status {code}");
        if code == 0 {
            let s = summary(&dir.path().join("s.json"));
            prop_assert_eq!(&s["final_state"], &intact["final_state"], "damaged: {}", damaged);
        }
    }
}

/// A `--set` key path deeper than the limit (up to 30,000 parts) is bad
/// input naming it, not a stack overflow; so is one in a merged inline
/// table.
#[test]
fn a_very_deep_key_path_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    for n in [65usize, 1000, 30_000] {
        let set = format!("plant{}=1", ".a".repeat(n));
        let out = pneu_sim(dir.path(), &[SHORT, &["--set", &set]].concat());
        let (code, err) = promise(dir.path(), &out, &["--set"], &format!("{n} parts"));
        assert_eq!(code, 2);
        assert!(err.contains("more than 64 dotted parts"), "{err}");
    }
    let nested = format!("{}1{}", "{ a = ".repeat(70), " }".repeat(70));
    let out = pneu_sim(
        dir.path(),
        &[SHORT, &["--set", &format!("plant={nested}")]].concat(),
    );
    let (code, err) = promise(dir.path(), &out, &["plant.a.a"], "a deep inline table");
    assert_eq!((code, err.contains("more than 64")), (2, true), "{err}");
}

/// Arguments that are not UTF-8: a `--set`, a scenario name or file and
/// `show NAME` are bad input naming the argument (a scenario file whose
/// name is not UTF-8 runs); output paths that are not UTF-8 are written.
#[cfg(unix)]
#[test]
fn arguments_that_are_not_utf8_are_named_or_used() {
    use std::os::unix::ffi::OsStrExt as _;
    let dir = tempfile::tempdir().unwrap();
    // (arguments, the name the message must give, context)
    let set: Vec<&OsStr> = SHORT
        .iter()
        .map(OsStr::new)
        .chain([OsStr::new("--set"), OsStr::from_bytes(b"name=\xff\xfe")])
        .collect();
    let show = vec![OsStr::new("show"), OsStr::from_bytes(b"\xffx")];
    let run: Vec<&OsStr> = [OsStr::new("run"), OsStr::from_bytes(b"\xffx")]
        .into_iter()
        .chain(SHORT[2..].iter().map(OsStr::new))
        .collect();
    for (args, name, context) in [
        (set, "--set", "--set"),
        (show, "scenario", "show"),
        (run, "scenario", "run NAME"),
    ] {
        let out = command(dir.path(), &[]).args(&args).output().unwrap();
        let (code, err) = promise(dir.path(), &out, &[name], context);
        assert_eq!(code, 2, "{context}: {err}");
    }
    // A scenario file with such a name, and such output paths, work.
    let scenario =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/reference-cylinder.toml");
    let file = OsStr::from_bytes(b"sc\xff.toml");
    std::fs::copy(&scenario, dir.path().join(file)).unwrap();
    let out = command(dir.path(), &["run"])
        .arg(file)
        .args(["--duration", "0.02", "--summary"])
        .arg(OsStr::from_bytes(b"s\xff.json"))
        .arg("--out")
        .arg(OsStr::from_bytes(b"l\xff.mcap"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(dir.path().join(OsStr::from_bytes(b"s\xff.json")).is_file());
    assert!(dir.path().join(OsStr::from_bytes(b"l\xff.mcap")).is_file());
}

/// Output paths of every kind, as `--out` and as `--summary`: a folder, a
/// missing folder, the scenario file, the other output (bad input, 2,
/// nothing written); `/dev/full` (1, a message); `/dev/null` (0).
#[cfg(unix)]
#[test]
fn output_paths_of_every_kind_keep_the_promise() {
    let dir = tempfile::tempdir().unwrap();
    let scenario =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/reference-cylinder.toml");
    std::fs::copy(&scenario, dir.path().join("in.toml")).unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let cases: &[(&str, &str, i32)] = &[
        ("sub", "--out", 2),
        ("sub", "--summary", 2),
        ("missing/x", "--out", 2),
        ("missing/x", "--summary", 2),
        ("in.toml", "--out", 2),
        ("./sub/../in.toml", "--summary", 2),
        ("/dev/full", "--out", 1),
        ("/dev/full", "--summary", 1),
        ("/dev/null", "--out", 0),
    ];
    for &(path, option, expected) in cases {
        let mut args = vec!["run", "in.toml", "--duration", "0.02"];
        if option == "--out" {
            args.extend(["--out", path, "--summary", "s.json"]);
        } else {
            args.extend(["--out", "l.mcap", "--summary", path]);
        }
        let out = pneu_sim(dir.path(), &args);
        let code = out.status.code().unwrap_or(-1);
        let err = text(&out.stderr);
        assert_eq!(code, expected, "{option} {path}: {err}");
        if code != 0 {
            assert!(
                err.starts_with("pneu-sim: ")
                    && (err.contains(option)
                        || err.contains(path.trim_start_matches("./"))
                        || err.contains("/dev/full")),
                "{option} {path}: {err}"
            );
        }
        if code == 2 {
            let mut left = files(dir.path());
            left.retain(|f| f != "in.toml" && f != "sub");
            assert!(left.is_empty(), "{option} {path}: wrote {left:?}");
        }
        for f in ["s.json", "l.mcap"] {
            let _ = std::fs::remove_file(dir.path().join(f));
        }
    }
}
