use super::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
struct A {
    a: f64,
}
#[derive(Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
struct B {
    n: u32,
    inner: Inner,
}
#[derive(Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Inner {
    A(A2),
    B(A2),
}
#[derive(Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
struct A2 {
    x: f64,
}
impl<'de> Deserialize<'de> for Inner {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        deserialize_tagged(d, &["a", "b"], |kind, t| match kind {
            "a" => variant(t).map(Inner::A),
            _ => variant(t).map(Inner::B),
        })
    }
}
#[derive(Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Outer {
    A(A),
    B(B),
}
impl<'de> Deserialize<'de> for Outer {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        deserialize_tagged(d, &["a", "b"], |kind, t| match kind {
            "a" => variant(t).map(Outer::A),
            "b" => variant(t).map(Outer::B),
            other => Err(SimConfigError::new("kind", other.to_string())),
        })
    }
}
#[derive(Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct File {
    top: f64,
    section: Outer,
    #[serde(default)]
    list: Vec<A>,
}

fn load(text: &str) -> Result<File, SimConfigError> {
    deserialize(toml::from_str::<toml::Table>(text).unwrap())
}

#[test]
fn tagged_sections_keep_the_inner_path() {
    let f = load("top = 1\n[section]\nkind = \"b\"\nn = 3\n[section.inner]\nkind = \"a\"\nx = 2")
        .unwrap();
    assert_eq!(
        f.section,
        Outer::B(B {
            n: 3,
            inner: Inner::A(A2 { x: 2.0 })
        })
    );
    assert_eq!(f.top, 1.0, "an integer is accepted for a float");
    let e =
        load("top = 1\n[section]\nkind = \"b\"\nn = 3\n[section.inner]\nkind = \"a\"\nx = \"s\"")
            .unwrap_err();
    assert_eq!(e.key, "section.inner.x");
    assert!(e.reason.contains("invalid type: string \"s\""), "{e}");
    let e = load("top = 1\n[section]\nkind = \"b\"\nn = -3\n[section.inner]\nkind = \"a\"\nx = 1")
        .unwrap_err();
    assert_eq!(e.key, "section.n");
    let e = load(
        "top = 1\n[section]\nkind = \"b\"\nn = 3\n[section.inner]\nkind = \"a\"\nx = 1\ny = 2",
    )
    .unwrap_err();
    assert_eq!(e.key, "section.inner.y");
    assert_eq!(e.reason, "is not a known key (expected `x`)");
    let e = load("top = 1\n[section]\nkind = \"c\"").unwrap_err();
    assert_eq!(e.key, "section.kind");
    assert_eq!(e.reason, "unknown kind `c` (known kinds: a, b)");
    let e = load("top = 1\n[section]\na = 1").unwrap_err();
    assert_eq!(e.key, "section.kind");
    assert_eq!(e.reason, "is required, one of: a, b");
    let e = load("top = 1\n[section]\nkind = 3\na = 1").unwrap_err();
    assert!(e.reason.starts_with("must be a string"), "{e}");
    let e = load("top = 1\nextra = 2\n[section]\nkind = \"a\"\na = 1").unwrap_err();
    assert_eq!(e.key, "extra");
    assert_eq!(
        e.reason,
        "is not a known key (expected one of `top`, `section`, `list`)"
    );
    let e = load("top = 1\n[section]\nkind = \"a\"\na = 1\n[[list]]\na = 1\n[[list]]\na = true")
        .unwrap_err();
    assert_eq!(e.key, "list[1].a");
    let e = load("[section]\nkind = \"a\"\na = 1").unwrap_err();
    assert_eq!(e.key, "");
    assert!(e.reason.contains("missing field `top`"), "{e}");
    // Serialising a tagged enum writes `kind` back.
    let text = toml::to_string(&Outer::A(A { a: 1.5 })).unwrap();
    assert!(text.contains("kind = \"a\""), "{text}");
}

#[test]
fn ranges_quote_the_interval() {
    assert_eq!(check_range("b", 0.5, 0.0, false, 1.0, false), Ok(0.5));
    let e = check_range("b", 1.0, 0.0, false, 1.0, false).unwrap_err();
    assert_eq!(e.reason, "must be in (0, 1), got 1");
    let e = check_pos_max("m", 0.0, 10.0).unwrap_err();
    assert_eq!(e.reason, "must be in (0, 10], got 0");
    assert_eq!(check_pos_max("m", 10.0, 10.0), Ok(10.0));
    let e = check_range("t", f64::NAN, 0.0, true, 1.0, true).unwrap_err();
    assert_eq!(e.reason, "must be a finite number, got NaN");
    let e = check_range("t", -1.0, 0.0, true, 1.0, true).unwrap_err();
    assert_eq!(e.reason, "must be in [0, 1], got -1");
}

