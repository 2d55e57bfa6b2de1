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
}
