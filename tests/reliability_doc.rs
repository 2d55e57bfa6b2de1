//! Keeps RELIABILITY.md honest: every table row names a test that exists,
//! the totals line equals the row counts, and the lint settings the document
//! claims are the ones in force.

use std::collections::BTreeMap;
use std::path::Path;

const SECTIONS: [&str; 3] = ["Core", "Simulator", "Python"];

/// One table row: section, the four cells, line number.
struct Row {
    section: String,
    cells: Vec<String>,
    line: usize,
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn doc() -> String {
    std::fs::read_to_string(root().join("RELIABILITY.md")).expect("RELIABILITY.md at the repo root")
}

/// The rows of every `| component | bad input or fault | expected behaviour
/// | test |` table, by `## ` section (header and separator rows skipped).
fn rows(text: &str) -> Vec<Row> {
    let mut out = Vec::new();
    let mut section = String::new();
    for (i, line) in text.lines().enumerate() {
        if let Some(s) = line.strip_prefix("## ") {
            section = s.trim().to_string();
            continue;
        }
        let t = line.trim();
        if !t.starts_with('|') {
            continue;
        }
        let cells: Vec<String> = t
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().to_string())
            .collect();
        let header = cells.first().is_some_and(|c| c == "component");
        let separator = cells
            .iter()
            .all(|c| c.chars().all(|ch| ch == '-' || ch == ':'));
        if header || separator {
            continue;
        }
        out.push(Row {
            section: section.clone(),
            cells,
            line: i + 1,
        });
    }
    out
}

/// True if `src` defines test `name`: a `fn name(` (Rust, with `#[test]`
/// among the attributes above it; proptest's `proptest!` tests carry it too)
/// or a `def name(` (Python).
fn defines_test(src: &str, name: &str, python: bool) -> bool {
    if python {
        return src
            .lines()
            .any(|l| l.trim_start().starts_with(&format!("def {name}(")));
    }
    let lines: Vec<&str> = src.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim_start();
        let sig = format!("fn {name}(");
        if !(t.starts_with(&sig) || t.starts_with(&format!("pub {sig}"))) {
            continue;
        }
        // Walk up through attributes and doc comments.
        for prev in lines[..i].iter().rev() {
            let p = prev.trim();
            if p.starts_with("#[test]") {
                return true;
            }
            if !(p.starts_with("#[")
                || p.starts_with("///")
                || p.starts_with("//")
                || p.ends_with(")]")
                || p.ends_with(','))
            {
                break;
            }
        }
    }
    false
}

#[test]
fn every_row_names_an_existing_test() {
    let text = doc();
    let rows = rows(&text);
    assert!(!rows.is_empty(), "no table rows in RELIABILITY.md");
    let mut missing = Vec::new();
    for r in &rows {
        assert_eq!(
            r.cells.len(),
            4,
            "line {}: four cells expected: {:?}",
            r.line,
            r.cells
        );
        assert!(
            SECTIONS.contains(&r.section.as_str()),
            "line {}: row outside a known section ({})",
            r.line,
            r.section
        );
        for c in &r.cells[..3] {
            assert!(!c.is_empty(), "line {}: empty cell", r.line);
        }
        let test = r.cells[3].trim_matches('`');
        let (path, name) = test
            .split_once("::")
            .unwrap_or_else(|| panic!("line {}: test `{test}` is not path::name", r.line));
        let python = path.ends_with(".py");
        assert!(
            python || path.ends_with(".rs"),
            "line {}: {path} is neither .rs nor .py",
            r.line
        );
        let Ok(src) = std::fs::read_to_string(root().join(path)) else {
            missing.push(format!("line {}: no file {path}", r.line));
            continue;
        };
        if !defines_test(&src, name, python) {
            missing.push(format!("line {}: no test {name} in {path}", r.line));
        }
    }
    assert!(
        missing.is_empty(),
        "RELIABILITY.md names tests that do not exist:\n{}",
        missing.join("\n")
    );
}

#[test]
fn totals_line_matches_the_rows() {
    let text = doc();
    let mut count: BTreeMap<&str, usize> = SECTIONS.iter().map(|s| (*s, 0)).collect();
    for r in rows(&text) {
        if let Some(n) = count.get_mut(r.section.as_str()) {
            *n += 1;
        }
    }
    let total: usize = count.values().sum();
    let expected = format!(
        "Totals: {total} rows (Core {}, Simulator {}, Python {}).",
        count["Core"], count["Simulator"], count["Python"]
    );
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("Totals:")).collect();
    assert_eq!(
        lines,
        vec![expected.as_str()],
        "the totals line of RELIABILITY.md is stale"
    );
}

#[test]
fn the_checker_rejects_a_missing_test() {
    // The two predicates the checks above rely on, on known inputs.
    let src = "proptest! {\n    #[test]\n    fn a_prop(x in 0..1) {}\n}\n/// doc\n#[test]\n#[ignore]\nfn plain() {}\nfn helper() {}\n";
    assert!(defines_test(src, "a_prop", false));
    assert!(defines_test(src, "plain", false));
    assert!(!defines_test(src, "helper", false));
    assert!(!defines_test(src, "absent", false));
    assert!(defines_test("def test_x(a):\n", "test_x", true));
    let r = rows("## Core\n| component | bad input or fault | expected behaviour | test |\n|---|---|---|---|\n| a | b | c | t.rs::x |\n## Python\n| d | e | f | t.py::y |\n");
    assert_eq!(r.len(), 2);
    assert_eq!(
        (r[0].section.as_str(), r[1].section.as_str()),
        ("Core", "Python")
    );
}

/// The part of `text` after the first `start`, up to the next `end` (and
/// before any second `start`).
fn between<'a>(text: &'a str, start: &str, end: &str) -> &'a str {
    let after = text.split(start).nth(1);
    let after = after.unwrap_or_else(|| panic!("no {start:?}"));
    after.split(end).next().unwrap_or(after)
}

/// `unsafe_code` forbidden in every workspace member (by
/// inheriting the workspace lints), and pneu-core denying the panicking
/// lints outside tests (clippy then enforces them in `scripts/test.sh`).
#[test]
fn lint_settings_forbid_unsafe_and_panics() {
    let read = |p: &str| std::fs::read_to_string(root().join(p)).unwrap();
    let ws = read("Cargo.toml");
    let lints = between(&ws, "[workspace.lints.rust]", "\n[");
    assert!(
        lints.contains("unsafe_code = \"forbid\""),
        "unsafe_code is not forbidden workspace-wide"
    );
    let members = between(&ws, "members = [", "]");
    let mut manifests: Vec<String> = members
        .split(',')
        .map(|m| m.trim().trim_matches('"'))
        .filter(|m| !m.is_empty())
        .map(|m| format!("{m}/Cargo.toml"))
        .collect();
    manifests.push("Cargo.toml".into());
    for m in manifests {
        let src = read(&m);
        let inherits = src
            .split("[lints]")
            .nth(1)
            .is_some_and(|s| s.trim_start().starts_with("workspace = true"));
        assert!(inherits, "{m} does not inherit the workspace lints");
    }
    let lib = read("crates/pneu-core/src/lib.rs");
    let attr = between(&lib, "not(test),\n    deny(", ")");
    for lint in [
        "clippy::unwrap_used",
        "clippy::expect_used",
        "clippy::panic",
        "clippy::indexing_slicing",
    ] {
        assert!(attr.contains(lint), "pneu-core does not deny {lint}");
    }
}
