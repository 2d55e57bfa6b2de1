use super::*;

#[test]
fn short_text_is_kept() {
    assert_eq!(excerpt("sync-step"), "sync-step");
    assert_eq!(excerpt(""), "");
    assert_eq!(excerpt(&"é".repeat(80)), "é".repeat(80));
}

#[test]
fn control_characters_are_escaped() {
    assert_eq!(excerpt("a\nb\tc\u{1b}[31m"), "a\\nb\\tc\\u{1b}[31m");
}

#[test]
fn long_text_is_cut_with_its_length() {
    let e = excerpt(&"x".repeat(100_000));
    assert_eq!(e, format!("{}… (100000 characters)", "x".repeat(80)));
    let e = excerpt(&"y".repeat(81));
    assert!(e.ends_with("… (81 characters)"), "{e}");
}

#[test]
fn invisible_format_characters_are_escaped() {
    assert_eq!(excerpt("a\u{202e}b\u{200b}"), "a\\u{202e}b\\u{200b}");
}

#[test]
fn messages_are_bounded_per_line_and_in_lines() {
    let line = "y".repeat(200_000);
    let m = bounded_message(&format!(
        "TOML parse error\n1 | {line}\n  | ^\nexpected `=`"
    ));
    let lines: Vec<&str> = m.lines().collect();
    assert_eq!(lines.len(), 4, "{m}");
    assert!(lines[1].ends_with("… (200004 characters)"), "{}", lines[1]);
    assert_eq!(lines[3], "expected `=`");
    let many = "a\n".repeat(100);
    let m = bounded_message(&many);
    assert_eq!(m.lines().count(), MESSAGE_LINES + 1);
    assert!(m.ends_with("… (61 more lines)"), "{m}");
    assert_eq!(bounded_message("a\tb\r"), "a\\tb\\r");
}

proptest::proptest! {
    /// Any text: the excerpt holds no control or bidirectional character,
    /// quotes at most `EXCERPT_CHARS` characters of the text (each escape
    /// is at most 10 characters) and, when cut, ends with the text's true
    /// length; a short text without special characters is kept as is.
    #[test]
    fn excerpt_is_bounded_and_escaped(text in "\\PC*|[\\x00-\\x1f\\u{7f}-\\u{9f}\\u{202a}-\\u{202e}a-z]{0,300}|.{0,200}") {
        let e = excerpt(&text);
        proptest::prop_assert!(!e.chars().any(|c| c.is_control() || ('\u{202a}'..='\u{202e}').contains(&c)), "{e:?}");
        let n = text.chars().count();
        proptest::prop_assert!(e.chars().count() <= 10 * EXCERPT_CHARS + 32, "{e:?}");
        if n > EXCERPT_CHARS {
            let suffix = format!("… ({n} characters)");
            proptest::prop_assert!(e.ends_with(&suffix), "{e:?}");
        } else if !text.chars().any(escaped) {
            proptest::prop_assert_eq!(&e, &text);
        }
    }

    /// Any message: at most `MESSAGE_LINES + 1` lines, each bounded, no
    /// control character but the line breaks.
    #[test]
    fn bounded_message_is_bounded(text in "(\\PC|\n|\r|\x1b){0,2000}") {
        let m = bounded_message(&text);
        proptest::prop_assert!(m.split('\n').count() <= MESSAGE_LINES + 1);
        for line in m.split('\n') {
            proptest::prop_assert!(line.chars().count() <= 10 * MESSAGE_LINE_CHARS + 32);
            proptest::prop_assert!(!line.chars().any(char::is_control), "{line:?}");
        }
    }
}