#[test]
fn overrides_parse_and_apply() {
    let mut t: toml::Table =
        toml::from_str("a = 1\n[b]\nc = 2.0\n[[f]]\ns = 0.0\n[[f]]\ns = 1.0").unwrap();
    let o = Override::parse("b.c=3.5").unwrap();
    assert_eq!(o.value, toml::Value::Float(3.5));
    o.apply(&mut t).unwrap();
    assert_eq!(t["b"]["c"].as_float(), Some(3.5));
    Override::parse("f[1].s = 2e-3")
        .unwrap()
        .apply(&mut t)
        .unwrap();
    assert_eq!(t["f"][1]["s"].as_float(), Some(2e-3));
    Override::parse("a=7").unwrap().apply(&mut t).unwrap();
    assert_eq!(t["a"].as_integer(), Some(7));
    Override::parse("new.deep.key=true")
        .unwrap()
        .apply(&mut t)
        .unwrap();
    assert_eq!(t["new"]["deep"]["key"].as_bool(), Some(true));
    let o = Override::parse("name=my-run").unwrap();
    assert_eq!(o.value, toml::Value::String("my-run".into()));
    let o = Override::parse("x=nan").unwrap();
    assert!(o.value.as_float().unwrap().is_nan());
    let o = Override::parse("x={ p = 1 }").unwrap();
    assert_eq!(o.value["p"].as_integer(), Some(1));
    // Errors name the key.
    let e = Override::parse("f[5].s=1")
        .unwrap()
        .apply(&mut t)
        .unwrap_err();
    assert_eq!(e.key, "f[5]");
    assert_eq!(e.reason, "index out of range: `f` has 2 entries");
    let e = Override::parse("a.b=1").unwrap().apply(&mut t).unwrap_err();
    assert_eq!(e.key, "a");
    assert!(e.reason.contains("not a table"), "{e}");
    let e = Override::parse("b[0]=1")
        .unwrap()
        .apply(&mut t)
        .unwrap_err();
    assert_eq!(e.key, "b");
    assert!(e.reason.contains("not an array"), "{e}");
    assert_eq!(Override::parse("novalue").unwrap_err().key, "novalue");
    for bad in ["=1", "a..b=1", "a[x]=1", "a[1=1", "a b=1", "a[0]x=1"] {
        assert!(Override::parse(bad).is_err(), "{bad}");
    }
}

#[test]
fn join_paths() {
    assert_eq!(join("", "a"), "a");
    assert_eq!(join("a", ""), "a");
    assert_eq!(join("a", "b"), "a.b");
    assert_eq!(join("faults", "[2].end_s"), "faults[2].end_s");
    let e = path_error(".", "missing field `x`");
    assert_eq!(e.key, "");
    let e = path_error("p", &format!("{MARK}q{MARK}{MARK}r{MARK}bad\nin `r`\n"));
    assert_eq!((e.key.as_str(), e.reason.as_str()), ("p.q.r", "bad"));
}

#[test]
fn a_table_value_merges_unless_it_has_a_kind() {
    let mut t: toml::Table =
        toml::from_str("[v]\ntau = 1.0\nk = 2.0\n[c]\nkind = \"pid\"\nkp = 1.0").unwrap();
    Override::parse("v={ tau = 3.0, extra = { n = 1 } }")
        .unwrap()
        .apply(&mut t)
        .unwrap();
    assert_eq!(t["v"]["tau"].as_float(), Some(3.0));
    assert_eq!(t["v"]["k"].as_float(), Some(2.0), "kept");
    assert_eq!(t["v"]["extra"]["n"].as_integer(), Some(1));
    Override::parse("v={}").unwrap().apply(&mut t).unwrap();
    assert_eq!(
        t["v"].as_table().unwrap().len(),
        3,
        "an empty table changes nothing"
    );
    Override::parse("c={ kind = \"replay\", file = \"r.csv\" }")
        .unwrap()
        .apply(&mut t)
        .unwrap();
    assert_eq!(t["c"].as_table().unwrap().len(), 2, "replaced whole");
    assert_eq!(t["c"]["file"].as_str(), Some("r.csv"));
    let e = Override::parse("v.tau={ x = 1 }")
        .unwrap()
        .apply(&mut t)
        .unwrap_err();
    assert_eq!(e.key, "v.tau");
    let e = Override::parse("v={ \"a b\" = 1 }")
        .unwrap()
        .apply(&mut t)
        .unwrap_err();
    assert_eq!(e.key, "v.a b");
}

#[test]
fn a_key_path_has_at_most_max_key_segments() {
    let mut t = toml::Table::new();
    let at_limit = format!("a{}", ".a".repeat(MAX_KEY_SEGMENTS - 1));
    Override::parse(&format!("{at_limit}=1"))
        .unwrap()
        .apply(&mut t)
        .unwrap();
    for over in [format!("{at_limit}.a"), format!("{at_limit}[0]")] {
        let e = Override::parse(&format!("{over}=1")).unwrap_err();
        assert_eq!(e.key, over);
        assert!(e.reason.contains("more than 64 dotted parts"), "{e}");
    }
    // The merged keys of a table value count.
    let nested = format!("{}1{}", "{ a = ".repeat(8), " }".repeat(8));
    let near = format!("a{}", ".a".repeat(MAX_KEY_SEGMENTS - 4));
    let e = Override::parse(&format!("{near}={nested}"))
        .unwrap()
        .apply(&mut toml::Table::new())
        .unwrap_err();
    assert!(e.reason.contains("more than 64"), "{e}");
}

#[test]
fn a_value_is_one_toml_value() {
    for text in [
        "duration_s=0.5\nseed = 3",
        "plant.mass=1.5\n[rk4]\nsubsteps = 1",
    ] {
        let e = Override::parse(text).unwrap_err();
        assert!(e.reason.contains("must be one TOML value"), "{e}");
        assert_eq!(e.key, text.split('=').next().unwrap());
    }
    // A comment or a multi-line array is still one value.
    let o = Override::parse("x=1.5 # kg").unwrap();
    assert_eq!(o.value.as_float(), Some(1.5));
    let o = Override::parse("x=[1,\n2]").unwrap();
    assert_eq!(o.value.as_array().map(Vec::len), Some(2));
    for big in [
        "18446744073709551615",
        "-9223372036854775809",
        "1_000_000_000_000_000_000_000",
    ] {
        let e = Override::parse(&format!("seed={big}")).unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.reason.as_str()),
            ("seed", "the integer does not fit in 64 bits")
        );
    }
    assert_eq!(
        Override::parse("name=12ab").unwrap().value.as_str(),
        Some("12ab")
    );
}
